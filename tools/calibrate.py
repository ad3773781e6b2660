"""``tgins calibrate accel|gyro|temperature|export``: the sensor error model from a multi-position
static dataset, the accelerometers' temperature model from a static record through a warm-up or a
sweep, and those datasets from a run (SPEC 4.1, 4.2, thesis Tab. 7-9; DESIGN 4).

* ``export CAN_LOG --out DIR``: the static windows of a JSD CAN log (a ``tumble`` run, or a
  unit turned by hand) -> ``DIR/accel_positions.csv`` [g] and ``DIR/gyro_positions.csv`` [deg/s]
  with the header ``x,y,z,n``: one row per window, the mean of each axis and the sample count.
  A window is where the rate magnitude stays under ``threshold_dps`` for ``min_static_s``;
  ``trim_s`` at each end is left out (the settling after a turn).  To calibrate from scratch the
  unit must send its raw readings: run it with an identity SEM (``tgins simulate --params``
  with S = 1, b = 0), or it gives the residual of its current calibration.
* ``accel|gyro DATA -o PARAMS.json``: the fit (``estimator.sem_fit``) with G = the normal gravity
  at ``--lat``/``--alt`` in g (WGS-84; 1 g without ``--lat``) resp. the Earth rate
  7.2921150e-5 rad/s in deg/s (its magnitude is the same at every latitude).  PARAMS.json:
  ``sensor``, ``S`` [3], ``b`` [3], ``T`` [3x3] (unit lower triangle), ``rmse_before``,
  ``rmse_after``, ``sigma`` (each parameter's 1-sigma), ``G``, ``positions`` -- the file
  ``tgins simulate --params`` loads into the JSD twin (``tools.twin_params``).
* ``export`` also writes ``DIR/temperature.csv`` (``t_s,acc_x_V,acc_y_V,acc_z_V,temp_x_V,temp_y_V,
  temp_z_V``, 10 Hz block means): the acceleration channels' volts (the unit's output through the
  inverse of the SEM it ran with, ``--params``, default the thesis') and the temperature
  channels' volts, the readings (every 10 s, the first ten 1 s apart) interpolated to each
  sample's time (docs/jsd.md); the first 2 s (the FIR's start from zero) left out.  For a temperature calibration the unit runs without its temperature
  correction (``{"temperature": {"poly": [[0,0,0,0,0], ...]}}``).
* ``mag DATA -o PARAMS.json``: hard and soft iron (``estimator.mag_fit``: an ellipsoid fit with
  |W (y - b)| = F, F the WMM field magnitude at ``--lat``/``--lon``/``--alt``/``--date``, or
  ``--field-nT``) from a record of the unit turned through many orientations: a JSD CAN log, a
  ``.mat`` log (``MAGx/y/z``) or a CSV with the header ``mag_x,mag_y,mag_z`` (or ``t_s,...``)
  [mGauss].  PARAMS.json: ``sensor`` "mag", ``hard_iron_mgauss`` [3], ``soft_iron_correction``
  [3x3], ``sigma``, ``rmse_before``/``rmse_after`` [mGauss], the heading errors over a level turn
  before and after, the field used; ``tgins unit-config --mag-cal`` puts it into a unit
  configuration (the JN applies it: ``mcu_twin.nav.mag_cal``).
* ``temperature DATA -o PARAMS.json``: per axis F(tau) (``estimator.temp_fit``: degree by the std
  reduction, max 4), the reference A_s, the std before and after -- the thesis' Tab. 7 -- and
  ``temperature: {poly, tau_ref_v}`` for ``tgins simulate --params``.
"""
import csv
import json
import math
import os

import numpy as np

from estimator import sem_fit

EARTH_RATE_DPS = math.degrees(7.2921150e-5)
G0 = 9.80665


class CalibrationError(ValueError):
    """Data a calibration cannot use; one line."""


def _read_table(path, header, what):
    """The numbers under ``header`` (a list of column names) of a CSV, as an (n x columns) array."""
    from tools import csv_table
    return csv_table.read(path, CalibrationError, header, what)[1]


def read_positions(path):
    """(y [n x 3], n [n]) of a positions CSV with the header ``x,y,z,n``."""
    d = _read_table(path, ["x", "y", "z", "n"], "one row per position: the axes' means and the sample count")
    return d[:, :3], d[:, 3]


