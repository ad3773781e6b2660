"""``tgins montecarlo`` (issue 19): runs as Dask tasks on a LocalCluster of 2 workers, streamed into
runs.csv, resumed after a kill without losing or repeating a run, the same seed giving the same
result on a worker and locally, the statistics (RMSE distributions, ensemble NEES against its
chi-square bounds, EKF/smoother ratios, failures)."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tools import cli, montecarlo

ROOT = os.path.join(os.path.dirname(__file__), "..")
DURATION = "100"            # [s]: the filter starts at 60 s and is scored from 90 s


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    import fcntl
    import tempfile
    lock = open(os.path.join(tempfile.gettempdir(), "tgins-tests-processes.lock"), "w")   # as cpu_for_processes
    fcntl.flock(lock, fcntl.LOCK_EX)
    out = tmp_path_factory.mktemp("mc")
    try:
        assert cli.main(["montecarlo", "--runs", "4", "--duration", DURATION, "--smoother", "--workers", "2",
                         "--out", str(out), "--quiet"]) == 0
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()
    return out


def test_campaign_on_two_workers_with_the_smoother(campaign):
    rows = montecarlo.read_rows(str(campaign))
    assert sorted(int(r["seed"]) for r in rows) == [1, 2, 3, 4]
    assert all(r["status"] == "ok" for r in rows), [(r["seed"], r["reason"]) for r in rows]
    assert len({r["worker"] for r in rows}) == 2, [r["worker"] for r in rows]        # both workers ran runs
    s = json.load(open(campaign / "summary.json"))
    for k in ("pos_h_rmse_m", "yaw_rmse_deg", "smoother_pos_h_rmse_m", "pos_h_ratio", "yaw_ratio"):
        m = s["metrics"][k]
        assert m["n"] == 4 and m["min"] <= m["median"] <= m["p95"] <= m["max"], (k, m)
    e = s["ensemble_nees"]["drive"]
    assert e["runs"] == 4 and e["epochs"] >= 9 and 0.0 <= e["inside_frac"] <= 1.0, e
    # the bounds are chi-square(9 N) / N at 2.5 % and 97.5 % for N = 4
    from scipy.stats import chi2
    assert e["bound_lo"] == pytest.approx(chi2.ppf(0.025, 36) / 4) and e["bound_hi"] == pytest.approx(chi2.ppf(0.975, 36) / 4)
    for f in ("rmse.png", "ensemble_nees_drive.png", "ratios.png", "nees/drive_seed3.npz"):
        assert (campaign / f).exists(), f


def test_the_same_seed_on_a_worker_and_here(campaign):
    row, t, nees = montecarlo.run_one({"scenario": "drive", "seed": 3, "duration_s": float(DURATION), "smoother": True})
    there = next(r for r in montecarlo.read_rows(str(campaign)) if r["seed"] == "3")
    for k in montecarlo.METRICS:
        if k in row:
            assert float(there[k]) == row[k], k              # identical (the CSV keeps every digit)
    z = np.load(campaign / "nees" / "drive_seed3.npz")
    assert np.array_equal(z["t"], t) and np.array_equal(z["nees"], nees)


def test_ensemble_nees_bounds_on_consistent_runs():
    """Runs whose errors are drawn from their covariance: their average NEES lies inside the
    bounds for N runs in about 95 % of epochs; runs 3x overconfident fall above them."""
    rng = np.random.default_rng(5)
    t = np.arange(90.0, 1090.0, 1.0)
    good = [(t, rng.chisquare(9, len(t))) for _ in range(50)]
    bad = [(t, 3.0 * rng.chisquare(9, len(t))) for _ in range(50)]
    _, _, lo, hi, inside = montecarlo.ensemble_nees(good)
    assert 0.92 < inside < 0.98 and lo < 9.0 < hi, (inside, lo, hi)
    assert montecarlo.ensemble_nees(bad)[4] < 0.01


def test_a_failed_run_is_recorded_with_its_reason(tmp_path):
    row, _, _ = montecarlo.run_one({"scenario": "drive", "seed": 1, "duration_s": 100.0,
                                    "sets": {"gps.no_such_parameter": 1}})
    assert row["status"] == "failed" and "no_such_parameter" in row["reason"], row
    w = montecarlo.RowWriter(str(tmp_path))
    w.write(row)
    w.close()
    s = montecarlo.summary(str(tmp_path), plot=False)
    assert s["failed"] == [{"scenario": "drive", "seed": 1, "status": "failed", "reason": row["reason"]}], s


def test_killed_and_resumed_no_run_lost_none_twice(tmp_path, cpu_for_processes):
    out = str(tmp_path / "mc")
    cmd = [sys.executable, "-m", "tools.cli", "montecarlo", "--runs", "3", "--duration", "95", "--workers", "2",
           "--out", out, "--quiet"]
    p = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t_end = time.monotonic() + 300
    while time.monotonic() < t_end and len(montecarlo.read_rows(out)) < 2 and p.poll() is None:
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGKILL)             # the campaign and its workers, mid-run
    p.wait()
    before = montecarlo.read_rows(out)
    assert len(before) == 2, len(before)          # two workers: the first two finish, the third runs
    r = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    after = montecarlo.read_rows(out)
    assert sorted(int(x["seed"]) for x in after) == [1, 2, 3]                    # none lost, none twice
    assert after[:len(before)] == before                                         # what finished was kept
    assert "(1 this time)" in r.stdout, r.stdout
    with open(os.path.join(out, "runs.csv"), newline="") as f:
        assert len(list(csv.DictReader(f))) == 3


def test_bad_campaign_input_is_one_line(tmp_path, capsys, campaign):
    for args, what in ((["--runs", "0"], "--runs"), (["--runs", "2", "--duration", "50"], "--duration"),
                       (["--runs", "2", "--grade", "mems"], "grade"), (["--runs", "2", "--scenario", "nosuch"], "nosuch"),
                       (["--runs", "2", "--set", "gps.nope=1"], "gps.nope")):
        assert cli.main(["montecarlo", *args, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], (args, err)
    assert cli.main(["montecarlo", "--runs", "2", "--out", str(campaign)]) == 2     # results there: --resume
    assert "--resume" in capsys.readouterr().err


def test_on_a_cluster_started_by_hand(tmp_path, cpu_for_processes):
    """``--scheduler``: a scheduler and a worker started as docs/montecarlo.md says (here on
    127.0.0.1), the run on that worker equal to the same seed on the LocalCluster."""
    port = 28786 + os.getpid() % 1000
    addr = "tcp://127.0.0.1:%d" % port
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--dashboard-address", ":0"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", addr, "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard"], cwd=ROOT,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "mc"
        assert cli.main(["montecarlo", "--runs", "1", "--seed-start", "2", "--duration", "95", "--scheduler", addr,
                         "--out", str(out), "--quiet"]) == 0
    finally:
        for p in procs[::-1]:
            p.terminate()
            p.wait(20)
    row = montecarlo.read_rows(str(out))[0]
    assert row["status"] == "ok" and row["seed"] == "2", row
    local, _, _ = montecarlo.run_one({"scenario": "drive", "seed": 2, "duration_s": 95.0})
    assert all(float(row[k]) == local[k] for k in montecarlo.METRICS if k in local), (row, local)
