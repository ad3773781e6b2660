"""``tgins montecarlo``: many runs over seeds and scenarios on Dask, with the consistency
statistics navigation engineers use (issue 19).

Each run is a task: a full byte-level ``tgins demo`` of one seed (a seed is another unit on
another day) in a temporary directory on the worker, optionally ``tgins bench``'s smoother over
its CAN stream; it returns its metrics and the EKF's NEES per epoch, never raises (a crash or a
diverged filter is a result: ``status`` and ``reason``).  Runs are Dask tasks: without a scheduler
address a ``LocalCluster`` of ``workers`` processes on this machine, with one any Dask cluster
(``dask scheduler`` / ``dask worker ADDRESS``: docs/montecarlo.md).

Results stream into ``DIR/runs.csv`` as runs finish -- one row per run, written whole and synced,
after its NEES series in ``DIR/nees/`` -- so an interrupted campaign keeps what finished and
``resume`` runs only the runs without a row.  ``summary`` makes ``DIR/summary.json`` and the plots
from the rows: RMSE distributions (mean, median, 95th percentile), the ensemble NEES over time
against its chi-square bounds for N runs (the average NEES of N consistent runs lies in
[chi2(0.025, 9N), chi2(0.975, 9N)] / N in 95 % of epochs), the EKF/smoother ratios, and every
failed run with its seed and reason.
"""
import csv
import json
import math
import os
import sys
import time

import numpy as np

RUNS_CSV = "runs.csv"
NEES_DIR = "nees"
GRADES = {"tactical": None}         # grade -> unit configuration (None: the shipped config/unit.json)
DIVERGED_M = 100.0                  # [m] a horizontal RMSE above this is a diverged filter, not a result
# the columns of runs.csv after the run's identity: what the statistics are made of
METRICS = ["pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "roll_rmse_deg", "pitch_rmse_deg", "yaw_rmse_deg",
           "pos_h_max_m", "tunnel_drift_m", "gps_raw_h_rmse_m", "pos_h_over_gps_raw", "mag_heading_rmse_deg",
           "nees_in_bounds_frac", "nees_mean", "rejected_updates",
           "smoother_pos_h_rmse_m", "smoother_yaw_rmse_deg", "smoother_roll_rmse_deg", "smoother_pitch_rmse_deg",
           "smoother_nees_in_bounds_frac", "pos_h_ratio", "yaw_ratio"]
COLUMNS = ["scenario", "seed", "status", "reason", "wall_s", "worker"] + METRICS


class CampaignError(ValueError):
    """A campaign that cannot start: one line for the user."""


def run_one(spec):
    """One run (a Dask task): ``spec`` = scenario, sets, seed, duration_s, smoother, grade.
    Returns ``(row, nees_t, nees)``; a failure is a row with ``status`` "failed" or "diverged"."""
    import socket
    import tempfile
    import traceback
    t0 = time.perf_counter()
    row = {"scenario": spec["scenario"], "seed": int(spec["seed"]), "status": "ok", "reason": "",
           "worker": "%s:%d" % (socket.gethostname(), os.getpid())}
    nees_t = nees = np.zeros(0)
    try:
        from tools import compiled
        if not any(m in sys.modules for m in compiled.HOT_MODULES):
            compiled.activate()         # the worker's first run: 'tgins compile''s copies, as the command line does
        from hil.rigs.system import load_unit_config, unit_config_default
        from hil.world import scenarios
        from tools import bench, demo
        sc = scenarios.get(spec["scenario"])
        for key, value in spec.get("sets", {}).items():
            sc.override(key, value)
        path = GRADES[spec.get("grade", "tactical")]
        cfg = load_unit_config(path) if path else unit_config_default()
        with tempfile.TemporaryDirectory(prefix="tgins-mc-") as d:
            rep = demo.run(sc, spec["duration_s"], row["seed"], d, progress=False, plot=False, processes=1,
                           unit_config=cfg)
            if os.path.exists(os.path.join(d, demo.NEES_FILE)):
                z = np.load(os.path.join(d, demo.NEES_FILE))
                nees_t, nees = z["t"], z["nees"]
            if "pos_h_rmse_m" not in rep:
                raise RuntimeError("no navigation to score (%g s: the filter is scored from 90 s)" % spec["duration_s"])
            if spec.get("smoother"):
                b = bench.run(d, cfg, log_path=os.path.join(d, rep["log"]), truth_path=os.path.join(d, "truth.mat"),
                              plot=False)
                rep.update({k: v for k, v in b.items() if k.startswith("smoother_") or k.endswith("_ratio")})
        row.update({k: rep[k] for k in METRICS if k in rep})
        h = rep["pos_h_rmse_m"]
        if not math.isfinite(h) or h > DIVERGED_M:
            row["status"], row["reason"] = "diverged", "horizontal RMSE %.3g m (> %g m)" % (h, DIVERGED_M)
    except Exception as e:            # a crash is a result, with its reason; the traceback's last frame names where
        tb = traceback.extract_tb(e.__traceback__)
        where = ("%s:%d" % (os.path.basename(tb[-1].filename), tb[-1].lineno)) if tb else ""
        row["status"] = "failed"
        row["reason"] = ("%s: %s (%s)" % (type(e).__name__, str(e).splitlines()[0] if str(e) else "", where))[:300]
    row["wall_s"] = time.perf_counter() - t0
    return row, np.asarray(nees_t, float), np.asarray(nees, float)


