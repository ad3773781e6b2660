"""Monte-Carlo throughput (issue 19): runs per hour on this machine, and the scaling from 1 to 2
Dask workers (ideal 2x), measured side by side in one invocation.

The same RUNS runs of DURATION seconds of the default drive (seeds 1..RUNS, the EKF only, or with
``--smoother``) as a campaign with a LocalCluster of 1 worker, then of 2, then 1 and 2 again
(alternating, so a slow minute of the machine falls on both); each campaign's wall time includes
the cluster's start.  The runs' results are checked equal between the campaigns (the same seed
gives the same result on any worker).
Usage: python benchmarks/bench_montecarlo.py [RUNS [DURATION [ROUNDS]]] [--smoother]
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from tools import montecarlo          # noqa: E402


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    smoother = "--smoother" in sys.argv
    runs = int(args[0]) if args else 6
    duration = float(args[1]) if len(args) > 1 else 300.0
    rounds = int(args[2]) if len(args) > 2 else 2
    walls = {1: [], 2: []}
    results = {}
    same = True
    for r in range(rounds):
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as d:
                t0 = time.perf_counter()
                montecarlo.campaign(d, runs, ["drive"], duration, smoother, workers=workers, progress=False)
                walls[workers].append(time.perf_counter() - t0)
                rows = montecarlo.read_rows(d)
            got = {int(x["seed"]): {k: x[k] for k in montecarlo.METRICS} for x in rows}
            bad = [x for x in rows if x["status"] != "ok"]
            if bad:
                print("failed runs:", [(x["seed"], x["reason"]) for x in bad])
            if results and got != results:
                print("RESULTS DIFFER between campaigns")
                same = False
            results = got
            print("round %d, %d worker(s): %d runs of %g s in %.1f s wall = %.1f runs/hour" % (
                r + 1, workers, runs, duration, walls[workers][-1], runs * 3600.0 / walls[workers][-1]), flush=True)
    b1, b2 = min(walls[1]), min(walls[2])
    print("best: 1 worker %.1f runs/h, 2 workers %.1f runs/h: scaling %.2fx (ideal 2x); results identical: %s" % (
        runs * 3600 / b1, runs * 3600 / b2, b1 / b2, "yes" if same else "NO"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
