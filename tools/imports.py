"""Other people's drives into a ``SensorRecord``: KF-GINS text files and a documented CSV (issue 13).

Liberal in what they accept: comment lines (``#``, ``%``, ``//``), header lines (a first field
that is not a number), comma, semicolon or whitespace separators, ``.gz`` files, gaps in time.
Strict in what they check, with one line naming the file and line: equal column counts, time
strictly increasing, units plausible (angle increments in rad, a specific force near 1 g at
rest, latitude/longitude in degrees).

Formats (docs/smoother.md):
* IMU, KF-GINS: ``t [s], dtheta x y z [rad], dv x y z [m/s]`` -- increments over the interval
  ending at ``t``, axes forward-right-down; ``--imu-kind rates`` reads ``t, wx wy wz [rad/s],
  ax ay az [m/s^2]`` (samples at ``t``); ``--axes flu|rfu`` turns other axes to FRD;
* the CSV: the same columns, comma-separated, one header line of names allowed (any names: the
  columns are by position);
* GNSS, KF-GINS: ``t, lat [deg], lon [deg], h [m] (ellipsoidal), std N E D [m]`` (the stds
  optional); the epoch is ``t`` (time-tagged: no latency);
* reference, KF-GINS ``.nav``: ``week, t, lat, lon, h, vn, ve, vd, roll, pitch, yaw`` (deg);
  10 columns (without the week) are read too.
Times in the outputs are seconds from the first IMU sample (``t0``).
"""
import gzip
import math
import os
import re

import numpy as np

from estimator.sensor_record import SensorRecord
from tools.bench import BenchError, compare

G0 = 9.80665
SPLIT = re.compile(r"[,;\s]+")
AXES = {"frd": np.eye(3), "flu": np.diag([1.0, -1.0, -1.0]),
        "rfu": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])}


class DataError(BenchError):
    """Data the importers cannot take: one line naming the file (and line)."""


def read_table(path, min_cols, what):
    """Numeric rows of a text file -> (array, line numbers)."""
    opener = gzip.open if path.endswith(".gz") else open
    rows, lines, ncol = [], [], None
    try:
        with opener(path, "rt", errors="replace") as f:
            for no, line in enumerate(f, 1):
                s = line.strip()
                if not s or s[0] in "#%" or s.startswith("//"):
                    continue
                parts = [p for p in SPLIT.split(s) if p]
                try:
                    vals = [float(p) for p in parts]
                except ValueError:
                    if not rows:
                        continue                # a header line
                    raise DataError(f"{path} line {no}: not a number in {s[:60]!r}")
                if ncol is None:
                    ncol = len(vals)
                    if ncol < min_cols:
                        raise DataError(f"{path} line {no}: {ncol} columns, a {what} file needs {min_cols}")
                elif len(vals) != ncol:
                    raise DataError(f"{path} line {no}: {len(vals)} columns, the file began with {ncol}")
                rows.append(vals)
                lines.append(no)
    except OSError as e:
        raise DataError(f"cannot read {path}: {e.strerror or e}")
    if len(rows) < 2:
        raise DataError(f"{path}: {len(rows)} data rows: not a {what} file")
    return np.array(rows, dtype=float), lines


def _increasing(path, t, lines):
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if len(bad):
        raise DataError(f"{path} line {lines[bad[0] + 1]}: time {t[bad[0] + 1]:.6f} does not increase "
                           f"(previous {t[bad[0]]:.6f})")


def read_imu(path, kind="increments", axes="frd", rate_hz=None):
    """-> (t [s], gyr [rad/s], acc [m/s^2]) in FRD axes."""
    a, lines = read_table(path, 7, "IMU")
    t = a[:, 0]
    _increasing(path, t, lines)
    if kind == "increments":
        dt = np.diff(t, prepend=t[0] - (1.0 / rate_hz if rate_hz else np.median(np.diff(t))))
        gyr, acc = a[:, 1:4] / dt[:, None], a[:, 4:7] / dt[:, None]
    elif kind == "rates":
        gyr, acc = a[:, 1:4], a[:, 4:7]
    else:
        raise DataError(f"--imu-kind {kind!r}: increments or rates")
    R = AXES[axes]
    gyr, acc = gyr @ R.T, acc @ R.T
    if rate_hz:
        med = 1.0 / float(np.median(np.diff(t)))
        if abs(med - rate_hz) > 0.1 * rate_hz:
            raise DataError(f"{path}: the samples come at {med:.1f} Hz, not the --imu-rate {rate_hz:g} Hz")
    g = float(np.median(np.linalg.norm(acc, axis=1)))
    if not 8.5 < g < 11.0:
        hint = " (increments given as rates, or rates as increments? --imu-kind)" if kind else ""
        raise DataError(f"{path}: the specific force's median magnitude is {g:.3g} m/s^2, not ~9.8: "
                           f"not m/s (a g unit? the wrong --imu-kind?){hint}")
    w = float(np.percentile(np.linalg.norm(gyr, axis=1), 99))
    if w > 10.0:
        raise DataError(f"{path}: angular rates of {w:.3g} rad/s: the gyro columns look like degrees, not radians")
    return t, gyr, acc