# ---------------------------------------------------------------------------------- the results file
def read_rows(out_dir):
    """The rows of ``runs.csv`` (a last line cut off by a kill is not a row)."""
    path = os.path.join(out_dir, RUNS_CSV)
    if not os.path.exists(path):
        return []
    rows = []
    with open(path, newline="") as f:
        text = f.read()
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]                       # written in part when the campaign was killed
    for r in csv.DictReader(lines):
        if r.get("status") in ("ok", "failed", "diverged") and r.get("seed", "").isdigit():
            rows.append(r)
    return rows


class RowWriter:
    """Appends one whole row per run, flushed and synced: what is in the file is done."""

    def __init__(self, out_dir):
        self.path = os.path.join(out_dir, RUNS_CSV)
        fresh = not os.path.exists(self.path) or os.path.getsize(self.path) == 0
        if not fresh:
            self._drop_partial_line()
        self.f = open(self.path, "a", newline="")
        self.w = csv.DictWriter(self.f, COLUMNS, extrasaction="ignore")
        if fresh:
            self.w.writeheader()
            self._sync()

    def _drop_partial_line(self):
        with open(self.path, "rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                f.truncate(data.rfind(b"\n") + 1)

    def write(self, row):
        self.w.writerow({k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for k, v in row.items()})
        self._sync()

    def _sync(self):
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self):
        self.f.close()


def nees_path(out_dir, scenario, seed):
    return os.path.join(out_dir, NEES_DIR, "%s_seed%d.npz" % (scenario, seed))


# ---------------------------------------------------------------------------------- the campaign
def plan(runs, scenario_names, seed0=1):
    """(scenario, seed) of every run: ``runs`` seeds per scenario, from ``seed0``."""
    return [(name, seed0 + k) for name in scenario_names for k in range(runs)]


def campaign(out_dir, runs, scenario_names=("drive",), duration_s=None, smoother=False, grade="tactical", sets=None,
             scheduler=None, workers=2, resume=False, seed0=1, progress=True, stream=sys.stderr):
    """Run what ``runs.csv`` does not have yet; returns ``(ran, summary)``."""
    from hil.world import scenarios
    if grade not in GRADES:
        raise CampaignError("unknown --grade %r (one of: %s)" % (grade, ", ".join(GRADES)))
    for name in scenario_names:
        try:
            scenarios.get(name)
        except KeyError as e:
            raise CampaignError(str(e).strip("'\""))
    have = read_rows(out_dir)
    if have and not resume:
        raise CampaignError("%s already holds %d runs: --resume to add the missing ones, or another --out"
                            % (os.path.join(out_dir, RUNS_CSV), len(have)))
    done = {(r["scenario"], int(r["seed"])) for r in have}
    todo = [(n, s) for n, s in plan(runs, scenario_names, seed0) if (n, s) not in done]
    os.makedirs(os.path.join(out_dir, NEES_DIR), exist_ok=True)
    specs = []
    for name, seed in todo:
        d = scenarios.get(name).default_duration_s if duration_s is None else duration_s
        specs.append({"scenario": name, "seed": seed, "duration_s": float(d), "smoother": smoother, "grade": grade,
                      "sets": dict(sets or {})})
    with open(os.path.join(out_dir, "campaign.json"), "w") as f:
        json.dump({"runs": runs, "scenarios": list(scenario_names), "duration_s": duration_s, "smoother": smoother,
                   "grade": grade, "sets": dict(sets or {}), "seed0": seed0}, f, indent=1)
    ran = 0
    if specs:
        ran = _execute(specs, out_dir, scheduler, workers, progress, stream)
    return ran, summary(out_dir)


