"""The reference smoother and ``tgins bench`` (issue 13): the CAN replay, the graph, the importers."""
import gzip
import json
import math
import os

import numpy as np
import pytest

from estimator import metrics, sensor_record, smoother
from hil.rigs import can_replay
from hil.rigs.system import SystemRig, unit_config_default
from hil.world import scenarios
from tools import cli, matlog

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "kfgins")


def _cli(*args):
    return cli.main([str(a) for a in args])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A 120 s realistic drive, seed 4: ``tgins demo`` and ``tgins simulate --can-log`` of it."""
    d = tmp_path_factory.mktemp("bench")
    assert _cli("demo", "--duration", 120, "--seed", 4, "--out", d / "demo", "--quiet", "--no-plots") == 0
    assert _cli("simulate", "--duration", 120, "--seed", 4, "--mcu-runtime", "cpython", "--can-log",
                d / "sim" / "can.csv", "--out", d / "sim", "--quiet") == 0
    return d


def test_bench_on_a_simulated_can_log_gives_the_demos_ekf_output(runs):
    """The JSD's CAN stream of ``tgins simulate`` replayed into the JN twin: byte for byte the serial
    output of ``tgins demo`` with the same seed (the same firmware, the frames at their bus times;
    a CSV log: its float stamps keep the ns)."""
    out = runs / "b_sim"
    assert _cli("bench", "--can-log", runs / "sim" / "can.csv", "--truth", runs / "sim" / "truth.mat",
                "--out", out, "--no-plots") == 0
    demo = (runs / "demo" / "capture.bin").read_bytes()
    assert len(demo) > 100_000 and (out / "capture.bin").read_bytes() == demo


def test_bench_on_the_demos_log_writes_the_design_keys(runs):
    log = next((runs / "demo").glob("log_*.mat"))
    out = runs / "b_log"
    assert _cli("bench", "--log", log, "--truth", runs / "demo" / "truth.mat", "--out", out) == 0
    rep = json.loads((out / "bench.json").read_text())
    assert rep["duration_s"] == 120.0
    keys = ("pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "roll_rmse_deg", "pitch_rmse_deg",
            "yaw_rmse_deg", "pos_h_max_m", "nees_in_bounds_frac")
    for k in keys:
        assert math.isfinite(rep[k]) and math.isfinite(rep["smoother_" + k]), k
    assert rep["log_matches_replay"] is True          # the unit's recorded log is the replay's output
    assert 0.0 <= rep["smoother_nees_in_bounds_frac"] <= 1.0
    assert (out / "bench_errors.png").stat().st_size > 10_000 and (out / "bench_ratio.png").exists()


def test_bench_isam2_beside_the_batch(runs):
    out = runs / "b_isam2"
    assert _cli("bench", "--can-log", runs / "demo" / "can.csv", "--truth", runs / "demo" / "truth.mat",
                "--isam2", "--out", out, "--no-plots") == 0
    rep = json.loads((out / "bench.json").read_text())
    assert rep["isam2_realtime_factor"] > 1.0 and rep["isam2_states"] == rep["smoother_states"]
    assert abs(rep["isam2_pos_h_rmse_m"] - rep["smoother_pos_h_rmse_m"]) < 0.1
    # the forward bound: iSAM2's states as first estimated, the EKF beside them
    assert rep["isam2_forward_pos_h_rmse_m"] > rep["isam2_pos_h_rmse_m"]
    assert rep["pos_h_ratio_to_forward"] == rep["pos_h_rmse_m"] / rep["isam2_forward_pos_h_rmse_m"]
    assert rep["isam2_forward_s"] > 0.0


def test_bench_without_truth_compares_the_two(runs):
    out = runs / "b_notruth"
    assert _cli("bench", "--can-log", runs / "demo" / "can.csv", "--out", out, "--no-plots") == 0
    rep = json.loads((out / "bench.json").read_text())
    assert "pos_h_rmse_m" not in rep and 0.0 < rep["ekf_vs_smoother_pos_h_rmse_m"] < 5.0


@pytest.mark.parametrize("args, words", [
    ((), "give --can-log"),
    (("--can-log", "nope.log"), "no such file"),
    (("--imu", "x.txt"), "no such file"),
])
def test_bench_bad_arguments_are_one_line(tmp_path, capsys, args, words):
    assert _cli("bench", "--out", tmp_path, *args) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1


def test_bench_on_a_file_that_is_no_can_log(tmp_path, capsys):
    junk = tmp_path / "junk.log"
    junk.write_text("this is not a candump log\n" * 3)
    assert _cli("bench", "--can-log", junk, "--out", tmp_path) == 2
    err = capsys.readouterr().err.strip()
    assert "junk.log" in err and len(err.splitlines()) == 1


def test_bench_log_without_its_can_stream(runs, tmp_path, capsys):
    log = next((runs / "demo").glob("log_*.mat"))
    lonely = tmp_path / log.name
    lonely.write_bytes(log.read_bytes())
    assert _cli("bench", "--log", lonely, "--out", tmp_path) == 2
    assert "can.csv" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- the graph
@pytest.fixture(scope="module")
def gps_drive(tmp_path_factory):
    """400 s of the drive with the realistic GPS (the rest ideal), seed 1, its CAN stream logged;
    the receiver's true latency measured from outside (world epochs against the JN's receipts)."""
    d = tmp_path_factory.mktemp("gpsdrive")
    sc = scenarios.drive_with(["gps"])
    rig = SystemRig(sc, 1, jn_kwargs={"layout": "extended"}, can_log=str(d / "can.log"))
    from hil.world.truth import TruthRecorder
    from tools.recorder import Recorder
    truth = TruthRecorder(100)
    rig.world.observers.append(truth)
    rec = Recorder()
    rig.connect("vcp", lambda t, data: rec.feed(data))
    f = rig.jn.filter
    prior = f.gps_latency
    receipts = []
    update = f.update_gps_deg

    def spy(t_fix, *a, **k):                     # the receipt time the aiding worked t_fix out from
        receipts.append(t_fix + f.gps_latency + rig.jn.epoch_ms / 1000.0)
        return update(t_fix, *a, **k)
    f.update_gps_deg = spy
    rig.run(400.0)
    rig.close()
    t = truth.save(str(d / "truth.mat"), {})
    record = sensor_record.from_can(can_replay.read_log(str(d / "can.log")))
    epochs = np.array([e[0] for e in rig.world.gps_model.log])
    rx = record.gps["t_rx"]
    true_latency = float(np.mean(rx - epochs[np.searchsorted(epochs, rx) - 1]))
    log = rec.arrays()
    raw = metrics.raw_gps(rig.jsd_stats["gps_fix_errors"])
    rx_jn = np.array(receipts)
    filter_latency = {"prior": prior, "est": f.gps_latency, "sigma": f.sigma(21),
                      "true": float(np.mean(rx_jn - epochs[np.searchsorted(epochs, rx_jn) - 1]))}
    return record, log, t, true_latency, raw, filter_latency


def test_the_filter_learns_the_receivers_latency_from_motion(gps_drive):
    """The unit configuration gives the GPS latency as a prior (0.10 +- 0.05 s, an assumption); this
    receiver drew another (the realistic world: 30-120 ms, plus its jitter, the NMEA transmission
    and the forwarding over CAN).  The latency that matters is fix epoch -> the JN's receipt of the
    whole fix, measured here from the outside (the world's epochs against the receipts the filter
    is handed); the filter's estimate, error state 21, comes within 3 of its sigmas (or 10 ms) of
    it and closer than a third of the prior's error.  (The smoother's drive: one run for both.)"""
    L = gps_drive[5]
    prior, est, sig, true = L["prior"], L["est"], L["sigma"], L["true"]
    assert abs(prior - true) > 0.02, (prior, true)     # the drawn receiver is not the prior's
    assert abs(est - true) < max(3 * sig, 0.01) and abs(est - true) < abs(prior - true) / 3, (est, sig, true, prior)
    assert sig < 0.01


def test_the_smoother_beats_the_filter_and_finds_the_latency(gps_drive):
    record, log, truth, true_latency, raw, _ = gps_drive
    sm = smoother.Smoother(unit_config_default())
    sol = sm.batch(record.check(), smoother.guide_of(log))
    s = metrics.report(sol.log(), truth)
    e = metrics.report(log, truth)
    # the receiver's slow error is all but unobservable (one draw over 400 s): either may be nearer
    # it; what the data do determine -- velocity, heading -- the smoother gets better
    assert s["pos_h_rmse_m"] < 0.6 * raw["gps_raw_h_rmse_m"], (s, raw)
    assert s["vel_rmse_mps"] < 0.8 * e["vel_rmse_mps"] and s["yaw_rmse_deg"] <= e["yaw_rmse_deg"] + 0.005, (s, e)
    # the configuration's latency (0.10 s) is a prior; the receiver's comes out of the data (measured:
    # 140 ms against 156 ms receipt - epoch; the EKF's estimate is as far below: docs/smoother.md)
    prior_error = abs(sm.p.gps_lat0 - true_latency)
    assert prior_error > 0.02
    assert abs(sm.latency_s - true_latency) < min(0.02, prior_error / 2), (sm.latency_s, true_latency)
    vals, frac, _ = metrics.nees(sol.nees_input(), truth)
    assert 0.3 < vals.mean() / 9.0 < 2.0, vals.mean() / 9.0     # its covariance is of the right size


def test_isam2_reaches_the_batch_solution(gps_drive):
    record, log, truth, _, _, _ = gps_drive
    short = sensor_record.SensorRecord(*(_cut(x, 200.0) for x in (record.imu, record.gps, record.vel, record.mag,
                                                                      record.speed, record.temp)))
    b = smoother.Smoother(unit_config_default()).batch(short, smoother.guide_of(log), covariances=False)
    si = smoother.Smoother(unit_config_default())
    i = si.incremental(short, smoother.guide_of(log), forward_every=2)
    assert si.timing["updates"] > 900
    rb, ri = metrics.report(b.log(), truth), metrics.report(i.log(), truth)
    assert abs(rb["pos_h_rmse_m"] - ri["pos_h_rmse_m"]) < 0.05 and abs(rb["yaw_rmse_deg"] - ri["yaw_rmse_deg"]) < 0.01
    # the forward estimates: each state as first estimated -- the last one is the smoother's last
    f = si.filtered
    assert len(f.t) == len(i.t[::2]) + (len(i.t) % 2 == 0) and f.t[-1] == i.t[-1] and f.t[1] == i.t[2]
    assert np.allclose(f.log()["LAT[deg]"][-1], i.log()["LAT[deg]"][-1], atol=1e-9, rtol=0)
    assert np.allclose(f.vel_ned[-1], i.vel_ned[-1], atol=1e-6)
    # ... and the earlier ones see only the past: their velocity clearly worse than the smoothed
    # (the position not on every 200 s piece: its correlated GPS error is not the future's to know)
    rf = metrics.report(f.log(), truth)
    assert rf["vel_rmse_mps"] > 1.2 * ri["vel_rmse_mps"], (rf, ri)


def test_the_constraint_and_standstill_weigh_per_second_what_the_ekf_s_do():
    """Correlated over 1 s (the configuration), a 5 Hz state's constraint carries per second the
    information the EKF's 10 Hz updates carry -- not the ~9.5x a white constraint would."""
    from mcu_twin.nav.aiding.nhc import NhcAiding, STEP_S as NHC_STEP
    from mcu_twin.nav.aiding.zupt import ZuptAiding, STEP_S as ZUPT_STEP
    cfg = unit_config_default()
    lat, vert, still = smoother.Smoother(cfg).correlated_sigmas(0.2)
    nhc, zupt = NhcAiding(cfg), ZuptAiding(cfg)
    info = lambda sigma, step: 1.0 / (sigma * sigma * step)          # noqa: E731  [1/(m/s)^2 per s]
    for mine, ekf, step in ((lat, nhc.sig_lat, NHC_STEP), (vert, nhc.sig_vert, NHC_STEP), (still, zupt.sigma, ZUPT_STEP)):
        assert abs(info(mine, 0.2) / info(ekf, step) - 1.0) < 0.1, (mine, ekf)