def magnitude(sensor, lat=None, alt=0.0):
    if sensor == "gyro":
        return EARTH_RATE_DPS
    if lat is None:
        return 1.0
    from mcu_twin.nav import earth
    return earth.gravity(math.radians(lat), alt) / G0


def fit(sensor, path, lat=None, alt=0.0):
    y, n = read_positions(path)
    G = magnitude(sensor, lat, alt)
    try:
        p, s, before, after = sem_fit.fit(y, G, n)
    except sem_fit.FitError as e:
        raise CalibrationError(f"{path}: {e}")
    T = [[1.0, 0.0, 0.0], [p[6], 1.0, 0.0], [p[7], p[8], 1.0]]
    return {"sensor": sensor, "S": p[0:3].tolist(), "b": p[3:6].tolist(), "T": T,
            "rmse_before": before, "rmse_after": after,
            "sigma": dict(zip(sem_fit.NAMES, s.tolist())), "G": G, "positions": int(len(y)),
            "units": "deg/s" if sensor == "gyro" else "g"}


MAG_COLUMNS = ["mag_x", "mag_y", "mag_z"]


def read_mag(path):
    """The magnetometer samples [mGauss] (n x 3) of a JSD CAN log, a ``.mat`` log or a CSV."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".mat":
        from tools import matlog
        arrays = matlog.load_arrays(path, CalibrationError)
        names = [n for n in arrays if n.split("[")[0] in ("MAGx", "MAGy", "MAGz")]
        if len(names) != 3:
            raise CalibrationError(f"{path}: the log has no magnetometer fields (MAGx, MAGy, MAGz)")
        return np.column_stack([arrays[n] for n in sorted(names)]).astype(float)
    from tools.can_log import is_can_csv, sensor_record
    if ext == ".csv" and not is_can_csv(path):
        from tools import csv_table
        names, data = csv_table.read(path, CalibrationError, what="magnetometer samples [mGauss]")
        if names not in (MAG_COLUMNS, ["t_s"] + MAG_COLUMNS):
            raise CalibrationError(f"{path}: needs the header {','.join(MAG_COLUMNS)} or t_s,{','.join(MAG_COLUMNS)} "
                                   f"(magnetometer samples [mGauss]), found {','.join(names)}")
        return data[:, -3:]
    m = sensor_record(path, 0, CalibrationError).mag["m"]
    if not len(m):
        raise CalibrationError(f"{path}: no magnetometer frames in the CAN log")
    return m


def fit_mag(path, lat=None, lon=None, alt=0.0, date=None, field_nT=None):
    """Hard and soft iron of the samples in ``path``; F from ``field_nT`` or WMM at the site."""
    from estimator import mag_fit
    from tools import unit_config
    if field_nT is None and (lat is None or lon is None or date is None):
        raise CalibrationError("calibrate mag: give the site (--lat, --lon, --date) for the field magnitude, or --field-nT")
    inc = 66.0
    if lat is not None and lon is not None and date is not None:
        F_model, inc, _, model = unit_config.wmm_field(lat, lon, alt, date)
        source = f"{model.split('/')[-1][:-4]} (pygeomag) at {lat:.4f} N {lon:.4f} E, {alt / 1000.0:.1f} km, {date.isoformat()}"
    if field_nT is not None:
        F_model, source = field_nT, "given (--field-nT)" + (
            "; inclination 66 deg assumed for the heading error (no site given)" if lat is None or lon is None
            or date is None else ", inclination " + source)
    F = F_model * 1e-2                                   # nT -> mGauss
    y = read_mag(path)
    try:
        p, s, cov, before, after, n, dropped = mag_fit.fit(y, F)
    except sem_fit.FitError as e:
        raise CalibrationError(f"{path}: {e}")
    h = mag_fit.heading_errors(p, cov, after, F, inc)
    W = mag_fit.w_matrix(p)
    return {"sensor": "mag", "hard_iron_mgauss": p[0:3].tolist(), "soft_iron_correction": W.tolist(),
            "sigma": dict(zip(mag_fit.NAMES, s.tolist())), "rmse_before": before, "rmse_after": after,
            "heading_error_deg": h, "field_mgauss": F, "inclination_deg": inc, "field_source": source,
            "samples": n, "samples_dropped": dropped, "units": "mGauss"}


def print_mag_report(r, stream):
    sg, b, W = r["sigma"], r["hard_iron_mgauss"], r["soft_iron_correction"]
    stream.write(f"magnetometer iron from {r['samples']} samples ({r['samples_dropped']} off the ellipsoid dropped), "
                 f"|W (y - b)| = F = {r['field_mgauss']:.2f} mGauss ({r['field_source']})\n")
    stream.write("  hard iron b = " + ", ".join(f"{b[i]:.3f} +- {sg['b_' + a]:.2g}" for i, a in enumerate("xyz")) + " mGauss\n")
    for i, a in enumerate("xyz"):
        stream.write(f"  W_{a}. = " + "  ".join(f"{W[i][j]:+.6f}" for j in range(3)) + "\n")
    h = r["heading_error_deg"]
    stream.write(f"  RMSE of |m| - F: {r['rmse_before']:.4g} mGauss before, {r['rmse_after']:.4g} after\n")
    stream.write(f"  heading error over a level turn: {h['before_rms_deg']:.3g} deg RMS ({h['before_max_deg']:.3g} max) "
                 f"before, {h['after_rms_deg']:.3g} deg RMS ({h['after_max_deg']:.3g} max) after\n")


def write(result, path):
    with open(path, "w") as f:
        json.dump(result, f, indent=1)


def print_report(r, stream):
    """The thesis' Tab. 8/9 as a report."""
    u = r["units"]
    stream.write(f"{r['sensor']} SEM from {r['positions']} positions, |u| = G = {r['G']:.9g} {u}\n")
    sg = r["sigma"]
    for i, ax in enumerate("xyz"):
        stream.write(f"  S_{ax} = {r['S'][i]:.7f} +- {sg['S_' + ax]:.2g}    b_{ax} = {r['b'][i]:.7f} +- {sg['b_' + ax]:.2g} {u}\n")
    T = r["T"]
    stream.write(f"  a_xy = {T[1][0]:.7f} +- {sg['a_xy']:.2g}   a_zx = {T[2][0]:.7f} +- {sg['a_zx']:.2g}   "
                 f"a_zy = {T[2][1]:.7f} +- {sg['a_zy']:.2g}\n")
    ratio = r["rmse_before"] / r["rmse_after"] if r["rmse_after"] > 0 else float("inf")
    stream.write(f"  RMSE of |u| - G: {r['rmse_before']:.4g} {u} before, {r['rmse_after']:.4g} {u} after ({ratio:.0f}x)\n")