def _execute(specs, out_dir, scheduler, workers, progress, stream):
    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as e:
            raise CampaignError("cannot reach the Dask scheduler at %s: %s" % (scheduler, e))
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
        client = Client(cluster)
    writer = RowWriter(out_dir)
    bar = _Eta(len(specs), stream if progress else None)
    ran = 0
    try:
        futures = client.map(run_one, specs, pure=False)
        by_key = {f.key: s for f, s in zip(futures, specs)}
        for fut in as_completed(futures):
            spec = by_key[fut.key]
            try:
                row, nees_t, nees = fut.result()
            except Exception as e:        # the task's worker died under it (Dask gave up retrying it)
                row = {"scenario": spec["scenario"], "seed": spec["seed"], "status": "failed", "worker": "",
                       "reason": ("%s: %s" % (type(e).__name__, e)).splitlines()[0][:300], "wall_s": float("nan")}
                nees_t = nees = np.zeros(0)
            np.savez(nees_path(out_dir, row["scenario"], row["seed"]), t=nees_t, nees=nees, dof=9)
            writer.write(row)
            ran += 1
            bar.step(row)
    finally:
        writer.close()
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return ran


class _Eta:
    """Runs done of N, the mean time per run so far and the time left."""

    def __init__(self, n, stream):
        self.n, self.k, self.stream, self.t0 = n, 0, stream, time.monotonic()
        self.failed = 0

    def step(self, row):
        self.k += 1
        self.failed += row["status"] != "ok"
        if self.stream is None:
            return
        el = time.monotonic() - self.t0
        left = el / self.k * (self.n - self.k)
        w = 30
        m = int(w * self.k / self.n)
        self.stream.write("\rmontecarlo [%s%s] %d/%d runs  %d failed  %s elapsed  ETA %s " % (
            "#" * m, "." * (w - m), self.k, self.n, self.failed, _hms(el), _hms(left)))
        self.stream.flush()

    def close(self):
        if self.stream is not None and self.k:
            self.stream.write("\n")