def _cut(d, t_end):
    key = "t" if "t" in d else "t_rx"
    s = d[key] <= t_end
    return {k: v[s] for k, v in d.items()}


def test_route_frame_keeps_metres_over_a_long_route():
    """20 km east then north: a fix's position in the frame and back is exact, and a step's length
    in the frame is the step on the ellipsoid (the radii at each step)."""
    n = 2001
    lat = np.radians(50.0) + np.concatenate([np.zeros(1000), np.linspace(0, 0.003, 1001)])
    lon = np.radians(14.0) + np.concatenate([np.linspace(0, 0.003, 1000), np.full(1001, 0.003)])
    h = np.full(n, 300.0)
    t = np.arange(n, dtype=float)
    fr = smoother.RouteFrame(t, lat, lon, h)
    la, lo, hh = fr.to_lla(t + 0.2, fr.n + 0.5, fr.e - 0.5, fr.d)
    n2, e2, _ = fr.from_lla(t + 0.2, la, lo, hh)
    assert np.max(np.abs(n2 - fr.n - 0.5)) < 1e-6 and np.max(np.abs(e2 - fr.e + 0.5)) < 1e-6
    from mcu_twin.nav import earth
    rm, _ = earth.radii(math.radians(50.0) + 0.0015)
    assert abs((fr.n[-1] - fr.n[999]) - 0.003 * (rm + 300.0)) < 1e-3


