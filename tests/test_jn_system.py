"""The navigation unit and the whole system: protocol behaviour, accuracy bars, consistency, MicroPython."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hil.rigs.system import IDEAL_UNIT_CONFIG, unit_config_default

from estimator import metrics
from hil.replay import jn as mpy_jn, jsd as mpy_jsd
from hil.rigs.system import SystemRig
from hil.world import scenarios
from hil.world.truth import TruthRecorder
from mcu_twin.link import serial_frames as sf
from tools import cli, matlog
from tools.recorder import Recorder


def _host(rig, port="vcp"):
    """The host end on ``port``: a Recorder (texts timed in [ns]) and every byte it got."""
    rec, raw = Recorder(), bytearray()

    def rx(t_ns, data):
        raw.extend(data)
        rec.feed(data, t_ns)
    rig.connect(port, rx)
    return rec, raw


def _request(rig, msg_id, port="vcp"):
    rig.send(port, sf.text_message(msg_id, "GET info about UNIT!" if msg_id == 1 else "GET status"))


def test_status_sequence_info_and_requests():
    sc = scenarios.get("ideal")
    rig = SystemRig(sc, seed=2, jn_kwargs={"init_s": 5.0, "layout": "extended"})
    rec, _ = _host(rig)
    uart, uart_raw = _host(rig, "uart")
    rig.run(8.0)
    assert rec.status_messages() == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF]
    assert rec.layout is not None and rec.layout.names[10] == "LAT[deg]" and rec.layout.types[10] == 10
    n_info = sum(1 for _, f in rec.texts if f[0] == "002")
    _request(rig, sf.ID_GET_INFO)
    _request(rig, sf.ID_GET_STATUS)
    rig.run(8.5)
    assert sum(1 for _, f in rec.texts if f[0] == "002") == n_info + 1
    assert rec.status_messages()[-1] == sf.STATUS_EKF and len(rec.status_messages()) == 4
    assert rec.decoder.bad == 0 and len(rec.records) > 200
    # the RS-232 port carries the thesis layout: 19 fields, X = 81; the first status message included
    assert uart.status_messages()[:3] == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF]
    assert sf.info_message() in uart_raw and uart.layout.names == tuple(n for n, _ in sf.THESIS_FIELDS)


def test_jsd_side_in_a_second_process_gives_the_same_bytes():
    """parallel=True (the world's open-loop half produced in this process, its events and the JSD
    in a forked one, CAN frames streamed back per chunk) against one process: the same VCP bytes,
    decoded records and truth, also across a resumed run with a host request."""
    sc = scenarios.get("ideal")
    got = []
    for parallel in (False, True):
        rig = SystemRig(sc, seed=2, jn_kwargs={"init_s": 5.0, "layout": "extended"}, parallel=parallel)
        rec, raw = _host(rig)
        tr = TruthRecorder(100)
        rig.world.observers.append(tr)
        rig.run(12.0)
        _request(rig, 1)
        rig.run(25.0)
        rig.close()
        got.append((bytes(raw), rec.records, tr.arrays()["lat_deg"], rig.jsd_stats, rec.texts))
    (b1, r1, lat1, s1, t1), (b2, r2, lat2, s2, t2) = got
    assert len(b1) > 200_000 and b1 == b2 and repr(r1) == repr(r2) and t1 == t2       # (NaN != NaN: by repr)
    assert sum(1 for _, f in t2 if f[0] == "002") == 2       # the start-up info and the answer
    assert np.array_equal(lat1, lat2) and len(lat1) == 2501
    assert s1 == s2 and s1["can_frames"] > 15000


def test_the_output_does_not_depend_on_the_chunk_length():
    """The JN catches up after every world chunk; 2 s (the default) and 7 s chunks give the same bytes."""
    sc = scenarios.get("ideal")
    out = []
    for chunk_s in (2.0, 7.0):
        rig = SystemRig(sc, seed=3, jn_kwargs={"init_s": 5.0}, parallel=False)
        _, raw = _host(rig)
        rig.chunk_s = chunk_s
        rig.run(15.0)
        rig.close()
        out.append(bytes(raw))
    assert len(out[0]) > 80_000 and out[0] == out[1]


def test_sensor_data_lost_and_recovery():
    sc = scenarios.get("ideal")
    rig = SystemRig(sc, seed=2, jn_kwargs={"init_s": 3.0}, jsd_kwargs={"can_faults": ((6.0, 0.5),)})
    rec, _ = _host(rig)
    rig.run(9.0)
    st = rec.status_messages()
    assert st[:3] == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF]
    assert st[3:] == [sf.STATUS_LOST, sf.STATUS_EKF]
    t_lost = [t for t, f in rec.texts if f[0] == "004" and f[1] == sf.STATUS_LOST][0]
    assert 6.1e9 <= t_lost <= 6.13e9                    # > 100 ms without data, reported on the next tick


IDEAL_UNIT = unit_config_default(IDEAL_UNIT_CONFIG)     # the ideal world's vehicle: antenna at the IMU


def _ideal_run(name, duration_s, seed=1):
    """``name`` (the ideal world, or it with an outage) navigated by the extended-layout JN of the
    ideal unit for ``duration_s``: the report, the NEES, and the errors against the truth."""
    sc = scenarios.get(name)
    rig = SystemRig(sc, seed, jn_kwargs={"layout": "extended"}, unit_config=IDEAL_UNIT)
    rec, _ = _host(rig)
    tr = TruthRecorder(100)
    rig.world.observers.append(tr)
    rig.run(duration_s)
    truth = tr.arrays()
    log = matlog.log_arrays(rec.layout.names, rec.records)
    vals, frac, (lo, hi) = metrics.nees(rig.probe.arrays(), truth)
    return metrics.report(log, truth), frac, float(np.mean(vals > hi)), metrics.nav_errors(log, truth)


@pytest.fixture(scope="module")
def ideal_drive():
    """The ideal world's whole drive (660 s), seed 1: one run for the bars and the outage's reference
    (a run's output does not depend on where it stops: the chunk test above)."""
    return _ideal_run("ideal", scenarios.get("ideal").default_duration_s)


def test_accuracy_bars_in_the_ideal_world(ideal_drive):
    """The ideal world is easier than the unit configuration says a real unit is (its GPS error
    mostly fast, its calibration exact): the filter must meet the bars and never claim more than
    it has -- epochs above the NEES band at most 5 % -- but may be cautious (below the band).
    (One seed: the bars that count are the realistic world's, below and benchmarks/accuracy_drive.py.)"""
    rep, nees_frac, above, _ = ideal_drive
    assert rep["pos_h_rmse_m"] <= 1.0, rep
    assert rep["yaw_rmse_deg"] <= 0.3, rep
    assert rep["roll_rmse_deg"] <= 0.05 and rep["pitch_rmse_deg"] <= 0.05, rep
    assert above <= 0.05, (above, nees_frac)


def test_a_30_s_gps_outage_adds_at_most_3_m(ideal_drive):
    """The same drive with the receiver dark 400-430 s: the worst horizontal error over 400-440 s
    against the ideal run's."""
    assert scenarios.get("outage").gps.outages == ((400.0, 30.0),)
    worst = {}
    for name, e in (("ideal", ideal_drive[3]), ("outage", _ideal_run("outage", 445.0)[3])):
        w = (e["t"] >= 400.0) & (e["t"] <= 440.0)
        worst[name] = float(np.hypot(e["n"], e["e"])[w].max())
    assert worst["outage"] - worst["ideal"] <= 3.0, worst
    assert worst["outage"] > worst["ideal"]               # the outage did degrade something


def test_complementary_filter_mode():
    sc = scenarios.get("ideal")
    rig = SystemRig(sc, 2, jn_kwargs={"mode": "cf", "layout": "extended"}, unit_config=IDEAL_UNIT)
    rec, _ = _host(rig)
    tr = TruthRecorder(100)
    rig.world.observers.append(tr)
    rig.run(200.0)
    assert rec.status_messages()[-1] == sf.STATUS_CF
    rep = metrics.report(matlog.log_arrays(rec.layout.names, rec.records), tr.arrays())
    assert rep["pos_h_rmse_m"] < 3.0 and rep["yaw_rmse_deg"] < 1.0, rep      # a working, cruder alternative
    # the mode says what it provides: no covariance, so no standard deviations in its layout
    assert not any(n.startswith("STD_") for n in rec.layout.names)
    assert "GPS_COURSE[deg]" in rec.layout.names and "MAG_HEADING[deg]" in rec.layout.names
    assert not rig.probe.samples


def test_demo_cli_outputs(tmp_path, capsys):
    out = tmp_path / "demo"
    rc = cli.main(["demo", "--duration", "100", "--seed", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "horizontal position RMSE" in text and "EKF start" in text
    rep = json.load(open(out / "report.json"))
    for k in ("duration_s", "realtime_factor", "pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "roll_rmse_deg",
              "pitch_rmse_deg", "yaw_rmse_deg", "pos_h_max_m", "nees_in_bounds_frac"):
        assert isinstance(rep[k], float), k
    log = matlog.load(str(out / rep["log"]))
    assert rep["log"] == "log_2015-05-20_100000.mat" and len(log["time[ms]"]) == rep["data_messages"]
    # the capture is exactly the bytes sent; decoding it again gives the same records
    got = []
    d = sf.Decoder(on_data=lambda b, x: got.append(bytes(b[:x])))
    d.feed(open(out / "capture.bin", "rb").read())
    d.flush()
    assert len(got) == rep["data_messages"] and d.bad == 0
    for f in ("track.png", "errors.png", "headings.png", "truth.mat", "uart_capture.bin"):
        assert os.path.getsize(out / f) > 1000


def test_demo_bad_input(tmp_path, capsys):
    assert cli.main(["demo", "--duration", "0", "--out", str(tmp_path)]) == 2
    assert cli.main(["demo", "--mavlink", "nonsense:xx", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("tgins: error:") for line in err)


def test_both_units_in_micropython_on_45_s(tmp_path):
    """Both units in the WebAssembly MicroPython on 45 s of the ideal drive, the JN aligning for 15 s
    (the thesis' 60 s is the default's: ``init_s``, as the other runtimes' tests; 90 s of it took
    2.5 min of CI): the JSD's CAN frames and the JN's 30 s of messages as the CPython run's."""
    sc = scenarios.get("ideal")
    kw = {"layout": "extended", "init_s": 15.0}
    rig = SystemRig(sc, 4, jn_kwargs=kw, record_hal=True)
    rig.run(45.0)
    a = mpy_jsd.replay(rig.jsd, str(tmp_path / "jsd.bin"))
    assert a["can_frames"] > 25000 and a["max_abs_diff"] <= 1e-6
    b = mpy_jn.replay_jn(rig, str(tmp_path / "jn.bin"), unit_kwargs=kw)
    assert b["within_float32"] and b["vcp_bytes"] > 400_000     # 30 s of 143-byte messages after the 15 s init
    assert b["messages"] > 2900 and b["max_rel_diff"] <= 2.0 ** -23       # ~29.5 s of 100 Hz messages


def _jn_stream(rows):
    """Info message + data messages of the extended layout, as the JN writes them."""
    from mcu_twin.link.serial_frames import EXTENDED_FIELDS
    enc = sf.DataEncoder(sf.Layout(EXTENDED_FIELDS))
    return sf.info_message(EXTENDED_FIELDS) + b"".join(bytes(enc.encode(r)) for r in rows)


def test_output_comparison_is_float32_rounding_at_the_field_scale():
    """The MicroPython check passes last-bit noise of a value crossing zero, and catches a real
    difference: 1e-5 of the field's range in one pitch value."""
    from mcu_twin.link.serial_frames import EXTENDED_FIELDS
    n = sf.Layout(EXTENDED_FIELDS).n_values           # the CRC-16 field is the encoder's
    rows = [[10 * k] + [float(k + 1)] * (n - 1) for k in range(50)]      # time[ms] is an integer
    k_pitch = [f for f, _ in EXTENDED_FIELDS].index("PITCH[deg]")
    rows[3][k_pitch] = 6.0e-5
    ref = _jn_stream(rows)
    noisy = [list(r) for r in rows]
    noisy[3][k_pitch] = 6.0e-5 * (1 + 2e-6)              # 1e-10 deg: far below float32 of a 50 deg range
    assert mpy_jn.compare_serial(ref, _jn_stream(noisy))["within_float32"]
    bad = [list(r) for r in rows]
    bad[20][k_pitch] += 50.0 * 1e-5
    with pytest.raises(mpy_jsd.ReplayMismatch, match="PITCH"):
        mpy_jn.compare_serial(ref, _jn_stream(bad))


def test_a_failing_jsd_side_process_is_reported_not_hung():
    """The JSD side raises in the forked process: the JN side gets its traceback as an error."""
    sc = scenarios.get("ideal")
    rig = SystemRig(sc, seed=2, jn_kwargs={"init_s": 5.0}, parallel=True)
    unit, calls = rig.jsd.unit, [0]
    inner = unit._on_tick

    def failing_tick(now_us):
        calls[0] += 1
        if calls[0] > 3000:
            raise ZeroDivisionError("injected")
        inner(now_us)
    unit._on_tick = failing_tick                 # inherited by the fork
    with pytest.raises(RuntimeError, match="ZeroDivisionError: injected"):
        rig.run(20.0)
    assert rig._child is None                    # closed and joined


def _two_process_run_in_a_fresh_interpreter(inject, catch, report):
    """Run a two-process ideal-world rig for 30 s in a new interpreter with ``inject`` (code that
    sabotages ``rig``); it must exit by itself (timeout 120 s) and print ``report`` after ``catch``."""
    code = ("from hil.world import scenarios\nfrom hil.rigs.system import SystemRig\n"
            "rig = SystemRig(scenarios.get('ideal'), seed=2, jn_kwargs={'init_s': 5.0}, parallel=True)\n"
            + inject +
            "try:\n    rig.run(30.0)\nexcept %s as e:\n    print('failed', %s)\n" % (catch, report))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=os.path.join(os.path.dirname(__file__), ".."))
    assert out.returncode == 0 and out.stdout.split() == ["failed", "True"], out.stdout + out.stderr


def test_a_failure_on_the_jn_side_ends_the_run_and_the_interpreter():
    """The JN raises while the JSD side runs in its process: the error comes through, the other
    process is stopped and the interpreter exits (it used to hang at exit on the queue's feeder)."""
    _two_process_run_in_a_fresh_interpreter(
        "n = [0]\ninner = rig.jn._step\n"
        "def boom(now_us):\n    n[0] += 1\n    if n[0] > 1000:\n        raise ZeroDivisionError('injected')\n"
        "    inner(now_us)\n"
        "rig.jn._step = boom\n", "ZeroDivisionError", "rig._child is None")


def test_an_interpreter_whose_jsd_side_failed_still_exits():
    """Chunks queued for a JSD side that died are dropped at exit, not waited for (it used to hang)."""
    _two_process_run_in_a_fresh_interpreter(
        "def boom(now_us):\n    raise ZeroDivisionError('injected')\n"
        "rig.jsd.unit._on_tick = boom\n", "RuntimeError", "'injected' in str(e)")


# [s] the default drive through its town (907 s: the alignment, a stop at lights, the tunnel
# 519-579 s, the town's canyons and stops to 907 s): every aiding source and every hard part of the
# route, in half the whole drive's CI time; the whole 1779 s drive is benchmarks/accuracy_drive.py's
REALISTIC_PREFIX_S = 910.0


def test_the_realistic_drive_through_the_tunnel_and_the_town_meets_the_issue_12_bars(tmp_path):
    """The default drive (the realistic world, seed 5: one unit) to the end of its town: the
    navigation beats the magnetometer's heading and the raw GPS fixes, the tunnel costs at most 5 m
    -- issue 12's bars.  Its NEES bar (>= 0.9 of epochs in the band) is NOT met on every seed
    (README: seeds 1 and 2 miss it on the whole drive, cautious); here a floor under this run's
    0.95 guards against a regression, not the bar."""
    from tools import demo
    sc = scenarios.get("drive")
    assert sc.windows["urban"][0] + sc.windows["urban"][1] < REALISTIC_PREFIX_S < sc.default_duration_s
    rep = demo.run(sc, REALISTIC_PREFIX_S, 5, str(tmp_path), progress=False, plot=False, can_log=False)
    assert rep["yaw_rmse_deg"] <= 0.3 and rep["yaw_rmse_deg"] < rep["mag_heading_rmse_deg"] / 5, rep
    assert rep["roll_rmse_deg"] <= 0.05 and rep["pitch_rmse_deg"] <= 0.05, rep
    assert rep["pos_h_over_gps_raw"] <= 0.8, rep
    assert rep["tunnel_drift_m"] <= 5.0, rep
    assert rep["nees_in_bounds_frac"] >= 0.85, rep
    assert rep["zupt_updates"] > 0 and rep["nhc_updates"] > 0           # the stops and the car's constraint were used
    assert set(rep["rejected_by_source"]) == {"gps", "velocity", "mag", "zupt", "nhc"}
