"""Hardware in the loop across processes (issue 18): ``tgins twin jsd --world`` and ``tgins hil``.

The chain world -> twin jsd -> CAN (python-can udp_multicast in a private network namespace) ->
[a bridge with bus faults] -> twin jn -> pty -> tgins record, each its own process, scored against
the world's truth with the demo's metrics; the world process and the JSD twin alone in-process
(its sensors on ptys, its CAN on a virtual bus); the bridge's faults on virtual buses."""
import json
import os
import time

import can
import pytest

from hil.rigs import can_bridge
from tools import cli, hil_chain

NETNS_WHY = ("no private network namespace here (unshare -n needs CAP_SYS_ADMIN): udp_multicast cannot cross "
             "processes on this machine's loopback without it")


def _statuses(rep):
    return rep["status_messages"]


@pytest.fixture(scope="module")
def demo100(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo100")
    assert cli.main(["demo", "--duration", "100", "--out", str(out), "--quiet", "--no-plots"]) == 0
    return json.load(open(out / "report.json"))


def test_hil_four_processes_scored_as_the_demo(tmp_path, demo100, cpu_for_processes):
    if not hil_chain.netns_ok():
        pytest.skip(NETNS_WHY)
    out = tmp_path / "hil"
    assert cli.main(["hil", "--duration", "100", "--speed", "1", "--out", str(out), "--quiet"]) == 0
    rep = json.load(open(out / "report.json"))
    for f in ("truth.mat", "capture.bin", rep["log"], "world.json", "jsd.txt", "jn.txt", "record.txt"):
        assert (out / f).exists(), f
    st = _statuses(rep)
    assert "Start init 60 second" in st and "EKF start" in st, st
    # the JN ran from its alignment's end (60 s) to the end: ~100 messages a second
    assert rep["data_messages"] >= 3700, rep["data_messages"]
    # every byte the JN wrote reached the recorder, undamaged
    assert rep["recorder"]["crc_errors"] == 0 and rep["recorder"]["bad_frames"] == 0, rep["recorder"]
    assert rep["jn"]["vcp_lost"] == 0 and rep["cable"]["lost"] == 0, (rep["jn"], rep["cable"])
    assert rep["recorder"]["bytes"] == rep["jn"]["vcp_bytes"], (rep["recorder"], rep["jn"])
    # every CAN frame the JSD sent reached the JN (one bus, no bridge)
    assert rep["jsd"]["can_frames"] > 60000 and rep["jsd"]["can_frames"] == rep["jn"]["can_frames"], (rep["jsd"], rep["jn"])
    assert min(rep["jsd"]["gyro_good"]) > 95000 and max(rep["jsd"]["gyro_bad"]) == 0, rep["jsd"]
    assert all(v["lost"] == 0 for v in rep["world_lines"].values()), rep["world_lines"]
    # the same world as the demo's (the receiver's fixes to the last digit), navigated about as well
    assert rep["gps_raw_h_rmse_m"] == pytest.approx(demo100["gps_raw_h_rmse_m"], abs=1e-12)
    assert rep["pos_h_rmse_m"] < 2.0 and rep["pos_h_over_gps_raw"] < 0.8, rep
    assert rep["yaw_rmse_deg"] < 1.0 and rep["roll_rmse_deg"] < 0.2 and rep["pitch_rmse_deg"] < 0.2, rep
    t = rep["timing"]
    assert 9.5 < t["arrival_period_ms"]["mean"] < 10.5 and t["latency_ms"]["mean"] < 50.0, t


def test_hil_bus_faults_lost_and_recovered(tmp_path, cpu_for_processes):
    if not hil_chain.netns_ok():
        pytest.skip(NETNS_WHY)
    out = tmp_path / "hil_faults"
    # at 2x, the bridge's 0.5 s outage 40 s after it starts falls at ~80 s of unit time (filter running)
    faults = "drop=0.01,delay_ms=3,delay_p=0.02,reorder=0.01,burst_s=0.5,burst_every_s=40,seed=3"
    assert cli.main(["hil", "--duration", "100", "--speed", "2", "--out", str(out), "--quiet",
                     "--bus-faults", faults]) == 0
    rep = json.load(open(out / "report.json"))
    st = _statuses(rep)
    lost = "Sensor data lost - reset unit"
    # the outage is noticed while the filter runs, and it starts again when the data return
    assert any(x == lost and "EKF start" in st[:k] and "EKF start" in st[k + 1:] for k, x in enumerate(st)), st
    br = rep["bridge"]
    assert br["dropped"] > 100 and br["delayed"] > 100 and br["reordered"] > 100 and br["burst_lost"] > 100, br
    assert br["in"] == rep["jsd"]["can_frames"] and br["out"] == rep["jn"]["can_frames"], (br, rep["jsd"], rep["jn"])
    # the recorder keeps every byte that reached its port, intact: all the JN wrote but what a
    # stalled host made it drop from its transmit FIFO (counted; 0 on a machine that keeps up)
    jn = rep["jn"]
    assert rep["recorder"]["crc_errors"] == 0, rep["recorder"]
    assert rep["recorder"]["bytes"] == rep["cable"]["carried"] == jn["vcp_bytes"] - jn["vcp_lost"], (rep, jn)
    assert jn["vcp_lost"] < 0.02 * jn["vcp_bytes"], jn
    assert rep["pos_h_rmse_m"] < 5.0, rep["pos_h_rmse_m"]


def test_world_process_and_jsd_twin_on_ptys(tmp_path, cpu_for_processes):
    """The world in its process, the JSD twin here: the receiver's stored baud found through the
    ptys' termios (a wrong rate garbles), every gyro frame whole, a CAN cycle each 10 ms."""
    from hil.rigs.jsd_twin import JsdTwin
    from hil.rigs.world_feed import WorldProcess
    from hil.world import scenarios
    from tools.serial_port import open_port
    sc = scenarios.get("drive")
    sc.override("gps.remembered_baud", 38400)
    wp = WorldProcess(sc, 2, True, 6.0, 1.0, str(tmp_path))
    ports = {n: open_port(p, 9600, read_timeout_s=0, write_timeout_s=0) for n, p in wp.paths.items()}
    bus = can.Bus(interface="virtual", channel="hil-test-%d" % os.getpid())
    t0 = time.monotonic() + 0.3
    twin = JsdTwin(bus, ports, sc, 2, True, wp.conn, 1.0, t0)
    wp.go(t0)
    try:
        twin.run(6.0)
    finally:
        world = wp.finish()
        bus.shutdown()
        for p in ports.values():
            p.close()
    c = twin.counters()
    assert twin.unit.gps.baud_found == 38400, twin.unit.gps.baud_found
    assert min(c["gyro_good"]) > 5000 and max(c["gyro_bad"]) == 0, c
    assert 480 <= c["cycles"] <= 560 and c["can_errors"] == 0, c          # 100 Hz from the boot (0.5 s)
    assert world["lines"]["gps"]["received"] > 0 and (tmp_path / "truth.mat").exists(), world


def test_bridge_faults_on_virtual_buses():
    a = can.Bus(interface="virtual", channel="br-a-%d" % os.getpid())
    rx = can.Bus(interface="virtual", channel="br-a-%d" % os.getpid())
    tx = can.Bus(interface="virtual", channel="br-b-%d" % os.getpid())
    b_end = can.Bus(interface="virtual", channel="br-b-%d" % os.getpid())
    br = can_bridge.Bridge(rx, tx, drop=0.05, delay_ms=2, delay_p=0.05, reorder=0.05, seed=7)
    n = 2000
    try:
        for i in range(n):
            a.send(can.Message(arbitration_id=0x100 + i % 8, data=i.to_bytes(2, "big"), is_extended_id=False))
            br.step(0.0)
        t_end = time.monotonic() + 0.1
        while time.monotonic() < t_end:
            br.step(0.001)
        got = []
        while True:
            m = b_end.recv(0.0)
            if m is None:
                break
            got.append(int.from_bytes(m.data, "big"))
    finally:
        for bus in (a, rx, tx, b_end):
            bus.shutdown()
    c = br.n
    assert c["in"] == n and c["out"] == len(got) == n - c["dropped"], c
    assert 0.03 * n < c["dropped"] < 0.07 * n and c["delayed"] > 0.03 * n and c["reordered"] > 0.03 * n, c
    assert len(set(got)) == len(got)                              # none twice
    assert sum(1 for x, y in zip(got, got[1:]) if y < x) >= c["reordered"]     # out of order


def test_bad_hil_input_is_one_line(capsys):
    for args, what in ((["hil", "--bus-faults", "bogus=1"], "unknown fault"),
                       (["hil", "--bus-faults", "drop=2"], "out of range"),
                       (["hil", "--speed", "0"], "--speed"),
                       (["twin", "jsd", "--can-interface", "virtual"], "--world"),
                       (["twin", "jn", "--can-interface", "virtual"], "--vcp")):
        assert cli.main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], (args, err)


