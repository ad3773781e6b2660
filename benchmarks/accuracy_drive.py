"""Issue 12's figures on the default realistic drive: seeds 1-5, and the error budget.

    python benchmarks/accuracy_drive.py seeds [--seeds 1 2 3 4 5] [--duration S]
    python benchmarks/accuracy_drive.py budget [--seed 1] [--duration S]

``seeds``: ``tgins demo`` (the shipped unit configuration, the default drive) per seed: the
navigation's RMSEs beside the raw GPS fixes' and the magnetometer-only heading's, the tunnel's
drift and the NEES.  ``budget``: the same route with one error source at a time at its realistic
value (``hil.world.scenarios.ERROR_SOURCES``), the others as in the ideal world, then all of them:
what each source costs each metric.  Prints a Markdown table (and writes it as JSON to --json).
Speed is not measured here (other work may share the machine): ``bench_system.py`` does that.
"""
import argparse
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from tools import compiled  # noqa: E402

compiled.activate()        # before the hot modules are imported (tools/compiled.py)

from hil.world import scenarios  # noqa: E402
from tools import demo  # noqa: E402

COLS = (("pos_h_rmse_m", "horiz. [m]"), ("gps_raw_h_rmse_m", "raw GPS horiz. [m]"), ("pos_h_over_gps_raw", "nav/GPS"),
        ("yaw_rmse_deg", "yaw [deg]"), ("mag_heading_rmse_deg", "mag heading [deg]"), ("roll_rmse_deg", "roll [deg]"),
        ("pitch_rmse_deg", "pitch [deg]"), ("tunnel_drift_m", "tunnel drift [m]"), ("nees_in_bounds_frac", "NEES in band"),
        ("rejected_updates", "rejected"))


def one(scenario, seed, duration):
    with tempfile.TemporaryDirectory() as d:
        return demo.run(scenario, duration or scenario.default_duration_s, seed, d, progress=False, plot=False)


def table(rows):
    print("| run | " + " | ".join(c[1] for c in COLS) + " |")
    print("|---|" + "---|" * len(COLS))
    for name, rep in rows:
        cells = []
        for k, _ in COLS:
            v = rep.get(k)
            cells.append("-" if v is None else ("%d" % v if isinstance(v, int) else "%.3f" % v))
        print("| %s | %s |" % (name, " | ".join(cells)), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("seeds", "budget"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=0.0)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rows = []
    if a.what == "seeds":
        for s in a.seeds:
            rows.append(("seed %d" % s, one(scenarios.get("drive"), s, a.duration)))
            print("seed %d done" % s, file=sys.stderr, flush=True)
    else:
        runs = [("ideal sensors (the route only)", [])] + [("+ " + k, [k]) for k in scenarios.ERROR_SOURCES] + \
               [("all (the default drive)", list(scenarios.ERROR_SOURCES))]
        for name, src in runs:
            rows.append((name, one(scenarios.drive_with(src), a.seed, a.duration)))
            print(name + " done", file=sys.stderr, flush=True)
    table(rows)
    if a.json:
        with open(a.json, "w") as f:
            json.dump([(n, {k: v for k, v in r.items() if not isinstance(v, (list, dict))}) for n, r in rows], f, indent=1)


if __name__ == "__main__":
    main()