# ---------------------------------------------------------------------------------------------- imports
@pytest.mark.parametrize("start", [(), ("--init-att=-0.317,0.132,130.383",)],
                         ids=["static alignment", "given attitude"])
def test_kfgins_example_through_the_twins_ekf_and_the_smoother(tmp_path, start):
    """The example (its first 60 s still): aligned on them, or started from the attitude at the
    first fix (the truth's, as KF-GINS is given it)."""
    out = tmp_path / "k"
    assert _cli("bench", "--imu", os.path.join(EXAMPLE, "imu.txt.gz"), "--gnss", os.path.join(EXAMPLE, "gnss.txt"),
                "--truth", os.path.join(EXAMPLE, "truth.nav"), "--lever", "0.5,-0.1,-1.0", "--out", out,
                "--no-plots", *start) == 0
    rep = json.loads((out / "bench.json").read_text())
    assert rep["gps_updates"] > 100 and rep["rejected"] == 0
    assert rep["pos_h_rmse_m"] < 0.1 and rep["smoother_pos_h_rmse_m"] < rep["pos_h_rmse_m"]
    assert rep["yaw_rmse_deg"] < 0.2 and rep["smoother_yaw_rmse_deg"] < 0.2


def _write_variant(src, dst, sep=" ", header=None, comment=None):
    opener = gzip.open if src.endswith(".gz") else open
    with opener(src, "rt") as f:
        rows = [r for r in f.read().splitlines() if r and r[0] not in "#%"]
    with open(dst, "w") as f:
        if comment:
            f.write(comment + "\n")
        if header:
            f.write(header + "\n")
        for r in rows:
            f.write(sep.join(r.split()) + "\n")
    return rows