def _hms(s):
    s = int(round(s))
    return "%d:%02d:%02d" % (s // 3600, s // 60 % 60, s % 60)


# ---------------------------------------------------------------------------------- the statistics
def _stats(x):
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if not len(x):
        return None
    return {"n": int(len(x)), "mean": float(np.mean(x)), "median": float(np.median(x)),
            "p95": float(np.percentile(x, 95)), "min": float(np.min(x)), "max": float(np.max(x)),
            "std": float(np.std(x, ddof=1)) if len(x) > 1 else 0.0}


def ensemble_nees(series, dof=9, prob=0.95, step_s=1.0):
    """The average NEES of the runs over time (each run's series on a common grid of ``step_s``,
    where all runs have a sample) against its chi-square bounds for N runs: (t, anees, lo, hi,
    fraction of epochs inside)."""
    from estimator import metrics
    series = [(t, v) for t, v in series if len(t)]
    if not series:
        return None
    t0 = max(t[0] for t, _ in series)
    t1 = min(t[-1] for t, _ in series)
    if t1 <= t0:
        return None
    grid = np.arange(math.ceil(t0 / step_s) * step_s, t1 + 1e-9, step_s)
    vals = []
    for t, v in series:                       # the sample nearest each grid epoch
        i = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
        i = np.where(np.abs(t[i - 1] - grid) <= np.abs(t[i] - grid), i - 1, i)
        vals.append(v[i])
    n = len(vals)
    anees = np.mean(vals, axis=0)
    lo, hi = (x / n for x in metrics.nees_band(dof * n, prob))     # the mean of n chi2(dof): chi2(dof n) / n
    return grid, anees, lo, hi, metrics.in_band_frac(anees, (lo, hi))


def summary(out_dir, plot=True):
    """``summary.json`` (and plots) from ``runs.csv`` and the NEES series."""
    rows = read_rows(out_dir)
    ok = [r for r in rows if r["status"] == "ok"]
    out = {"runs": len(rows), "ok": len(ok), "failed": [{"scenario": r["scenario"], "seed": int(r["seed"]),
                                                         "status": r["status"], "reason": r["reason"]}
                                                        for r in rows if r["status"] != "ok"]}
    out["metrics"] = {}
    for k in METRICS:
        s = _stats([float(r[k]) for r in ok if r.get(k) not in (None, "")])
        if s is not None:
            out["metrics"][k] = s
    walls = [float(r["wall_s"]) for r in rows if r.get("wall_s") not in (None, "", "nan")]
    if walls:
        out["wall_s_per_run"] = _stats(walls)
    by_scenario = {}
    for r in ok:
        by_scenario.setdefault(r["scenario"], []).append(r)
    out["ensemble_nees"] = {}
    curves = {}
    for name, rs in by_scenario.items():
        series = []
        for r in rs:
            p = nees_path(out_dir, name, int(r["seed"]))
            if os.path.exists(p):
                z = np.load(p)
                series.append((z["t"], z["nees"]))
        e = ensemble_nees(series)
        if e is not None:
            grid, anees, lo, hi, inside = e
            curves[name] = e
            out["ensemble_nees"][name] = {"runs": len(series), "epochs": int(len(grid)), "bound_lo": lo,
                                          "bound_hi": hi, "inside_frac": inside, "anees_mean": float(np.mean(anees)),
                                          "below_frac": float(np.mean(anees < lo)),
                                          "above_frac": float(np.mean(anees > hi))}
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(out, f, indent=1)
    if plot and ok:
        _plots(out_dir, ok, curves)
    return out


def _plots(out_dir, ok, curves):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = [("position [m]", ["pos_h_rmse_m", "pos_v_rmse_m", "smoother_pos_h_rmse_m", "tunnel_drift_m"]),
              ("attitude [deg]", ["roll_rmse_deg", "pitch_rmse_deg", "yaw_rmse_deg", "smoother_yaw_rmse_deg"])]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, (label, keys) in zip(axes, groups):
        keys = [k for k in keys if any(r.get(k) not in (None, "") for r in ok)]
        data = [[float(r[k]) for r in ok if r.get(k) not in (None, "")] for k in keys]
        ax.boxplot(data, whis=(5, 95))
        ax.set_xticks(range(1, len(keys) + 1), [k.replace("_rmse", "").replace("smoother_", "sm. ") for k in keys],
                      rotation=20)
        ax.set_ylabel(label)
        ax.set_title("RMSE over %d runs (whiskers 5-95 %%)" % len(ok))
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "rmse.png"), dpi=90)
    plt.close(fig)
    for name, (grid, anees, lo, hi, inside) in curves.items():
        fig, ax = plt.subplots(figsize=(10, 4))
        ax.plot(grid, anees, lw=0.8, label="average NEES of the runs")
        ax.axhline(lo, color="k", ls="--", lw=0.8, label="95 %% bounds for N runs (%.2f, %.2f)" % (lo, hi))
        ax.axhline(hi, color="k", ls="--", lw=0.8)
        ax.axhline(9.0, color="g", lw=0.6, label="9 (the state's degrees of freedom)")
        ax.set_yscale("log")
        ax.set_xlabel("t [s]")
        ax.set_title("%s: ensemble NEES, %.0f %% of epochs inside" % (name, inside * 100))
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "ensemble_nees_%s.png" % name), dpi=90)
        plt.close(fig)
    ratios = [(k, [float(r[k]) for r in ok if r.get(k) not in (None, "")]) for k in ("pos_h_ratio", "yaw_ratio")]
    ratios = [(k, v) for k, v in ratios if v]
    if ratios:
        fig, ax = plt.subplots(figsize=(7, 4))
        for k, v in ratios:
            ax.hist(v, bins=max(5, len(v) // 3), alpha=0.6, label=k.replace("_", " "))
        ax.set_xlabel("EKF RMSE / smoother RMSE")
        ax.set_ylabel("runs")
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "ratios.png"), dpi=90)
        plt.close(fig)


def print_summary(summ, ran, stream):
    stream.write("%d runs in the campaign (%d this time), %d ok, %d failed\n" % (
        summ["runs"], ran, summ["ok"], len(summ["failed"])))
    stream.write("%-30s %10s %10s %10s %10s\n" % ("metric", "mean", "median", "p95", "max"))
    for k, s in summ["metrics"].items():
        stream.write("%-30s %10.4g %10.4g %10.4g %10.4g\n" % (k, s["mean"], s["median"], s["p95"], s["max"]))
    for name, e in summ["ensemble_nees"].items():
        stream.write("ensemble NEES (%s, %d runs): %.1f %% of %d epochs inside [%.2f, %.2f] (%.1f %% below, %.1f %% "
                     "above), mean %.2f\n" % (name, e["runs"], 100 * e["inside_frac"], e["epochs"], e["bound_lo"],
                                               e["bound_hi"], 100 * e["below_frac"], 100 * e["above_frac"],
                                               e["anees_mean"]))
    for f in summ["failed"]:
        stream.write("failed: %s seed %d (%s): %s\n" % (f["scenario"], f["seed"], f["status"], f["reason"]))
