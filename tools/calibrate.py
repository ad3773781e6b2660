"""``tgins calibrate accel|gyro|export``: the sensor error model from a multi-position static
dataset, and the dataset from a run (SPEC 4.2, thesis Tab. 8/9; DESIGN 4).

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


def read_positions(path):
    """(y [n x 3], n [n]) of a positions CSV with the header ``x,y,z,n``."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise CalibrationError(f"cannot read {path!r}: {e.strerror or e}")
    if not rows or [h.strip() for h in rows[0]] != ["x", "y", "z", "n"]:
        raise CalibrationError(f"{path}: needs the header x,y,z,n (one row per position: the axes' means and "
                               f"the sample count), found {','.join(rows[0]) if rows else 'nothing'}")
    try:
        d = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
    except ValueError as e:
        raise CalibrationError(f"{path}: a value is not a number ({e})")
    if d.ndim != 2 or d.shape[1] != 4:
        raise CalibrationError(f"{path}: every row needs four values x,y,z,n")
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


def export(can_log, out_dir, threshold_dps=0.5, min_static_s=10.0, trim_s=2.0):
    """The positions CSVs of a JSD CAN log; returns (number of positions, their paths)."""
    from estimator.sensor_record import from_can
    from hil.rigs.can_replay import CanLogError, read_log
    try:
        rec = from_can(read_log(can_log))
    except CanLogError as e:
        raise CalibrationError(str(e))
    t = rec.imu["t"]
    if len(t) < 100:
        raise CalibrationError(f"{can_log}: {len(t)} inertial samples (not a JSD CAN log?)")
    g = np.degrees(rec.imu["gyr"])
    a = rec.imu["acc"] / G0
    win = static_windows(t, g, threshold_dps, min_static_s, trim_s)
    if not win:
        raise CalibrationError(f"{can_log}: no static window of {min_static_s:g} s with |rate| < {threshold_dps:g} deg/s")
    paths = []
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
