"""The one MATLAB log writer: decoded data messages -> ``log_YYYY-mm-dd_hhmmss.mat`` (SPEC 7).

One column array per field of the info message.  MATLAB variable names cannot
hold brackets, so a field ``ACCx[g]`` becomes the variable ``ACCx`` with its
unit in ``units.ACCx = 'g'``; ``field_names`` keeps the announced names in
order.  A recording (``save_recording``: ``tgins demo``, ``record`` and ``parse``
all write through it) adds, documented in docs/pc_program.md:

* ``time_s`` [s] and ``time_ms`` [ms]: the unit's time field in both units;
* ``info``: the info message's content as received, ``unit_name``;
* ``status_text`` (cell of strings), ``status_time_s`` (the unit's time: that of the
  data message before it; before the first one, the first one's time less the time
  between their receipts -- NaN when parsed from a file, which has no receipt times),
  ``status_index`` (data messages before it), ``status_rx_s`` (host receipt time
  after the recording's start; NaN when parsed from a file);
* ``counters``: messages taken, frames and CRC failures dropped, bytes;
* ``recording_start``: ISO time of the recording's start (the file name's).

Written uncompressed (MAT v5): a 1 h log is ~80 MB and ``tgins parse`` stays at
disk speed (zlib would take seconds).
"""
import re

import numpy as np
import scipy.io


def var_name(field):
    """``ACCx[g]`` -> (``ACCx``, ``g``); a valid MATLAB identifier."""
    m = re.match(r"^([^\[]*)(?:\[(.*)\])?$", field)
    base, unit = m.group(1).strip(), m.group(2) or ""
    base = re.sub(r"\W", "_", base) or "field"
    if not base[0].isalpha():
        base = "f_" + base
    return base, unit


def log_arrays(names, records):
    """Dict field name -> numpy array (float64; the time field int64) from decoded tuples, or from
    a dict of arrays (``Recorder.arrays()``)."""
    out = {}
    for k, n in enumerate(names):
        col = records[n] if isinstance(records, dict) else [r[k] for r in records]
        out[n] = np.asarray(col, dtype=np.int64 if n.startswith("time") else float)
    return out


def save(path, names, records, extra=None, compress=True):
    """``records``: decoded tuples, or a dict of arrays by field name."""
    arrays = log_arrays(names, records)
    mat = {"field_names": np.array(list(names), dtype=object), "units": {}}
    for n in names:
        v, u = var_name(n)
        mat[v] = arrays[n]                       # float64 already (time: int64), no copy
        mat["units"][v] = u
    if extra:
        mat.update(extra)
    scipy.io.savemat(path, mat, do_compression=compress, oned_as="column")
    return arrays


def load(path):
    """Dict announced field name -> array, from a log written by ``save``."""
    m = scipy.io.loadmat(path, squeeze_me=True)
    out = {}
    for n in m["field_names"]:
        v, _ = var_name(str(n))
        out[str(n)] = np.atleast_1d(m[v])
    return out


def save_recording(path, rec, start=None, rx_origin=None):
    """A ``tools.recorder.Recorder``'s log (closed or not) -> ``path``; ``start``: the recording's
    start (datetime); ``rx_origin``: the receipt time that is 0 in ``status_rx_s`` (None: NaN).
    Returns the arrays (field name -> array)."""
    names = rec.layout.names if rec.layout else ()
    arrays = rec.arrays() if names else {}
    time_name = next((n for n in names if n.startswith("time")), None)
    t_ms = np.asarray(arrays[time_name], dtype=np.int64) if time_name else np.zeros(0, np.int64)
    status = [(k, t, f) for (t, f), k in zip(rec.texts, rec.text_records) if len(f) > 1 and f[0] == "004"]
    idx = np.array([k for k, _, _ in status], dtype=np.int64)
    before = np.full(len(idx), np.nan)
    have = (idx > 0) & (idx <= len(t_ms))
    before[have] = t_ms[idx[have] - 1] / 1000.0
    rx = np.array([np.nan if t is None or rx_origin is None else t - rx_origin for _, t, _ in status], dtype=float)
    if len(t_ms) and rec.first_data_t is not None and rx_origin is not None:
        early = (idx == 0) & np.isfinite(rx)       # before any data: the first one's time less the receipt gap
        before[early] = t_ms[0] / 1000.0 - (rec.first_data_t - rx_origin - rx[early])
    info = next((f for _, f in reversed(rec.texts) if f and f[0] == "002"), None)
    extra = {
        "time_s": t_ms / 1000.0, "time_ms": t_ms,
        "info": ";".join(info) + ";" if info else "", "unit_name": info[1] if info and len(info) > 1 else "",
        "status_text": np.array([f[1] for _, _, f in status], dtype=object),
        "status_time_s": before, "status_index": idx, "status_rx_s": rx,
        "counters": {k: float(v) for k, v in rec.counters().items()},
        "recording_start": start.isoformat() if start else "",
    }
    save(path, names, arrays, extra, compress=False)
    return arrays


class LogError(ValueError):
    """A file that is not a log ``save_recording`` wrote (or MATLAB could read as one)."""


def load_arrays(path, error=None):
    """The arrays of a recording (``load_recording``), a ``LogError`` raised as ``error`` (a
    ValueError subclass of the caller's, one line)."""
    try:
        return load_recording(path)[0]
    except LogError as e:
        if error is None:
            raise
        raise error(str(e))


def load_recording(path):
    """``(arrays, meta)`` of a recording: arrays by announced field name, ``meta`` with ``units``
    (field -> unit), ``info``, ``status`` [(unit time [s], None before any data message; text)],
    ``counters``, ``recording_start``.
    A file that is not such a log raises ``LogError`` (one line)."""
    try:
        m = scipy.io.loadmat(path, squeeze_me=True, chars_as_strings=True)
    except Exception as e:          # scipy raises ValueError, TypeError, OSError, zlib errors for damage
        raise LogError(f"{path}: not a readable .mat file ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
    if "field_names" not in m:
        raise LogError(f"{path}: a .mat file but not a TG-INS log (no field_names)")
    try:
        names = [str(n) for n in np.atleast_1d(m["field_names"])]
        arrays = {n: np.atleast_1d(m[var_name(n)[0]]) for n in names}
        texts = [str(t) for t in np.atleast_1d(m.get("status_text", np.array([], dtype=object)))]
        times = np.atleast_1d(m.get("status_time_s", np.full(len(texts), np.nan))).astype(float)
    except (KeyError, ValueError, TypeError) as e:
        raise LogError(f"{path}: a damaged TG-INS log ({type(e).__name__}: {e})")
    if len({len(v) for v in arrays.values()}) > 1:
        raise LogError(f"{path}: a damaged TG-INS log (fields of different lengths)")
    counters = {}
    c = m.get("counters")
    if c is not None and getattr(c, "dtype", None) is not None and c.dtype.names:
        counters = {k: float(np.asarray(c[k]).item()) for k in c.dtype.names}
    meta = {"units": {n: var_name(n)[1] for n in names}, "info": str(m.get("info", "")), "counters": counters,
            "status": [(None if t != t else t, x) for t, x in zip(times.tolist(), texts)], "recording_start": str(m.get("recording_start", ""))}
    return arrays, meta
