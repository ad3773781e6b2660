"""``tgins unit-config``: write a unit configuration (mcu_twin/config.py) for a site and date.

What a user does before a drive: take the shipped configuration (or their own, with their
calibration and installation), and put in the magnetic declination of the site from the World
Magnetic Model (``pygeomag``, the WMM of the date's epoch).  The firmware then knows the
declination from a model, never from the world (issue 12).
"""
import datetime
import json
import os

from mcu_twin import config

# WMM coefficient files pygeomag ships, by the first year each covers (5-year epochs)
WMM_FILES = ((2010, "wmm/WMM_2010.COF"), (2015, "wmm/WMM_2015.COF"), (2020, "wmm/WMM_2020.COF"),
             (2025, "wmm/WMM_2025.COF"))


def wmm_field(lat_deg, lon_deg, alt_m, date):
    """WMM's field at a site and ``date`` (datetime.date): (total intensity [nT], inclination [deg],
    declination [deg, east positive], the coefficient file)."""
    from pygeomag import GeoMag
    year = date.year + (date.timetuple().tm_yday - 1) / 365.25
    files = [f for y0, f in WMM_FILES if y0 <= year < y0 + 5]
    if not files:
        raise ValueError("no WMM for %.2f (pygeomag covers %d-%d)" % (year, WMM_FILES[0][0], WMM_FILES[-1][0] + 5))
    r = GeoMag(coefficients_file=files[0]).calculate(glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=year)
    return float(r.f), float(r.i), float(r.d), files[0]


def wmm_declination(lat_deg, lon_deg, alt_m, date):
    """Declination [deg, east positive] of WMM at a site and ``date`` (datetime.date), and the file."""
    _, _, d, model = wmm_field(lat_deg, lon_deg, alt_m, date)
    return d, model


def mag_calibration(path):
    """(hard iron [3], soft-iron correction row by row [9], its source line) of a
    ``tgins calibrate mag`` result file; ``ValueError`` (one line) for anything else."""
    try:
        with open(path) as f:
            r = json.load(f)
    except (OSError, ValueError) as e:
        raise ValueError(f"--mag-cal {path}: not a readable JSON file ({e})")
    if not isinstance(r, dict) or r.get("sensor") != "mag":
        raise ValueError(f"--mag-cal {path}: not a 'tgins calibrate mag' result (no \"sensor\": \"mag\")")
    try:
        b = [float(x) for x in r["hard_iron_mgauss"]]
        W = [float(x) for row in r["soft_iron_correction"] for x in row]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"--mag-cal {path}: needs hard_iron_mgauss [3] and soft_iron_correction [3x3]")
    if len(b) != 3 or len(W) != 9:
        raise ValueError(f"--mag-cal {path}: needs hard_iron_mgauss [3] and soft_iron_correction [3x3]")
    h = r.get("heading_error_deg", {})
    src = "tgins calibrate mag (%s, %d samples; field %s): heading error left over a level turn %.2g deg RMS" % (
        os.path.basename(path), int(r.get("samples", 0)), r.get("field_source", "?"), float(h.get("after_rms_deg", float("nan"))))
    return b, W, src


def write(base_path, out_path, lat_deg, lon_deg, alt_m, date, mag_cal=None):
    """The configuration of ``base_path`` with the site's declination (and the iron calibration of
    the ``mag_cal`` result file), to ``out_path``; returns it."""
    with open(base_path) as f:
        d = json.load(f)
    config.UnitConfig(d)                                  # refuses a bad file before anything is written
    if mag_cal is not None:
        b, W, src = mag_calibration(mag_cal)
        d.setdefault("mag", {})["hard_iron_mgauss"] = b
        d["mag"]["soft_iron_correction"] = W
        d.setdefault("sources", {})["mag.hard_iron_mgauss"] = src
        d["sources"]["mag.soft_iron_correction"] = src
    dec, model = wmm_declination(lat_deg, lon_deg, alt_m, date)
    d.setdefault("site", {})["declination_deg"] = round(dec, 4)
    d.setdefault("sources", {})["site.declination_deg"] = "%s (pygeomag) at %.4f N %.4f E, %.1f km, %s" % (
        model.split("/")[-1][:-4], lat_deg, lon_deg, alt_m / 1000.0, date.isoformat())
    with open(out_path, "w") as f:
        json.dump(d, f, indent=1)
    return d


def parse_date(text):
    return datetime.date.fromisoformat(text)
