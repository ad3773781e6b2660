"""Issue 12's figures on the default realistic drive: seeds 1-5, and the error budget.

    python benchmarks/accuracy_drive.py seeds [--seeds 1 2 3 4 5] [--duration S]
    python benchmarks/accuracy_drive.py budget [--seed 1] [--duration S]
    python benchmarks/accuracy_drive.py tuning [--seeds 1 2 3 4 5] [--runs DIR ...]
    python benchmarks/accuracy_drive.py config --runs DIR ... [--variant "KEY=VALUE ..." ...]

``seeds``: ``tgins demo`` (the shipped unit configuration, the default drive) per seed: the
navigation's RMSEs beside the raw GPS fixes' and the magnetometer-only heading's, the tunnel's
drift and the NEES.  ``budget``: the same route with one error source at a time at its realistic
value (``hil.world.scenarios.ERROR_SOURCES``), the others as in the ideal world, then all of them:
what each source costs each metric.  ``tuning``: how far any fixed tuning could take the NEES bar
on these units -- the drives' errors under their EKF's covariance rescaled, uniformly and per block
(horizontal / vertical position, velocity, roll-pitch / yaw), searched for the best worst unit
(``--runs``: demo output directories instead of new drives).  ``config``: how the filter answers
its configuration -- each demo run's CAN stream (``can.csv``) replayed into the JN twin (bit-exact,
``tools.bench.replay``) with the shipped configuration and with each ``--variant`` (figures of
``config/unit.json`` changed, e.g. ``"gyro.axis_misalignment_deg=0.025"``), scored against the
run's truth: the NEES, the errors and the filter's sigmas.  A design study on recorded drives --
which figure the filter's caution follows -- not a tuning: the shipped configuration stays the
datasheets' and the installation's (docs/ekf.md).  Prints a Markdown table (and writes it as JSON
to --json).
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

import numpy as np  # noqa: E402

from estimator import tuning_bound  # noqa: E402
from hil.world import scenarios  # noqa: E402
from tools import demo  # noqa: E402

COLS = (("pos_h_rmse_m", "horiz. [m]"), ("gps_raw_h_rmse_m", "raw GPS horiz. [m]"), ("pos_h_over_gps_raw", "nav/GPS"),
        ("yaw_rmse_deg", "yaw [deg]"), ("mag_heading_rmse_deg", "mag heading [deg]"), ("roll_rmse_deg", "roll [deg]"),
        ("pitch_rmse_deg", "pitch [deg]"), ("tunnel_drift_m", "tunnel drift [m]"), ("nees_in_bounds_frac", "NEES in band"),
        ("rejected_updates", "rejected"))


UNIFORM = [round(0.6 + 0.05 * k, 2) for k in range(15)]     # sigma factors 0.6 .. 1.3


def one(scenario, seed, duration, keep=None):
    """``tgins demo`` of ``seed``: its report (``keep(dir)`` sees its output directory first)."""
    with tempfile.TemporaryDirectory() as d:
        rep = demo.run(scenario, duration or scenario.default_duration_s, seed, d, progress=False, plot=False)
        if keep:
            keep(d)
        return rep


def errors_of(run_dir):
    """A demo run's EKF errors and covariances (``nees.npz``): err (n x 9), P (n x 9 x 9)."""
    path = os.path.join(run_dir, demo.NEES_FILE)
    if not os.path.isfile(path):
        raise SystemExit("%s: no %s -- not a tgins demo output directory" % (run_dir, demo.NEES_FILE))
    z = np.load(path)
    if "err" not in z:
        raise SystemExit("%s: written before the errors were kept: run the demo again" % run_dir)
    return z["err"].astype(float), z["P"].astype(float)


def tuning(names, units):
    """The tuning bound's report (printed): as drawn, uniform factors, the best per block."""
    out = {"units": names, "as_is": tuning_bound.in_band(units, [1.0] * 6).tolist(), "uniform": {}}
    print("| sigma x | " + " | ".join(names) + " | worst |")
    print("|---|" + "---|" * (len(names) + 1))
    for k in UNIFORM:
        f = tuning_bound.in_band(units, [k] * 6)
        out["uniform"][k] = f.tolist()
        print("| %.2f | %s | %.3f |" % (k, " | ".join("%.3f" % x for x in f), f.min()), flush=True)
    worst, sc = tuning_bound.best_scales(units)
    out["best_worst"], out["best_scales"] = worst, dict(zip(tuning_bound.BLOCKS, sc.tolist()))
    out["best_fracs"] = tuning_bound.in_band(units, sc).tolist()
    print("\nthe best fixed block factors for the worst unit: %.3f (%s)" % (worst, ", ".join(
        "%s x%.2f" % b for b in zip(tuning_bound.BLOCKS, sc))))
    print("  each unit then: " + ", ".join("%s %.3f" % u for u in zip(names, out["best_fracs"])))
    out["alone"] = {}
    for n, u in zip(names, units):
        w, sc = tuning_bound.best_scales([u])
        out["alone"][n] = {"frac": w, "scales": sc.tolist()}
        print("  %s alone, its own best factors: %.3f (%s)" % (n, w, ", ".join("x%.2f" % x for x in sc)), flush=True)
    return out


