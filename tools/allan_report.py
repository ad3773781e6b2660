"""``tgins allan DATA``: the Allan deviation and noise parameters of sensor records (SPEC 4.3).

DATA is one of:
* a python-can log of the measurement unit's CAN output (``.asc``, ``.log``, ``.blf``, python-can
  ``.csv`` -- ``tgins simulate --can-log``, a real logger): the six inertial channels decoded
  with the JN's own decoder, ``GYRx[deg/s]`` ... ``ACCz[g]``, at their 100 Hz;
* a ``.mat`` log our tools wrote (``tgins record/parse/demo``): its announced fields;
* ``sensors.npz`` of ``tgins simulate --sensors HZ``: the raw sensors' bin means at their rate,
  no FIR; by default the six inertial ones (``gyro_x[deg/s]`` ... ``acc_z[g]``), the
  temperature channels (``temp_x[V]`` ...) by ``--column``;
* a CSV with a header row: its numeric columns; the rate from ``--rate`` or a time column
  (``t_s``, ``t``, ``time_s`` in seconds, ``time[ms]`` / ``time_ms`` in ms).

``--column NAME`` (repeatable; the name with or without its ``[unit]``) picks the signals; by
default the six inertial channels of a CAN log or ``.mat`` log, every numeric column of a CSV.
The unit in a name's brackets chooses the datasheet units (``deg/s``: deg/sqrt(h), deg/h; ``g``:
m/s/sqrt(h), ug).  ``--min-tau`` [s] leaves out the shortest clusters: the unit's 100 Hz output
has passed the 30 Hz FIR, which lowers the deviation below ~0.1 s (default 0.1 s for CAN and
``.mat`` data, 0 for CSV).  ``--skip`` [s] leaves out the record's start: the unit's FIR starts
from zero, so its first output samples ramp from 0 to the signal -- on the axis that carries 1 g
a step that shows as a large 1/tau term (default 1 s for CAN and ``.mat`` data, 0 for CSV).
Writes ``DIR/allan.json`` ({signal: parameters, curve}) and ``DIR/allan.png``.
"""
import json
import math
import os

import numpy as np

from estimator import allan as av

TIME_COLUMNS = {"t_s": 1.0, "t": 1.0, "time_s": 1.0, "time[s]": 1.0, "time[ms]": 1e-3, "time_ms": 1e-3}
INERTIAL = ("GYRx[deg/s]", "GYRy[deg/s]", "GYRz[deg/s]", "ACCx[g]", "ACCy[g]", "ACCz[g]")
FIR_MIN_TAU_S = 0.1
UNIT_SKIP_S = 1.0           # [s] the unit's output from its start: the FIR's ramp up from zero


class AllanInputError(ValueError):
    """Data ``tgins allan`` cannot read or use; one line."""


def _rate_from_time(t, scale, what):
    t = np.asarray(t, dtype=float) * scale
    if len(t) < 2 or not np.all(np.isfinite(t)):
        raise AllanInputError(f"{what}: its time column is too short or not finite")
    dt = np.diff(t)
    med = float(np.median(dt))
    if not med > 0:
        raise AllanInputError(f"{what}: its time column does not increase")
    if np.max(np.abs(dt - med)) > 0.5 * med:
        raise AllanInputError(f"{what}: samples not evenly spaced (steps {dt.min():g} .. {dt.max():g} s); "
                              f"an Allan deviation needs a constant rate")
    return 1.0 / med


def read(path, rate=None):
    """``(columns {name: array}, rate [Hz], default names, default min tau [s], default skip [s])``."""
    if not os.path.isfile(path):
        raise AllanInputError(f"no such file {path!r}")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".mat":
        from tools import matlog
        arrays = matlog.load_arrays(path, AllanInputError)
        tname = next((n for n in arrays if n.startswith("time")), None)
        r = rate or (_rate_from_time(arrays[tname], 1e-3, path) if tname else None)
        return ({n: v for n, v in arrays.items() if n != tname}, r, [n for n in INERTIAL if n in arrays], FIR_MIN_TAU_S,
                UNIT_SKIP_S)
    if ext == ".npz":
        return _read_npz(path, rate)
    from tools.can_log import is_can_csv
    if ext == ".csv" and not is_can_csv(path):
        return _read_csv(path, rate)
    return _read_can(path, rate)


