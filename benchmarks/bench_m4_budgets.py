"""The firmware on a chip's terms (issue 17): both units in the float32 Cortex-M4F MicroPython
(QEMU ``mps2-an386``, 128 KiB heap, ``-icount shift=0``), their handlers' instruction counts,
heap allocations and RAM, against the budgets, and how far their float32 outputs are from the
CPython (double) run's.

The JSD: a ``drive`` of JSD_S seconds (its steady state starts after the first second), the JN:
a drive of JN_S seconds with a short alignment (``init_s`` 20 s) so most of it is the filter.
Each unit's recorded port traffic (``hil.replay.hal_log``) replayed on the board
(``hil.replay.qemu``).  Counts are in thousands of guest instructions (the board's 25 MHz timer
under ``-icount shift=0``: 40 instructions a count; the measuring adds ~1 k to each call, the
replay's busiest ports cost what a C driver would, ``ports_thumb``); a Cortex-M4 at 168 MHz runs
~110-168 k instructions a millisecond.  The JSD's steady state (from 1 s after its tick started)
runs with the heap locked: it finishes only if no handler allocated anything, and its worst case
is the locked calls' (no collection can happen in them).  The JN allocates: it runs unlocked.

Usage: python benchmarks/bench_m4_budgets.py [JSD_S] [JN_S]
"""
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hil.replay import jn as rjn, jsd as rjsd          # noqa: E402
from hil.rigs.jsd import JsdRig                        # noqa: E402
from hil.rigs.system import CHUNK_S, SystemRig         # noqa: E402
from hil.world import scenarios                        # noqa: E402
from tools.simulate import print_budget                # noqa: E402

TARGETS = {"JSD 1 ms tick (main-loop pass)": ("jsd", "V", 100.0), "JN 10 ms cycle (main-loop pass)": ("jn", "V", 1000.0)}


def main():
    jsd_s = float(sys.argv[1]) if len(sys.argv) > 1 else 6.0
    jn_s = float(sys.argv[2]) if len(sys.argv) > 2 else 40.0
    t0 = time.perf_counter()
    rig = JsdRig(scenarios.get("drive"), 1, record_hal=True, keep_can=False)
    rig.world.run(jsd_s, CHUNK_S)
    rig.close()
    with tempfile.TemporaryDirectory() as d:
        a = rjsd.replay(rig, os.path.join(d, "jsd.bin"), runtime="m4-float32", lock=True)
    t1 = time.perf_counter()
    srig = SystemRig(scenarios.get("drive"), 1, jn_kwargs={"layout": "extended", "init_s": 20.0}, record_hal=True)
    srig.run(jn_s)
    with tempfile.TemporaryDirectory() as d:
        b = rjn.replay_jn(srig, os.path.join(d, "jn.bin"), unit_kwargs={"layout": "extended", "init_s": 20.0},
                          runtime="m4-float32")
    t2 = time.perf_counter()
    print(f"JSD: {jsd_s:g} s drive, {a['log_bytes'] / 1e6:.1f} MB of port traffic, {a['events']} records "
          f"({t1 - t0:.0f} s wall)")
    print_budget(a["budget"], sys.stdout)
    print(f"  CAN frames: {a['identical_frames']} of {a['can_frames']} identical to the CPython run's; "
          f"differences in float32 ulps of each field's largest value: "
          + ", ".join(f"{k} {v:.1f}" for k, v in sorted(a["ulps_by_field"].items()) if v))
    print(f"JN: {jn_s:g} s drive (20 s alignment), {b['events']} records ({t2 - t1:.0f} s wall)")
    print_budget(b["budget"], sys.stdout)
    print(f"  data messages: {b['identical_messages']} of {b['messages'] - b['text_messages']} identical; "
          f"positions up to {b['pos_diff_m']:.3f} m apart")
    big = sorted(((v, k) for k, v in b["max_abs_diff"].items() if v), reverse=True)[:8]
    print("  largest field differences: " + ", ".join(f"{k} {v:.3g}" for v, k in big))
    print("budgets (thousand instructions, worst case):")
    for name, (unit, tag, goal) in TARGETS.items():
        h = (a if unit == "jsd" else b)["budget"]["handlers"][tag]
        if h["steady"]["calls"]:
            h, name = h["steady"], name + ", steady state"
        print(f"  {name:48s} mean {h['mean_kinsn']:8.1f}  worst {h['max_kinsn']:8.1f}  target <= {goal:g}  "
              f"({'met' if h['max_kinsn'] <= goal else 'missed by %.1fx' % (h['max_kinsn'] / goal)})")
    h = b["budget"]["handlers"]["V"]
    print(f"  {'JN 10 ms cycle, the passes without a collection':48s}                worst {h['max_kinsn_no_gc']:8.1f}  "
          f"target <= 1000  ({'met' if h['max_kinsn_no_gc'] <= 1000 else 'missed'}; {h['collected']} passes collected)")
    print(f"  JSD steady state with the heap locked: {a['budget']['locked_calls']} handler calls, none allocated")
    for unit, r in (("JSD", a), ("JN", b)):
        allocs = {t: h["alloc_bytes_per_call"] for t, h in r["budget"]["handlers"].items()}
        hp = r["budget"]["heap"]
        print(f"  {unit} heap allocated per call: " + ", ".join(f"{t} {v:.0f} B" for t, v in sorted(allocs.items()))
              + f" (target 0); heap in use {hp['at_end_bytes']} B of {hp['heap_bytes']} (128 KiB build)")
    if len(sys.argv) > 3:
        with open(sys.argv[3], "w") as f:
            json.dump({"jsd": a, "jn": b}, f, indent=1, default=str)


if __name__ == "__main__":
    main()
