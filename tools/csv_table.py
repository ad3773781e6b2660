"""A numeric CSV with a header row, read with one-line errors (``tgins allan``, ``tgins calibrate``)."""
import csv

import numpy as np


def read(path, error=ValueError, header=None, what="numbers under a header row"):
    """``(names, data [rows x columns])``; ``header``: the column names the file must have;
    ``error``: the ValueError subclass raised, with one line saying what is wrong."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise error(f"cannot read {path!r}: {e.strerror or e}")
    names = [h.strip() for h in rows[0]] if rows else []
    if header is not None and names != list(header):
        raise error(f"{path}: needs the header {','.join(header)} ({what}), found {','.join(names) or 'nothing'}")
    if len(rows) < 2:
        raise error(f"{path}: a CSV needs a header row and data rows ({what})")
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
    except ValueError as e:
        raise error(f"{path}: a value is not a number ({e})")
    if data.ndim != 2 or data.shape[1] != len(names):
        raise error(f"{path}: every row needs {len(names)} values ({','.join(names)})")
    return names, data