def config_variant(run_dir, sets):
    """The JN twin over ``run_dir``'s CAN stream with the shipped configuration changed by ``sets``
    ({"section.key": value}), scored against its truth (t >= 90 s): a dict of figures."""
    from estimator import metrics
    from hil.rigs.system import unit_config_default
    from mcu_twin.config import UnitConfig
    from tools import bench
    changed = {}
    for key, v in sets.items():
        sec, _, name = key.partition(".")
        changed.setdefault(sec, {})[name] = v
    vals = {sec: dict(fig) for sec, fig in unit_config_default().values.items()}   # the shipped file's
    for sec, figs in changed.items():
        vals.setdefault(sec, {}).update(figs)
    try:
        cfg = UnitConfig(vals)                 # its own check: a figure the configuration has not is refused
    except ValueError as e:
        raise SystemExit("--variant: %s" % e)
    truth = metrics.load_truth(os.path.join(run_dir, "truth.mat"))
    with tempfile.TemporaryDirectory() as d:
        _, probe, _, _, _ = bench.replay(os.path.join(run_dir, "can.csv"), cfg, d, float(truth["t"][-1]))
    _, err, P = metrics.nav_error_vectors(probe, truth)
    sig2 = np.einsum("nii->ni", P)
    rms, sig = np.sqrt((err ** 2).mean(0)), np.sqrt(sig2.mean(0))
    return {"nees_in_band": metrics.in_band_frac(metrics.nees_of(err, P), metrics.nees_band()),
            "pos_h_rmse_m": float(np.hypot(rms[0], rms[1])), "tilt_rmse_deg": float(np.degrees(np.hypot(rms[6], rms[7]))),
            "yaw_rmse_deg": float(np.degrees(rms[8])), "yaw_sigma_deg": float(np.degrees(sig[8])),
            "tilt_sigma_deg": float(np.degrees(np.hypot(sig[6], sig[7]))),
            "per_dof": [float(x) for x in (err ** 2 / sig2).mean(0)]}


def parse_variant(text):
    """``"KEY=VALUE KEY=VALUE"`` (JSON values) as a dict."""
    out = {}
    for kv in text.split():
        key, _, v = kv.partition("=")
        try:
            out[key] = json.loads(v)
        except ValueError:
            raise SystemExit("--variant %r: %r is not KEY=JSON" % (text, kv))
    return out


def configs(runs, variants):
    """``config``'s table: each run, as shipped and with each variant."""
    out = []
    print("| run | configuration | NEES in band | horiz. [m] | tilt [deg] | tilt sigma [deg] | yaw [deg] | yaw sigma [deg] | yaw per dof |")
    print("|---|---|---|---|---|---|---|---|---|")
    for d in runs:
        for text in [""] + list(variants):
            r = config_variant(d, parse_variant(text))
            out.append({"run": d, "variant": text, **r})
            print("| %s | %s | %.3f | %.3f | %.4f | %.4f | %.4f | %.4f | %.2f |" % (
                os.path.basename(os.path.normpath(d)), text or "as shipped", r["nees_in_band"], r["pos_h_rmse_m"],
                r["tilt_rmse_deg"], r["tilt_sigma_deg"], r["yaw_rmse_deg"], r["yaw_sigma_deg"], r["per_dof"][8]), flush=True)
    return out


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
    ap.add_argument("what", choices=("seeds", "budget", "tuning", "config"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=0.0)
    ap.add_argument("--runs", nargs="+", help="tuning: demo output directories (nees.npz) instead of new drives")
    ap.add_argument("--variant", action="append", default=[], help='config: "KEY=VALUE ..." (repeatable)')
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rows = []
    if a.what == "config":
        if not a.runs:
            raise SystemExit("config: give --runs DIR ... (tgins demo output directories)")
        out = configs(a.runs, a.variant)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(out, f, indent=1)
        return
    if a.what == "tuning":
        if a.runs:
            names, units = [os.path.basename(os.path.normpath(d)) for d in a.runs], [errors_of(d) for d in a.runs]
        else:
            names, units = [], []
            for s in a.seeds:
                rep = one(scenarios.get("drive"), s, a.duration, keep=lambda d: units.append(errors_of(d)))
                names.append("seed %d" % s)
                print("seed %d done: NEES in band %.3f" % (s, rep["nees_in_bounds_frac"]), file=sys.stderr, flush=True)
        out = tuning(names, units)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(out, f, indent=1)
        return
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