def _read_npz(path, rate):
    """``tgins simulate --sensors`` output: the sensors' bin means, no FIR (nothing to skip)."""
    try:
        with np.load(path) as z:
            d = {k: np.asarray(z[k], dtype=float) for k in z.files}
    except Exception as e:             # numpy raises ValueError, OSError, zipfile errors for damage
        raise AllanInputError(f"{path}: not a readable .npz file ({type(e).__name__})")
    r = rate or (float(d["rate_hz"]) if "rate_hz" in d else None)
    cols = {k: v for k, v in d.items() if v.ndim == 1 and k not in ("t_s", "rate_hz")}
    return cols, r, [k for k in cols if k.startswith(("gyro_", "acc_"))], 0.0, 0.0


def _read_csv(path, rate):
    from tools import csv_table
    names, data = csv_table.read(path, AllanInputError)
    cols = {n: data[:, i] for i, n in enumerate(names)}
    tname = next((n for n in names if n in TIME_COLUMNS), None)
    if rate is None:
        if tname is None:
            raise AllanInputError(f"{path}: no time column ({', '.join(TIME_COLUMNS)}) and no --rate")
        rate = _rate_from_time(cols[tname], TIME_COLUMNS[tname], path)
    return {n: v for n, v in cols.items() if n != tname}, rate, [n for n in names if n != tname], 0.0, 0.0


def _read_can(path, rate):
    from tools.can_log import sensor_record
    rec = sensor_record(path, 18, AllanInputError)
    t = rec.imu["t"]
    r = rate or _rate_from_time(t, 1.0, path)
    g, a = rec.imu["gyr"] * 180.0 / math.pi, rec.imu["acc"] / av.G0
    cols = dict(zip(INERTIAL, [g[:, 0], g[:, 1], g[:, 2], a[:, 0], a[:, 1], a[:, 2]]))
    return cols, r, list(INERTIAL), FIR_MIN_TAU_S, UNIT_SKIP_S


def _pick(cols, wanted):
    out = []
    by_base = {n.split("[")[0]: n for n in cols}
    for w in wanted:
        n = w if w in cols else by_base.get(w)
        if n is None:
            raise AllanInputError(f"--column {w!r}: not in the data (it has {', '.join(cols)})")
        out.append(n)
    return out


def run(path, out_dir, rate=None, columns=None, min_tau=None, plot=True, skip_s=None):
    """Analyse ``path``; writes allan.json (and allan.png); returns {signal: result}."""
    cols, r, default, tau_min, skip = read(path, rate)
    if r is None:
        raise AllanInputError(f"{path}: no rate (give --rate HZ)")
    names = _pick(cols, columns) if columns else default
    if not names:
        raise AllanInputError(f"{path}: no signal to analyse (give --column NAME)")
    tau_min = tau_min if min_tau is None else min_tau
    k0 = int(round((skip if skip_s is None else skip_s) * r))
    results = {}
    for n in names:
        unit = n[n.index("[") + 1:n.rindex("]")] if "[" in n and n.endswith("]") else ""
        try:
            results[n] = av.analyse(cols[n][k0:], r, unit, tau_min=tau_min)
        except av.AllanError as e:
            raise AllanInputError(f"{n}: {e}")
    with open(os.path.join(out_dir, "allan.json"), "w") as f:
        json.dump(results, f, indent=1)
    if plot:
        from tools import plots
        plots.allan(results, os.path.join(out_dir, "allan.png"))
    return results


def print_summary(results, stream):
    stream.write("%-14s %8s %9s  %-28s %-28s\n" % ("signal", "rate Hz", "length s", "N (white)", "B (instability)"))
    for n, r in results.items():
        u = r["unit"]
        if u == "deg/s":
            nn, bb = "%.5f deg/sqrt(h)" % r["arw_deg_sqrt_h"], "%.4f deg/h" % r["bias_instability_deg_h"]
        elif u == "g":
            nn, bb = "%.5f m/s/sqrt(h)" % r["vrw_mps_sqrt_h"], "%.2f ug" % r["bias_instability_ug"]
        else:
            nn, bb = "%.4g %s/sqrt(s)" % (r["N"], u), "%.4g %s" % (r["B"], u)
        stream.write("%-14s %8.1f %9.0f  %-28s %-28s  K %.3g  Q %.3g  R %.3g\n" % (
            n, r["rate_hz"], r["duration_s"], nn, bb, r["K"], r["Q"], r["R"]))
