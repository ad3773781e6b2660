"""MAVLink out (issue 15): the mapping's units and scalings, a pymavlink ground station in another
process getting the demo's stream at its rates with the log's values, commands and fuzz that change
nothing, MAVProxy detecting the vehicle, replay and record publishing, bad input."""
import json
import math
import re
import os
import random
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from mavlink_out import mapping
from mavlink_out.publisher import Publisher, parse_rates
from mcu_twin.link import serial_frames as sf
from tools import cli, matlog

ROOT = os.path.join(os.path.dirname(__file__), "..")
PY = sys.executable
NAMES = [n for n, _ in sf.EXTENDED_FIELDS]


def _free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def _record(**v):
    base = {"time[ms]": 123450, "ACCx[g]": 0.01, "ACCy[g]": -0.02, "ACCz[g]": -1.0, "GYRx[deg/s]": 1.0,
            "GYRy[deg/s]": -2.0, "GYRz[deg/s]": 10.0, "MAGx[mGauss]": 200.0, "MAGy[mGauss]": -50.0,
            "MAGz[mGauss]": 430.0, "LAT[deg]": 50.0812345678, "LON[deg]": 14.4123456789, "ALT[m]": 301.2345,
            "SPEEDx[m/s]": 3.0, "SPEEDy[m/s]": -4.0, "SPEEDz[m/s]": 0.5, "ROLL[deg]": 2.0, "PITCH[deg]": -3.0,
            "YAW[deg]": 270.0, "STD_N[m]": 3.0, "STD_E[m]": 4.0, "STD_D[m]": 2.5, "GPS_COURSE[deg]": 306.87}
    base.update(v)
    return [base.get(n, 0.0) for n in NAMES]


def test_the_mapping_follows_the_common_message_set():
    m = mapping.Mapping(NAMES)
    r = _record()
    a = m.attitude(r)
    assert a.time_boot_ms == 123450
    assert math.isclose(a.roll, math.radians(2)) and math.isclose(a.pitch, math.radians(-3))
    assert math.isclose(a.yaw, math.radians(-90))                              # yaw in -pi..pi
    assert math.isclose(a.yawspeed, math.radians(10)) and math.isclose(a.pitchspeed, math.radians(-2))
    q = m.attitude_quaternion(r)
    w, x, y, z = q.q1, q.q2, q.q3, q.q4
    assert math.isclose(w * w + x * x + y * y + z * z, 1.0)
    assert math.isclose(math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))), -90.0, abs_tol=1e-9)
    assert math.isclose(math.degrees(math.asin(2 * (w * y - z * x))), -3.0, abs_tol=1e-9)
    assert math.isclose(math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))), 2.0, abs_tol=1e-9)
    g = m.global_position_int(r)
    assert (g.lat, g.lon, g.alt, g.relative_alt) == (500812346, 144123457, 301234, 0)
    assert (g.vx, g.vy, g.vz, g.hdg) == (300, -400, 50, 27000)
    g2 = m.global_position_int(_record(**{"ALT[m]": 311.2345, "LAT[deg]": 50.0822345678}))
    assert g2.relative_alt == 10000                                          # above the first position
    lp = m.local_position_ned(_record(**{"ALT[m]": 311.2345, "LAT[deg]": 50.0822345678}))
    assert 110.0 < lp.x < 112.0 and abs(lp.y) < 1e-6 and math.isclose(lp.z, -10.0, abs_tol=1e-9)
    h = m.highres_imu(r)
    assert h.time_usec == 123450000 and math.isclose(h.zacc, -9.80665) and math.isclose(h.xmag, 0.2)
    assert math.isclose(h.zgyro, math.radians(10)) and h.fields_updated == 0x1FF        # no temperature bit
    v = m.vfr_hud(r)
    assert math.isclose(v.groundspeed, 5.0) and v.heading == 270 and math.isclose(v.climb, -0.5)
    gr = m.gps_raw_int(r)
    assert gr.fix_type == mav.GPS_FIX_TYPE_3D_FIX and gr.cog == 30687 and gr.satellites_visible == 255
    assert (gr.lat, gr.lon, gr.eph, gr.vel) == (0, 0, 65535, 65535) and (gr.h_acc, gr.v_acc) == (5000, 2500)
    assert m.gps_raw_int(_record(**{"GPS_COURSE[deg]": float("nan")})).fix_type == mav.GPS_FIX_TYPE_NO_FIX
    assert m.estimator_status(r).flags == 0                                 # not navigating yet
    st = m.statustext(sf.STATUS_EKF)
    assert st.severity == mav.MAV_SEVERITY_INFO and st.text == "EKF start"
    e = m.estimator_status(r)
    assert math.isclose(e.pos_horiz_accuracy, 5.0) and math.isclose(e.pos_vert_accuracy, 2.5)
    assert e.flags & mav.ESTIMATOR_POS_HORIZ_ABS
    hb = m.heartbeat()
    assert (hb.type, hb.autopilot, hb.system_status) == (mav.MAV_TYPE_GROUND_ROVER, mav.MAV_AUTOPILOT_GENERIC,
                                                         mav.MAV_STATE_ACTIVE)
    s = m.sys_status({"data_messages": 990, "bad_frames": 10})
    assert s.onboard_control_sensors_health & mapping.SENSORS == mapping.SENSORS and s.drop_rate_comm == 100
    assert m.statustext(sf.STATUS_LOST).severity == mav.MAV_SEVERITY_CRITICAL
    assert m.heartbeat().system_status == mav.MAV_STATE_CRITICAL
    assert not m.sys_status().onboard_control_sensors_health & mapping.INERTIAL
    # the thesis layout: no standard deviations, no GPS fields -> no ESTIMATOR_STATUS, no GPS_RAW_INT
    t = mapping.Mapping([n for n, _ in sf.THESIS_FIELDS])
    rt = [dict(zip(NAMES, r)).get(n) for n, _ in sf.THESIS_FIELDS]
    assert t.estimator_status(rt) is None and t.gps_raw_int(rt) is None and t.attitude(rt) is not None


