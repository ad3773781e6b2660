"""The one MATLAB log writer: decoded data messages -> ``log_YYYY-mm-dd_hhmmss.mat`` (SPEC 7).

One column array per field of the info message.  MATLAB variable names cannot
hold brackets, so a field ``ACCx[g]`` becomes the variable ``ACCx`` with its
unit in ``units.ACCx = 'g'``; ``field_names`` keeps the announced names in
order.  Used by ``tgins demo`` now, and by record/parse/replay (ROADMAP).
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


def save(path, names, records, extra=None):
    """``records``: decoded tuples, or a dict of arrays by field name."""
    arrays = log_arrays(names, records)
    mat = {"field_names": np.array(list(names), dtype=object), "units": {}}
    for n in names:
        v, u = var_name(n)
        mat[v] = arrays[n]                       # float64 already (time: int64), no copy
        mat["units"][v] = u
    if extra:
        mat.update(extra)
    scipy.io.savemat(path, mat, do_compression=True, oned_as="column")
    return arrays


def load(path):
    """Dict announced field name -> array, from a log written by ``save``."""
    m = scipy.io.loadmat(path, squeeze_me=True)
    out = {}
    for n in m["field_names"]:
        v, _ = var_name(str(n))
        out[str(n)] = np.atleast_1d(m[v])
    return out
