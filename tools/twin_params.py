"""Parameters files for the firmware twin: every thesis constant is a default a file replaces.

JSON, all keys optional (missing ones keep the thesis values):

    {"accel": {"S": [3], "b": [3] [g], "T": [[3x3]]},        # SEM, SPEC 4.2 (T lower-triangular)
     "gyro":  {"S": [3], "b": [3] [deg/s], "T": [[3x3]]},
     "temperature": {"poly": [[5] x 3], "tau_ref_v": 0.313}, # SPEC 4.1: F(tau) highest power first
     "fir": "thesis" | "kaiser_b3"}                          # SPEC 4.4

``accel``/``gyro`` use the format `tgins calibrate accel|gyro` writes (DESIGN 4), and the file it
writes loads as it is (its ``sensor`` key says which: ``{"sensor": "accel", "S": .., "b": .., "T": ..,
"rmse_before": ..}``).  ``load(path)`` returns keyword arguments for ``mcu_twin.units.jsd.Jsd``;
``load_all(paths)`` merges several files (a later one wins); a bad file raises ``ValueError`` with
one line saying what is wrong.
"""
import json

from mcu_twin.dsp import fir, tempcomp


def _sem(d, name):
    try:
        S = [float(x) for x in d["S"]]
        b = [float(x) for x in d["b"]]
        T = [[float(x) for x in row] for row in d.get("T", [[1, 0, 0], [0, 1, 0], [0, 0, 1]])]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{name}: needs S [3], b [3] and optionally T [3x3] numbers")
    if len(S) != 3 or len(b) != 3 or len(T) != 3 or any(len(r) != 3 for r in T):
        raise ValueError(f"{name}: S and b need 3 values, T 3x3")
    if any(T[i][j] != 0.0 for i in range(3) for j in range(i + 1, 3)) or any(T[i][i] != 1.0 for i in range(3)):
        raise ValueError(f"{name}: T must be lower-triangular with ones on the diagonal (SPEC 4.2)")
    return (tuple(S), tuple(b), (T[1][0], T[2][0], T[2][1]))


def load(path):
    try:
        with open(path) as f:
            d = json.load(f)
    except OSError as e:
        raise ValueError(f"cannot read parameters file {path!r}: {e.strerror}")
    except json.JSONDecodeError as e:
        raise ValueError(f"parameters file {path!r} is not JSON: {e.msg} at line {e.lineno}")
    if not isinstance(d, dict):
        raise ValueError("parameters file: the top level must be an object")
    if d.get("sensor") in ("accel", "gyro"):         # a `tgins calibrate accel|gyro` result
        return {"sem_acc" if d["sensor"] == "accel" else "sem_gyro": _sem(d, d["sensor"])}
    if d.get("sensor") == "temperature":             # a `tgins calibrate temperature` result: its model
        d = {"temperature": d.get("temperature", {})}
    elif "sensor" in d:
        raise ValueError(f"parameters file {path!r}: sensor must be accel, gyro or temperature")
    kw = {}
    if "accel" in d:
        kw["sem_acc"] = _sem(d["accel"], "accel")
    if "gyro" in d:
        kw["sem_gyro"] = _sem(d["gyro"], "gyro")
    if "temperature" in d:
        t = d["temperature"]
        poly = tempcomp.THESIS_POLY
        if "poly" in t:
            poly = t["poly"]
            if len(poly) != 3 or any(len(p) != 5 for p in poly):
                raise ValueError("temperature.poly: three polynomials of 5 coefficients (highest power first)")
            poly = tuple(tuple(float(c) for c in p) for p in poly)
        tau_ref = float(t["tau_ref_v"]) if "tau_ref_v" in t else tempcomp.TAU_REF_DEFAULT
        # re-expanded here, in double: the unit takes the expansion (mcu_twin.dsp.tempcomp)
        kw["temp_d"] = tuple(tempcomp.reexpand(p, tau_ref) for p in poly)
        kw["tau_ref"] = tau_ref
    if "fir" in d:
        if d["fir"] not in fir.DESIGNS:
            raise ValueError(f"fir: one of {', '.join(fir.DESIGNS)}")
        kw["fir_design"] = d["fir"]
    unknown = set(d) - {"accel", "gyro", "temperature", "fir"}
    if unknown:
        raise ValueError(f"parameters file: unknown keys {sorted(unknown)}")
    return kw


def load_all(paths):
    """Several parameters files merged into one set of keyword arguments (a later file wins)."""
    kw = {}
    for p in paths:
        kw.update(load(p))
    return kw