def test_importers_take_commas_headers_and_comments(tmp_path):
    from tools import imports
    a = imports.read_imu(os.path.join(EXAMPLE, "imu.txt.gz"))
    p = str(tmp_path / "imu.csv")
    _write_variant(os.path.join(EXAMPLE, "imu.txt.gz"), p, ",", "t,dthx,dthy,dthz,dvx,dvy,dvz", "// exported")
    b = imports.read_imu(p)
    assert all(np.allclose(x, y) for x, y in zip(a, b))
    g = str(tmp_path / "gnss.csv")
    _write_variant(os.path.join(EXAMPLE, "gnss.txt"), g, "; ", "time;lat;lon;h;sn;se;sd")
    assert np.allclose(imports.read_gnss(g)[1], imports.read_gnss(os.path.join(EXAMPLE, "gnss.txt"))[1])


@pytest.mark.parametrize("edit, words", [
    ("backwards", "does not increase"),
    ("degrees", "degrees"),
    ("g_units", "not ~9.8"),
    ("columns", "columns"),
])
def test_importers_reject_what_they_cannot_trust(tmp_path, capsys, edit, words):
    rows = _write_variant(os.path.join(EXAMPLE, "imu.txt.gz"), str(tmp_path / "ok.txt"))
    a = np.array([[float(x) for x in r.split()] for r in rows[:3000]])
    if edit == "backwards":
        a[1500, 0] = a[1400, 0]
    elif edit == "degrees":
        a[:, 1:4] *= 180.0 / math.pi * 1000.0
    elif edit == "g_units":
        a[:, 4:7] /= 9.80665
    lines = [" ".join("%.9g" % x for x in r) for r in a]
    if edit == "columns":
        lines[2000] += " 1.0"
    p = tmp_path / "imu.txt"
    p.write_text("\n".join(lines) + "\n")
    assert _cli("bench", "--imu", p, "--gnss", os.path.join(EXAMPLE, "gnss.txt"), "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "imu.txt" in err and len(err.splitlines()) == 1, err


def test_demo_writes_its_can_stream(runs):
    frames = list(can_replay.read_log(str(runs / "demo" / "can.csv")))
    assert len(frames) > 50_000 and frames[0][0] > 0 and all(0x14B <= f[1] <= 0x153 for f in frames[:1000])
    log = matlog.load(str(next((runs / "demo").glob("log_*.mat"))))
    assert len(log["time[ms]"]) > 5000


def test_the_configuration_study_replays_a_drive_as_the_unit_ran_it(runs):
    """``benchmarks/accuracy_drive.py config``: the demo's CAN stream through the JN twin with the
    shipped configuration scores what the demo scored (a bit-exact replay); a changed figure moves
    the filter's sigmas the way it must (a larger gyro axis misalignment: a larger tilt sigma); a
    figure the configuration has not is refused."""
    import json as _json
    import sys
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
    import accuracy_drive as ad
    rep = _json.load(open(runs / "demo" / "report.json"))
    shipped = ad.config_variant(str(runs / "demo"), {})
    assert shipped["nees_in_band"] == rep["nees_in_bounds_frac"], (shipped, rep["nees_in_bounds_frac"])
    assert abs(shipped["pos_h_rmse_m"] - rep["pos_h_rmse_m"]) < 0.05     # the filter's states, not its output's
    more = ad.config_variant(str(runs / "demo"), ad.parse_variant("gyro.axis_misalignment_deg=0.2"))
    assert more["tilt_sigma_deg"] > 1.2 * shipped["tilt_sigma_deg"], (more, shipped)
    with pytest.raises(SystemExit):
        ad.config_variant(str(runs / "demo"), {"gyro.no_such_figure": 1.0})