def test_a_stopped_unit_s_unsent_bytes_are_counted_lost_not_missing():
    """The JN twin's VCP on a real pty nobody reads: what the line could not take waits in the
    FIFO; at the stop ``drain`` sends what it can and counts the rest lost -- every byte the unit
    wrote is either on the line or counted (the HIL chain's byte accounting rests on it)."""
    from hil.rigs.host_ports import SerialUart
    from tools.serial_port import open_port
    master, slave = os.openpty()
    port = open_port(os.ttyname(slave), read_timeout_s=0, write_timeout_s=0)     # as `tgins twin jn` opens it
    try:
        u = SerialUart(port)
        block = bytes(range(256)) * 64                    # 16 KiB; 3 of them: more than a pty holds, less than the FIFO
        for _ in range(3):
            u.write(block)
        assert u.tx_bytes == 3 * len(block) and len(u.pending) > 0 and u.tx_lost == 0
        u.drain(0.05)                                     # the line still full: the rest is lost
        assert not u.pending and u.tx_lost > 0
        got = bytearray()
        os.set_blocking(master, False)
        while True:
            try:
                chunk = os.read(master, 65536)
            except BlockingIOError:
                break
            if not chunk:
                break
            got += chunk
        assert len(got) + u.tx_lost == u.tx_bytes
        assert bytes(got) == (block * 3)[:len(got)]       # what went out is the stream's head, intact
    finally:
        port.close()
        os.close(master)
        os.close(slave)
