"""Where the JN's heap goes on the float32 board (issue 17): the bytes each of its functions
allocates per call and per 10 ms strapdown step, in the filter's run.

The JN on a drive of JN_S seconds (a 20 s alignment), its recorded port traffic replayed on the
float32 QEMU board (``hil.replay.qemu``) with ``hil.replay.alloc_probe``'s wrappers around the
functions of ``alloc_probe.JN_FUNCTIONS``, counted from the 200th strapdown step of the filter
(2 s after its start).  Inclusive counts (a function's callees in it); the wrappers cost
instructions, so this replay's budgets are not the unit's (``bench_m4_budgets.py`` measures those).

Usage: python benchmarks/bench_m4_alloc.py [JN_S]
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hil.replay import alloc_probe, jn as rjn          # noqa: E402
from hil.rigs.system import SystemRig                  # noqa: E402
from hil.world import scenarios                        # noqa: E402

START_STEPS = 200


def main():
    jn_s = float(sys.argv[1]) if len(sys.argv) > 1 else 40.0
    t0 = time.perf_counter()
    kw = {"layout": "extended", "init_s": 20.0}
    srig = SystemRig(scenarios.get("drive"), 1, jn_kwargs=kw, record_hal=True)
    srig.run(jn_s)
    fns = alloc_probe.JN_FUNCTIONS
    with tempfile.TemporaryDirectory() as d:
        b = rjn.replay_jn(srig, os.path.join(d, "jn.bin"), unit_kwargs=kw, runtime="m4-float32",
                          probe=alloc_probe.code(fns, START_STEPS))
    res = alloc_probe.results(b["budget"]["probe"], fns)
    steps = res["Ekf.predict"][0]
    print(f"JN: {jn_s:g} s drive (20 s alignment), {steps} strapdown steps counted "
          f"({time.perf_counter() - t0:.0f} s wall)")
    print(f"  {'function':34s} {'calls':>7s} {'B/call':>9s} {'B/step':>8s}")
    for name, (calls, nbytes) in res.items():
        print(f"  {name:34s} {calls:7d} {nbytes / max(calls, 1):9.1f} {nbytes / max(steps, 1):8.1f}")


if __name__ == "__main__":
    main()
