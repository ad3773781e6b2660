"""Run the JSD firmware inside a real MicroPython on the identical port traffic (host side).

The CPython run (a ``JsdRig`` with ``record_hal=True``) records every port
interaction (hil/replay/hal_log.py).  ``replay`` writes that log, loads ``mcu_twin``
into the MicroPython WebAssembly interpreter (hil/replay/micropython.py), runs
hil/replay/mpy/jsd_main.py there -- the same ``Jsd`` class on ports that feed the
recorded inputs and answers and check every request against the recording --
and compares the CAN frames with the CPython run's: same ids in the same
order, values equal within float32 rounding.  The world does not react to
the MicroPython firmware itself; it does not need to, because any request
that differs from the CPython firmware's stops the replay with the place.
"""
import struct

import numpy as np

from hil.replay.micropython import run_replay
from mcu_twin.link import can_frames as cf


class ReplayMismatch(RuntimeError):
    """The MicroPython firmware asked something else of the hardware, or sent other CAN frames."""


def _values(can_id, data):
    v = cf.unpack(can_id, data)
    return np.array(v, dtype=float) if v is not None else np.frombuffer(data, np.uint8).astype(float)


def replay(rig, events_path, heap_bytes=64 * 1024 * 1024, unit_kwargs=None, runtime="micropython"):
    """Replay ``rig``'s recorded port traffic into MicroPython; returns a summary dict.

    ``unit_kwargs``: the parameters the CPython unit was built with (tools/twin_params.py);
    ``runtime``: "micropython" (the WebAssembly build, double) or "m4-float32" (the float32
    Cortex-M4F build in QEMU, ``hil.replay.qemu``: then also the handlers' budgets)."""
    if rig.hal is None:
        raise ValueError("the rig was not built with record_hal=True")
    with open(events_path, "wb") as f:
        f.write(rig.hal.buf)
    unit_kw = dict(unit_kwargs or {}, imu_only=rig.unit.imu_only, boot_wait_us=rig.unit.boot_wait_us,
                   power_up_us=rig.power_up_us)
    budget = None
    if runtime == "m4-float32":
        from hil.replay import qemu
        res = run_m4("jsd", rig.hal.buf, "%r" % unit_kw)
        frames, events, budget = res["out"], res["records"], res
    else:
        out, frames = run_replay({"/events.bin": rig.hal.buf},
                                 "from hil.replay.mpy import jsd_main\nprint(*jsd_main.run('/events.bin', '/can.bin', %r))"
                                 % unit_kw, "/can.bin", heap_bytes, ReplayMismatch)
        events = int(out.split()[0])
    mine = [(struct.unpack_from("<H", frames, k)[0], frames[k + 2:k + 10]) for k in range(0, len(frames), 10)]
    ref = [(i, d) for _, i, d in rig.can.sent]
    if [i for i, _ in mine] != [i for i, _ in ref]:
        raise ReplayMismatch(f"CAN id sequence differs ({len(mine)} vs {len(ref)} frames)")
    worst, identical = 0.0, 0
    scale, diff = {}, {}                  # per (id, value index): the largest |value| and |difference|
    for (i, a), (_, b) in zip(mine, ref):
        va, vb = _values(i, a), _values(i, b)
        for k in range(len(vb)):
            key = (i, k)
            scale[key] = max(scale.get(key, 0.0), abs(float(vb[k])))
            diff[key] = max(diff.get(key, 0.0), abs(float(va[k] - vb[k])))
        if a == b:
            identical += 1
            continue
        tol = np.maximum(np.abs(vb) * 2.0 ** -23, 1e-30)     # one float32 ulp
        if budget is None and np.any(np.abs(va - vb) > tol):
            raise ReplayMismatch(f"CAN 0x{i:03X} differs beyond float32 rounding: {va} vs {vb}")
        worst = max(worst, float(np.abs(va - vb).max()))
    # the differences in float32 ulps of each field's largest value over the run
    ulps = {"0x%03X.%d" % key: diff[key] / (scale[key] * 2.0 ** -23) for key in diff if scale[key] > 0}
    out = {"events": events, "can_frames": len(mine), "identical_frames": identical,
           "max_abs_diff": worst, "max_ulps": max(ulps.values(), default=0.0), "ulps_by_field": ulps,
           "log_bytes": len(rig.hal.buf)}
    if budget is not None:
        out["budget"] = {k: v for k, v in budget.items() if k != "out"}
    return out


def run_m4(unit, log_bytes, unit_kw_src, config_json=None):
    """Replay ``log_bytes`` into the float32 QEMU board (``hil.replay.qemu``), ``unit`` "jsd" or
    "jn"; returns {"out": the unit's output bytes (CAN frames / VCP), "records", "heap": {...},
    "handlers": {tag letter: {calls, mean_kinsn, max_kinsn, alloc_bytes_per_call, alloc_max_bytes,
    collected}}} -- the costs in thousands of guest instructions."""
    from hil.replay import qemu
    args = "%d, %s" % (len(log_bytes), unit_kw_src) + (", %r" % config_json if config_json is not None else "")
    code = ("import gc\ngc.collect()\n_h = gc.mem_alloc()\nfrom hil.replay.mpy import m4_main\n"
            "m4_main.%s(%s, _h)\n" % (unit, args))
    try:
        lines = qemu.run(code, log_bytes)
    except qemu.M4Error as e:
        raise ReplayMismatch(str(e))
    out, handlers, heap, records = bytearray(), {}, {}, 0
    for ln in lines:
        kind, _, rest = ln.partition(" ")
        if kind in ("C", "O"):
            out += bytes.fromhex(rest)
        elif kind == "N":
            tag, n, tot, mx, asum, amax, gcs = (int(x) for x in rest.split())
            handlers[chr(tag)] = {"calls": n, "mean_kinsn": tot / n, "max_kinsn": mx,
                                  "alloc_bytes_per_call": asum / max(n - gcs, 1), "alloc_max_bytes": amax,
                                  "collected": gcs}
        elif kind == "H":
            boot, setup, end, size = (int(x) for x in rest.split())
            heap = {"boot_bytes": boot, "after_setup_bytes": setup, "at_end_bytes": end, "heap_bytes": size}
        elif kind == "E":
            records = int(rest)
    if not records:
        raise ReplayMismatch("the QEMU replay did not finish: " + " | ".join(lines[-3:]))
    return {"out": bytes(out), "records": records, "handlers": handlers, "heap": heap}
