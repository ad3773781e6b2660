"""The thesis' 18 h static record for Allan variance, simulated and analysed (issue 16: <= 15 min).

Runs, in one process: ``tgins simulate --scenario static --duration 64800 --set
thermal.t_start_c=39.85 --sensors 100`` (the world's six inertial sensors decoded at their
outputs, warm: the thesis recorded after the warm-up) and ``tgins allan`` on its
``sensors.npz``.  Prints the wall time of each step, their sum as a fraction of the 15 min
budget, the real-time factor, and per channel the recovered white noise N and bias instability B
against the figures the world drew for the unit (the thesis' Allan results, SPEC 3.1/3.2).

Usage: python benchmarks/bench_allan_18h.py [SECONDS] [SEED]
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hil.world import scenarios                 # noqa: E402
from tools import allan_report, simulate        # noqa: E402

BUDGET_S = 15 * 60.0


def main():
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 64800.0
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    sc = scenarios.get("static")
    sc.override("thermal.t_start_c", sc.thermal.t_steady_c)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        s = simulate.run_sensors(sc, duration, seed, d, 100.0, progress=False)
        t1 = time.perf_counter()
        res = allan_report.run(os.path.join(d, "sensors.npz"), d, plot=True)
        t2 = time.perf_counter()
    sim, ana = t1 - t0, t2 - t1
    print(f"static record {duration / 3600:.1f} h, seed {seed}: simulate {sim:.0f} s ({duration / sim:.0f}x real time), "
          f"analyse {ana:.0f} s; total {sim + ana:.0f} s = {(sim + ana) / BUDGET_S:.2f} of the 15 min budget")
    print(f"{'channel':16s} {'N found/drawn':>14s} {'B found/drawn':>14s}")
    worst = 0.0
    for name, r in res.items():
        t = s["unit_truth"][name]
        rn, rb = r["N"] / t["N"], r["B"] / t["B"]
        worst = max(worst, abs(rn - 1), abs(rb - 1))
        print(f"{name:16s} {rn:14.3f} {rb:14.3f}")
    print(f"largest deviation {100 * worst:.1f} % (goal <= 10 %)")


if __name__ == "__main__":
    main()
