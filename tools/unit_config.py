"""``tgins unit-config``: write a unit configuration (mcu_twin/config.py) for a site and date.

What a user does before a drive: take the shipped configuration (or their own, with their
calibration and installation), and put in the magnetic declination of the site from the World
Magnetic Model (``pygeomag``, the WMM of the date's epoch).  The firmware then knows the
declination from a model, never from the world (issue 12).
"""
import datetime
import json

from mcu_twin import config

# WMM coefficient files pygeomag ships, by the first year each covers (5-year epochs)
WMM_FILES = ((2010, "wmm/WMM_2010.COF"), (2015, "wmm/WMM_2015.COF"), (2020, "wmm/WMM_2020.COF"),
             (2025, "wmm/WMM_2025.COF"))


def wmm_declination(lat_deg, lon_deg, alt_m, date):
    """Declination [deg, east positive] of WMM at a site and ``date`` (datetime.date)."""
    from pygeomag import GeoMag
    year = date.year + (date.timetuple().tm_yday - 1) / 365.25
    files = [f for y0, f in WMM_FILES if y0 <= year < y0 + 5]
    if not files:
        raise ValueError("no WMM for %.2f (pygeomag covers %d-%d)" % (year, WMM_FILES[0][0], WMM_FILES[-1][0] + 5))
    r = GeoMag(coefficients_file=files[0]).calculate(glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=year)
    return float(r.d), files[0]


def write(base_path, out_path, lat_deg, lon_deg, alt_m, date):
    """The configuration of ``base_path`` with the site's declination, to ``out_path``; returns it."""
    with open(base_path) as f:
        d = json.load(f)
    config.UnitConfig(d)                                  # refuses a bad file before anything is written
    dec, model = wmm_declination(lat_deg, lon_deg, alt_m, date)
    d.setdefault("site", {})["declination_deg"] = round(dec, 4)
    d.setdefault("sources", {})["site.declination_deg"] = "%s (pygeomag) at %.4f N %.4f E, %.1f km, %s" % (
        model.split("/")[-1][:-4], lat_deg, lon_deg, alt_m / 1000.0, date.isoformat())
    with open(out_path, "w") as f:
        json.dump(d, f, indent=1)
    return d


def parse_date(text):
    return datetime.date.fromisoformat(text)