def read_gnss(path):
    """-> (t [s], lat, lon [rad], h [m], std (n x 3) [m] or None)."""
    a, lines = read_table(path, 4, "GNSS")
    t = a[:, 0]
    _increasing(path, t, lines)
    lat, lon = a[:, 1], a[:, 2]
    if np.any(np.abs(lat) > 90.0) or np.any(lon < -180.0) or np.any(lon > 360.0):
        raise DataError(f"{path}: latitude/longitude out of range: columns 2-3 must be degrees")
    std = a[:, 4:7] if a.shape[1] >= 7 else None
    return t, np.radians(lat), np.radians(lon), a[:, 3], std


def read_nav(path, t0=0.0):
    """A reference trajectory (.nav) -> a truth dict (``estimator.metrics`` keys), times from ``t0``."""
    a, lines = read_table(path, 10, "reference (.nav)")
    if a.shape[1] >= 11:
        a = a[:, 1:11]
    t = a[:, 0] - t0
    _increasing(path, t, lines)
    return {"t": t, "lat_deg": a[:, 1], "lon_deg": a[:, 2], "alt_m": a[:, 3], "vel_ned_mps": a[:, 4:7],
            "roll_deg": a[:, 7], "pitch_deg": a[:, 8], "yaw_deg": a[:, 9]}


def record(imu_path, gnss_path, kind="increments", axes="frd", rate_hz=None):
    """The two files as one ``SensorRecord`` (times from the first IMU sample) and that ``t0``."""
    t, gyr, acc = read_imu(imu_path, kind, axes, rate_hz)
    tg, lat, lon, h, std = read_gnss(gnss_path)
    t0 = float(t[0])
    if tg[-1] < t[0] or tg[0] > t[-1]:
        raise DataError(f"{gnss_path}: its times ({tg[0]:.1f}-{tg[-1]:.1f} s) do not overlap the IMU's "
                           f"({t[0]:.1f}-{t[-1]:.1f} s)")
    e = np.zeros(0)
    rec = SensorRecord({"t": t - t0, "gyr": gyr, "acc": acc}, {"t_rx": tg - t0, "lat": lat, "lon": lon, "h": h},
                       {"t_rx": e, "vn": e, "ve": e}, {"t_rx": e, "m": np.zeros((0, 3))},
                       source=os.path.basename(imu_path))
    rec.gnss_std = std
    return rec, t0


def unit_config_for(cfg, rec, lever=None):
    """The unit configuration for imported data: the IMU's figures of ``cfg`` (the user's
    --unit-config), the GNSS section from the file's own standard deviations (median; time-tagged:
    no latency; correlated part a third of the total), the antenna lever arm ``lever``, no
    magnetometer, no standstill or car constraints (unknown vehicle)."""
    from mcu_twin.config import UnitConfig
    v = {s: dict(cfg.values[s]) for s in cfg.values}
    std = getattr(rec, "gnss_std", None)
    if std is not None and len(std):
        sh = float(np.median(np.hypot(std[:, 0], std[:, 1]) / math.sqrt(2.0)))
        sv = float(np.median(std[:, 2]))
        v["gps"].update({"cep_m": max(sh, 0.005) * 1.1774, "vertical_factor": max(sv / max(sh, 0.005), 0.5),
                         "corr_sigma_m": max(sh, 0.005) / 3.0})
    v["gps"].update({"latency_s": 0.0, "latency_sigma_s": 0.002, "latency_jitter_s": 0.0})
    if lever is not None:
        v["install"]["gps_antenna_m"] = [float(x) for x in lever]
    v["filter"].update({"zupt": 0, "nhc": 0})
    return UnitConfig(v)


def bench(a, cfg, out_dir):
    """``tgins bench --imu --gnss``: the twin's EKF and the smoother on imported data."""
    import time

    from estimator import ekf_run
    lever = _triple(a.lever, "--lever") if a.lever else None
    init_att = _triple(a.init_att, "--init-att") if a.init_att else None
    init_vel = _triple(a.init_vel, "--init-vel") if a.init_vel else (0.0, 0.0, 0.0)
    rec, t0 = record(a.imu, a.gnss, a.imu_kind, a.axes, a.imu_rate)      # a DataError is a BenchError
    truth = read_nav(a.truth, t0) if a.truth else None
    ucfg = unit_config_for(cfg, rec, lever)
    t1 = time.perf_counter()
    try:
        log, probe, counts = ekf_run.run(rec, ucfg, init_att, init_vel, a.align_s)
    except ValueError as e:
        raise BenchError(str(e))
    wall = time.perf_counter() - t1
    rep = {"input": os.path.abspath(a.imu), "duration_s": rec.duration_s, "t0_s": t0,
           "ekf_realtime_factor": rec.duration_s / wall if wall > 0 else float("inf")}
    rep.update(counts)
    return compare(out_dir, ucfg, rec, log, probe, truth, rep, plot=not a.no_plots,
                   init_s=0.0 if init_att is not None else a.align_s)


def _triple(text, what):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3:
        raise BenchError(f"{what} takes three numbers, x,y,z")
    return v