def test_rates_are_wall_clock_and_inbound_is_counted_never_obeyed():
    """A publisher on a fake clock: each record message on its period's grid; hostile inbound
    packets counted and dropped, commands answered UNSUPPORTED."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.5)
    now = [100.0]
    pub = Publisher("udpout:127.0.0.1:%d" % rx.getsockname()[1], names=NAMES, clock=lambda: now[0], background=False)
    pub.status(sf.STATUS_EKF)
    for k in range(1000):                      # 10 s of records at 100 Hz
        pub.record(_record(**{"time[ms]": k * 10}))
        pub.pump()
        now[0] += 0.01
    want = {"ATTITUDE": 500, "HIGHRES_IMU": 500, "GLOBAL_POSITION_INT": 100, "ATTITUDE_QUATERNION": 100,
            "LOCAL_POSITION_NED": 100, "GPS_RAW_INT": 50, "VFR_HUD": 40, "ESTIMATOR_STATUS": 20, "HEARTBEAT": 10,
            "SYS_STATUS": 10, "STATUSTEXT": 1}
    assert all(abs(pub.sent[k] - n) <= 1 for k, n in want.items()), pub.sent
    # inbound: a GCS's packets and noise, to the publisher's own address
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    dest = pub.conn.port.getsockname()
    good = [mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3),
            mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
            mav.MAVLink_param_set_message(1, 1, b"X", 1.0, 9), mav.MAVLink_mission_request_list_message(1, 1, 0)]
    rng = random.Random(3)
    sent_bad = 0
    for k in range(400):
        m = good[k % 4]
        b = bytearray(m.pack(gcs))
        if k % 5 == 0:
            b[rng.randrange(1, len(b))] ^= 1 << rng.randrange(8)
            sent_bad += 1
        rx.sendto(bytes(b), dest)
        if k % 20 == 19:                 # read as it comes (a socket's buffer holds a few hundred)
            time.sleep(0.005)
            pub.pump()
    for _ in range(50):
        rx.sendto(bytes(rng.randrange(256) for _ in range(rng.randint(1, 300))), dest)
    time.sleep(0.05)
    pub.pump()
    got_good = sum(pub.inbound.values())
    assert pub.inbound_bad == sent_bad + 50 and got_good == 400 - sent_bad      # each datagram on its own
    assert set(pub.inbound) <= {"HEARTBEAT", "COMMAND_LONG", "PARAM_SET", "MISSION_REQUEST_LIST"}
    assert pub.sent["COMMAND_ACK"] == pub.inbound["COMMAND_LONG"] and pub.sent["MISSION_COUNT"] == pub.inbound["MISSION_REQUEST_LIST"]
    pub.close()
    rx.close()


def _messages(path):
    return [json.loads(line) for line in open(path)]


@pytest.fixture(scope="module")
def demo_with_gcs(tmp_path_factory):
    """The demo publishing to a pymavlink ground station in another process that commands it and
    sends fuzz; and the same demo without MAVLink, for its bytes."""
    tmp = tmp_path_factory.mktemp("mav")
    port = _free_port()
    rx = subprocess.Popen([PY, os.path.join(ROOT, "tests", "mavlink_receiver.py"), str(port), str(tmp / "rx.jsonl"),
                           "8", "--gcs"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert rx.stdout.readline().strip() == "READY"
    run = subprocess.run([PY, "-m", "tools.cli", "demo", "--duration", "200", "--seed", "2", "--no-plots", "--quiet",
                          "--out", str(tmp / "with"), "--mavlink", "udpout:127.0.0.1:%d" % port],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    out, err = rx.communicate(timeout=60)
    assert run.returncode == 0, run.stderr
    assert rx.returncode == 0, err
    plain = subprocess.run([PY, "-m", "tools.cli", "demo", "--duration", "200", "--seed", "2", "--no-plots", "--quiet",
                            "--out", str(tmp / "without")], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert plain.returncode == 0, plain.stderr
    return tmp, run.stdout, _messages(tmp / "rx.jsonl")


def test_a_ground_station_in_another_process_gets_every_message_at_its_rate_with_the_logs_values(demo_with_gcs):
    tmp, stdout, msgs = demo_with_gcs
    log, meta = matlog.load_recording(str(next((tmp / "with").glob("log_*.mat"))))
    by_time = {int(t): i for i, t in enumerate(log["time[ms]"])}
    kinds = {}
    for m in msgs:
        if m["_src"] == [1, 1]:
            kinds.setdefault(m["mavpackettype"], []).append(m)
    for kind, hz in mapping.DEFAULT_RATES.items():
        ms = kinds[kind]                                # record messages: from the first data message on
        t = np.array([m["_t"] for m in ms])
        rate = (len(t) - 1) / (t[-1] - t[0])
        assert abs(rate - hz) <= 0.1 * hz, (kind, rate, hz, len(t))
    hb = kinds["HEARTBEAT"]
    assert {(m["type"], m["autopilot"]) for m in hb} == {(mav.MAV_TYPE_GROUND_ROVER, mav.MAV_AUTOPILOT_GENERIC)}
    assert abs(np.mean(np.diff([m["_t"] for m in hb])) - 1.0) <= 0.1
    assert [m["text"] for m in kinds["STATUSTEXT"]] == [s for _, s in meta["status"]]
    n = 0
    for m in kinds["GLOBAL_POSITION_INT"]:
        i = by_time[m["time_boot_ms"]]
        assert abs(m["lat"] / 1e7 - log["LAT[deg]"][i]) <= 1e-7 and abs(m["lon"] / 1e7 - log["LON[deg]"][i]) <= 1e-7
        assert abs(m["alt"] / 1000.0 - log["ALT[m]"][i]) <= 0.001
        n += 1
    for m in kinds["ATTITUDE"]:
        i = by_time[m["time_boot_ms"]]
        for k, f in (("roll", "ROLL[deg]"), ("pitch", "PITCH[deg]"), ("yaw", "YAW[deg]")):
            d = m[k] - math.radians(log[f][i])
            assert abs(math.atan2(math.sin(d), math.cos(d))) <= 1e-4, (k, m[k], log[f][i])
        n += 1
    for m in kinds["HIGHRES_IMU"]:
        i = by_time[m["time_usec"] // 1000]
        assert abs(m["xacc"] - log["ACCx[g]"][i] * 9.80665) <= 1e-5 and abs(m["xmag"] - log["MAGx[mGauss]"][i] / 1000) <= 1e-6
    assert n > 100                                       # (how many: the wall time the data took)


def test_gcs_commands_and_fuzz_change_nothing_in_the_unit(demo_with_gcs):
    tmp, stdout, msgs = demo_with_gcs
    acks = [m for m in msgs if m["mavpackettype"] == "COMMAND_ACK"]
    assert {m["command"] for m in acks} == {mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN}
    assert {m["result"] for m in acks} == {mav.MAV_RESULT_UNSUPPORTED}
    assert {m["count"] for m in msgs if m["mavpackettype"] == "MISSION_COUNT"} == {0}
    line = next(x for x in stdout.splitlines() if x.startswith("MAVLink to"))
    inbound = int(line.split("inbound ")[1].split()[0])
    dropped = int(re.search(r"(\d+) malformed dropped", line).group(1))
    assert inbound >= 18 and "COMMAND_LONG" in line and "PARAM_SET" in line and dropped >= 50, line
    # the unit's output is the run without MAVLink, byte for byte
    assert (tmp / "with" / "capture.bin").read_bytes() == (tmp / "without" / "capture.bin").read_bytes()


# MAVProxy's script sits beside this Python (the test extras install it in the venv, not on PATH)
MAVPROXY = (os.path.join(os.path.dirname(sys.executable), "mavproxy.py")
            if os.path.exists(os.path.join(os.path.dirname(sys.executable), "mavproxy.py")) else shutil.which("mavproxy.py"))


@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy not installed (pip install MAVProxy; .ci/run does)")
def test_mavproxy_detects_the_vehicle_and_logs_the_stream(tmp_path):
    from pymavlink import mavutil
    port = _free_port()
    tlog = tmp_path / "mav.tlog"
    mp = subprocess.Popen([PY, MAVPROXY, "--master=udpin:127.0.0.1:%d" % port, "--daemon", "--non-interactive",
                           "--logfile=%s" % tlog], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    try:
        time.sleep(3.0)
        run = subprocess.run([PY, "-m", "tools.cli", "demo", "--duration", "120", "--no-plots", "--quiet",
                              "--out", str(tmp_path / "demo"), "--mavlink", "udpout:127.0.0.1:%d" % port],
                             cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        time.sleep(1.0)
    finally:
        mp.terminate()
        said = mp.communicate(timeout=20)[0]
    assert "Detected vehicle 1:1" in said and "AP: EKF start" in said, said
    log = mavutil.mavlink_connection(str(tlog))
    types = {}
    while True:
        m = log.recv_match()
        if m is None:
            break
        if m.get_srcSystem() == 1:
            types[m.get_type()] = types.get(m.get_type(), 0) + 1
    assert set(mapping.DEFAULT_RATES) <= set(types), types


def test_replay_publishes_the_log(tmp_path):
    """``tgins replay --mavlink``: the positions a receiver gets are the log's."""
    from tools import capture_parser, replay
    from test_pc_program import _capture
    rec = capture_parser.parse(_capture(400, sf.EXTENDED_FIELDS, 9))
    matlog.save_recording(str(tmp_path / "log.mat"), rec)
    log, _ = matlog.load_recording(str(tmp_path / "log.mat"))
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.5)
    only = ["GLOBAL_POSITION_INT=50"] + [k + "=0" for k in mapping.RECORD_MESSAGES if k != "GLOBAL_POSITION_INT"]
    pub = Publisher("udpout:127.0.0.1:%d" % rx.getsockname()[1], parse_rates(only))   # a socket's buffer holds ~300
    p = replay.Player(str(tmp_path / "log.mat"), speed=1.0, listeners=[pub])
    pub.set_layout(p.names)
    assert p.run() == 400
    pub.close()                                             # its thread stopped: the socket drains
    parser = mav.MAVLink(None)
    got = []
    try:
        while True:
            for m in parser.parse_buffer(rx.recv(4096)) or []:
                if m.get_type() == "GLOBAL_POSITION_INT":
                    got.append(m)
    except socket.timeout:
        pass
    i = {int(t): k for k, t in enumerate(log["time[ms]"])}
    assert len(got) > 100                                   # 4 s at 50 Hz
    assert all(m.lat == round(log["LAT[deg]"][i[m.time_boot_ms]] * 1e7) for m in got)