def static_windows(t, gyr_dps, threshold_dps=0.5, min_static_s=10.0, trim_s=2.0):
    """[(i0, i1)] sample ranges where |rate| < threshold for at least ``min_static_s``, trimmed."""
    quiet = np.linalg.norm(gyr_dps, axis=1) < threshold_dps
    edges = np.flatnonzero(np.diff(np.concatenate([[0], quiet.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        if t[b - 1] - t[a] >= min_static_s:
            i0 = int(np.searchsorted(t, t[a] + trim_s))
            i1 = int(np.searchsorted(t, t[b - 1] - trim_s))
            if i1 > i0:
                out.append((i0, i1))
    return out


def export(can_log, out_dir, threshold_dps=0.5, min_static_s=10.0, trim_s=2.0, sem_params=None):
    """The positions CSVs (and the temperature CSV) of a JSD CAN log; returns (number of
    positions, the paths).  ``sem_params``: the accelerometer SEM the unit ran with (thesis)."""
    from mcu_twin.dsp import sem
    sem_params = sem_params or sem.THESIS_ACC
    from tools.can_log import sensor_record
    rec = sensor_record(can_log, 100, CalibrationError)
    t = rec.imu["t"]
    g = np.degrees(rec.imu["gyr"])
    a = rec.imu["acc"] / G0
    win = static_windows(t, g, threshold_dps, min_static_s, trim_s)
    if not win:
        raise CalibrationError(f"{can_log}: no static window of {min_static_s:g} s with |rate| < {threshold_dps:g} deg/s")
    paths = [export_temperature(rec, out_dir, sem_params)] if len(rec.temp["t_rx"]) >= 6 else []
    for name, x in (("accel_positions.csv", a), ("gyro_positions.csv", g)):
        p = os.path.join(out_dir, name)
        with open(p, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["x", "y", "z", "n"])
            for i0, i1 in win:
                m = x[i0:i1].mean(axis=0)
                w.writerow([repr(float(m[0])), repr(float(m[1])), repr(float(m[2])), i1 - i0])
        paths.append(p)
    return len(win), paths


UNIT_START_S = 2.0          # [s] of the unit's output left out: its FIR starts from zero
TEMP_COLUMNS = ["t_s", "acc_x_V", "acc_y_V", "acc_z_V", "temp_x_V", "temp_y_V", "temp_z_V"]


def read_temperature(path, rate_hz=10.0):
    """(n x 7) ``TEMP_COLUMNS`` of a CSV, or of ``tgins simulate --sensors`` output (``sensors.npz``:
    the raw accelerations back to volts, block means at ``rate_hz`` -- the fit needs no more)."""
    if os.path.splitext(path)[1].lower() != ".npz":
        return _read_table(path, TEMP_COLUMNS, "a static record: the channels' volts")
    from mcu_twin.drivers import ads1282
    names = ["t_s"] + [f"acc_{a}[g]" for a in "xyz"] + [f"temp_{a}[V]" for a in "xyz"]
    try:
        with np.load(path) as z:
            if not all(n in z.files for n in names):
                raise CalibrationError(f"{path}: not a 'tgins simulate --sensors' record with temperatures "
                                       f"(needs {', '.join(names)})")
            d = np.column_stack([np.asarray(z[n], dtype=float) for n in names])
            rate = float(z["rate_hz"]) if "rate_hz" in z.files else 1.0 / float(np.median(np.diff(d[:, 0])))
    except (OSError, ValueError) as e:
        raise CalibrationError(f"{path}: not a readable .npz file ({type(e).__name__})")
    d[:, 1:4] *= ads1282.V_PER_G
    k = max(1, int(round(rate / rate_hz)))
    m = (len(d) // k) * k
    return d[:m].reshape(-1, k, 7).mean(axis=1)


def fit_temperature(path):
    from estimator import temp_fit
    d = read_temperature(path)
    axes = []
    for i in range(3):
        try:
            axes.append(temp_fit.fit_axis(d[:, 1 + i], d[:, 4 + i]))
        except temp_fit.TempFitError as e:
            raise CalibrationError(f"{path}, axis {'xyz'[i]}: {e}")
    tau_ref = float(np.mean([a["tau_ref"] for a in axes]))
    # one tau_ref for the firmware: each axis' F re-referenced to it (F(tau) - F(tau_ref) is what it removes)
    return {"sensor": "temperature", "axes": axes, "samples": int(len(d)),
            "temperature": {"poly": [temp_fit.poly_abs(a) for a in axes], "tau_ref_v": tau_ref}}


def print_temperature_report(r, stream):
    from mcu_twin.drivers import ads1282
    stream.write(f"temperature model from {r['samples']} samples (thesis Tab. 7)\n")
    for ax, a in zip("xyz", r["axes"]):
        stream.write(f"  {ax}: degree {a['degree']}, A_s = {a['A_s']:.7f} V, tau_ref = {a['tau_ref']:.6f} V, "
                     f"std {a['std_before']:.3g} -> {a['std_after']:.3g} V "
                     f"({100 * a['std_after'] / a['std_before']:.1f} %; {a['std_after'] / ads1282.V_PER_G * 1e6:.1f} ug)\n")


def export_temperature(rec, out_dir, sem_params, rate_hz=10.0):
    """``temperature.csv`` of a ``SensorRecord``: see the module docstring."""
    from mcu_twin.drivers import ads1282
    from hil.world import sensors
    keep = rec.imu["t"] >= rec.imu["t"][0] + UNIT_START_S       # the FIR's ramp up from zero left out
    t = rec.imu["t"][keep]
    u = rec.imu["acc"][keep] / G0
    y = sensors.sem_inverse(sem_params, u)                       # the raw reading [g]
    volts = y * ads1282.V_PER_G
    taus = []
    for i in range(3):
        sel = rec.temp["axis"] == i
        tt, c = rec.temp["t_rx"][sel], rec.temp["c"][sel]
        if len(tt) < 2:
            raise CalibrationError("fewer than two temperature readings in the CAN log")
        taus.append(np.interp(t, tt, (c + ads1282.KELVIN_OFFSET) * ads1282.V_PER_K))
    k = max(1, int(round(1.0 / (rate_hz * float(np.median(np.diff(t)))))))
    m = (len(t) // k) * k
    block = lambda x: x[:m].reshape(-1, k).mean(axis=1)          # noqa: E731
    cols = [block(t)] + [block(volts[:, i]) for i in range(3)] + [block(x) for x in taus]
    p = os.path.join(out_dir, "temperature.csv")
    with open(p, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TEMP_COLUMNS)
        for row in zip(*cols):
            w.writerow([repr(float(v)) for v in row])
    return p
