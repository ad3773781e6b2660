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
from hil.replay.mpy import hal_format as hf
from mcu_twin.link import can_frames as cf


class ReplayMismatch(RuntimeError):
    """The MicroPython firmware asked something else of the hardware, or sent other CAN frames."""


def _values(can_id, data):
    v = cf.unpack(can_id, data)
    return np.array(v, dtype=float) if v is not None else np.frombuffer(data, np.uint8).astype(float)


def replay(rig, events_path, heap_bytes=64 * 1024 * 1024, unit_kwargs=None, runtime="micropython", lock=False):
    """Replay ``rig``'s recorded port traffic into MicroPython; returns a summary dict.

    ``unit_kwargs``: the parameters the CPython unit was built with (tools/twin_params.py);
    ``runtime``: "micropython" (the WebAssembly build, double) or "m4-float32" (the float32
    Cortex-M4F build in QEMU, ``hil.replay.qemu``: then also the handlers' budgets; ``lock``: its
    steady state with the heap locked, ``run_m4``)."""
    if rig.hal is None:
        raise ValueError("the rig was not built with record_hal=True")
    with open(events_path, "wb") as f:
        f.write(rig.hal.buf)
    unit_kw = dict(unit_kwargs or {}, imu_only=rig.unit.imu_only, boot_wait_us=rig.unit.boot_wait_us,
                   power_up_us=rig.power_up_us)
    budget = None
    if runtime == "m4-float32":
        from hil.replay import qemu
        res = run_m4("jsd", rig.hal.buf, "%r" % unit_kw, lock=lock)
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


M4_INSN_PER_COUNT = 40      # hil/replay/mpy/m4_main.INSN_PER_COUNT (that module imports only on the board)


def run_m4(unit, log_bytes, unit_kw_src, config_json=None, lock=False, probe=None):
    """Replay ``log_bytes`` into the float32 QEMU board (``hil.replay.qemu``), ``unit`` "jsd" or
    "jn"; returns {"out": the unit's output bytes (CAN frames / VCP), "records", "heap": {...},
    "handlers": {tag letter: {calls, mean_kinsn, max_kinsn, max_kinsn_no_gc (the worst call that did
    not collect), alloc_bytes_per_call, alloc_max_bytes, collected, allocating_calls, steady: {calls,
    mean_kinsn, max_kinsn}}}, "locked_calls"} -- the costs
    in thousands of guest instructions (``steady``: the calls run with the heap locked).
    ``lock``: the steady state's handlers run with the heap locked (``m4_main``); a handler that
    allocates there raises ``ReplayMismatch`` naming it; ``lock`` a string of record tags: only
    those handlers (a diagnosis: which one allocates).  ``probe``: (code run before the replay,
    code run after it) -- ``hil.replay.alloc_probe``; the lines it prints starting "P " in "probe"."""
    from hil.replay import qemu
    args = "%d, %s" % (len(log_bytes), unit_kw_src) + (", %r" % config_json if config_json is not None else "")
    before, after = probe or ("", "")
    code = (before + "import gc\ngc.collect()\n_h = gc.mem_alloc()\nfrom hil.replay.mpy import m4_main\n"
            "m4_main.%s(%s, _h, %r, %r)\n" % (unit, args, bool(lock),
                                              tuple(ord(c) for c in lock) if isinstance(lock, str) else None) + after)
    try:
        lines = qemu.run(code, log_bytes, board=qemu.board_for(unit))
    except qemu.M4Error as e:
        printed = getattr(e, "lines", [])
        at = [k for k, ln in enumerate(printed) if ln.startswith("L ")]
        if at:
            tag, rec = printed[at[0]].split()[1:3]
            fn = " ".join(printed[at[0]].split()[3:])
            where = [ln.strip() for ln in printed[at[0] + 1:] if ln.strip()]
            raise ReplayMismatch("the %s allocated in its steady state with the heap locked: handler %s (%s) at record %s: %s"
                                 % (unit.upper(), hf.INPUT_NAMES.get(int(tag), chr(int(tag))), fn, rec,
                                    " | ".join(where)))
        raise ReplayMismatch(str(e))
    out, handlers, heap, records, locked, worst_at, probed = bytearray(), {}, {}, 0, 0, {}, []
    for ln in lines:
        kind, _, rest = ln.partition(" ")
        if kind == "P":
            probed.append(rest)
        elif kind in ("C", "O"):
            out += bytes.fromhex(rest)
        elif kind == "N":
            tag, n, tot, mx, asum, amax, gcs, acalls, sn, stot, smx, nmx = (int(x) for x in rest.split())
            k = M4_INSN_PER_COUNT / 1000.0          # [thousand instructions per count of the board's timer]
            handlers[chr(tag)] = {"calls": n, "mean_kinsn": tot * k / n, "max_kinsn": mx * k,
                                  "max_kinsn_no_gc": nmx * k,
                                  "alloc_bytes_per_call": asum / max(n - gcs, 1), "alloc_max_bytes": amax,
                                  "collected": gcs, "allocating_calls": acalls,
                                  "steady": {"calls": sn, "mean_kinsn": stot * k / sn if sn else 0.0,
                                             "max_kinsn": smx * k}}
        elif kind == "H":
            boot, setup, end, size = (int(x) for x in rest.split())
            heap = {"boot_bytes": boot, "after_setup_bytes": setup, "at_end_bytes": end, "heap_bytes": size}
        elif kind == "E":
            records = int(rest)
        elif kind == "K":
            locked = int(rest)
        elif kind == "W":
            worst_at[chr(int(rest.split()[0]))] = int(rest.split()[1])
    if not records:
        raise ReplayMismatch("the QEMU replay did not finish: " + " | ".join(lines[-3:]))
    for tag, rec in worst_at.items():
        if tag in handlers:
            handlers[tag]["steady"]["worst_record"] = rec
    return {"out": bytes(out), "records": records, "handlers": handlers, "heap": heap, "locked_calls": locked,
            "probe": probed}