def test_mavlink_bad_input_is_one_line(tmp_path, capsys):
    for args in (["demo", "--mavlink", "nonsense:xx", "--out", str(tmp_path)],
                 ["demo", "--mavlink", "udpout:127.0.0.1:14550", "--mavlink-rate", "FOO=3", "--out", str(tmp_path)],
                 ["demo", "--mavlink-rate", "ATTITUDE=3", "--out", str(tmp_path)]):
        assert cli.main(args + ["--duration", "1", "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("tgins: error: "), err


def test_record_publishes_what_it_records(tmp_path):
    """``tgins record --mavlink``: the twin on a pty, the recorder publishing to a ground station
    in a third process; what it gets is the recorded log's."""
    from test_pc_program import Unit, _log
    port = _free_port()
    rx = subprocess.Popen([PY, os.path.join(ROOT, "tests", "mavlink_receiver.py"), str(port), str(tmp_path / "rx.jsonl"),
                           "4"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert rx.stdout.readline().strip() == "READY"
    unit = Unit(tmp_path, duration=40, speed=4)
    out = tmp_path / "rec"
    p = subprocess.run([PY, "-m", "tools.cli", "record", "--port", unit.port, "--out", str(out), "--view", "none",
                        "--mavlink", "udpout:127.0.0.1:%d" % port], cwd=ROOT, capture_output=True, text=True, timeout=120)
    unit.wait()
    rx.communicate(timeout=30)
    assert p.returncode == 0, p.stderr
    log, meta = matlog.load_recording(_log(out))
    i = {int(t): k for k, t in enumerate(log["time[ms]"])}
    msgs = _messages(tmp_path / "rx.jsonl")
    pos = [m for m in msgs if m["mavpackettype"] == "GLOBAL_POSITION_INT"]
    assert len(pos) > 50
    assert all(m["lat"] == round(log["LAT[deg]"][i[m["time_boot_ms"]]] * 1e7) for m in pos)
    assert [m["text"] for m in msgs if m["mavpackettype"] == "STATUSTEXT"] == [s for _, s in meta["status"]]
