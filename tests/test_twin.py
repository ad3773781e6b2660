"""``tgins twin jn`` (issue 18, first part; closes issue 15's ``twin jn --mavlink``): the navigation
unit as its own process on real ports, across processes -- a recorded JSD CAN stream played onto a
python-can ``udp_multicast`` bus by a second process, the twin reading it in wall-clock time (2x),
its VCP on a pty this test reads (2x: the player, the twin, the ground station and this test on two cores), its MAVLink to a pymavlink ground station in a third process.
``udp_multicast`` crosses processes inside a private network namespace (``unshare -n``, loopback
with multicast and a 239/8 route), which also keeps the traffic off any real network."""
import json
import os
import subprocess
import sys
import time
import tty

import numpy as np
import pytest

from tools import cli, hil_chain, recorder

ROOT = os.path.join(os.path.dirname(__file__), "..")
PY = sys.executable
GROUP = "239.74.163.2"
SPEED = 2.0
NETNS = hil_chain.NETNS
_netns_ok = hil_chain.netns_ok


@pytest.fixture(scope="module")
def can_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("twin_src")
    assert cli.main(["simulate", "--scenario", "drive", "--duration", "75", "--can-log", str(out / "can.csv"),
                     "--out", str(out), "--quiet"]) == 0
    return out


def test_twin_jn_across_processes_with_mavlink(can_log, tmp_path, cpu_for_processes):
    if not _netns_ok():
        pytest.skip("no private network namespace here (unshare -n needs CAP_SYS_ADMIN): udp_multicast cannot "
                    "cross processes on this machine's loopback without it")
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    vcp = os.ttyname(slave)
    port = 24550 + os.getpid() % 1000
    rx = tmp_path / "rx.jsonl"
    twin = [PY, "-m", "tools.cli", "twin", "jn", "--can-interface", "udp_multicast", "--can-channel", GROUP,
            "--vcp", vcp, "--speed", str(SPEED), "--duration", "84", "--mavlink", f"udpout:127.0.0.1:{port}"]
    player = [PY, "-m", "hil.rigs.can_replay", str(can_log / "can.csv"), "--interface", "udp_multicast",
              "--channel", GROUP, "--speed", str(SPEED), "--start-delay", "2.0"]
    gcs = [PY, os.path.join(ROOT, "tests", "mavlink_receiver.py"), str(port), str(rx), "4.0"]
    q = lambda c: " ".join("'%s'" % x for x in c)                                      # noqa: E731
    script = (f"{NETNS} && {q(gcs)} > {tmp_path}/gcs.txt 2>&1 & {q(twin)} > {tmp_path}/twin.txt 2>&1 & "
              f"sleep 1 && {q(player)} > {tmp_path}/player.txt 2>&1; wait")
    p = subprocess.Popen(["unshare", "-n", "sh", "-c", script], cwd=ROOT)
    got = bytearray()
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < 120:
        try:
            got += os.read(master, 65536)
        except BlockingIOError:
            time.sleep(0.02)
    if p.poll() is None:
        p.kill()
    (tmp_path / "vcp.bin").write_bytes(bytes(got))
    logs = {n: (tmp_path / f"{n}.txt").read_text() for n in ("twin", "player", "gcs")}
    assert p.returncode == 0 and "sent" in logs["player"], logs
    assert "twin jn stopped" in logs["twin"] and "0 CAN frames" not in logs["twin"], logs
    rec = recorder.Recorder()
    rec.feed(bytes(got), 0.0)
    texts = [" ".join(f) for _, f in rec.texts]
    assert any("EKF start" in t for t in texts) and rec.layout is not None, texts
    arrays = rec.arrays()
    lat, lon = arrays["LAT[deg]"], arrays["LON[deg]"]
    assert len(lat) > 1200, (len(lat), rec.counters(), texts[-5:], logs["twin"][-300:])
    # the twin's last position on the world's true track (the car drove off at 60 s; the twin's
    # clock is its own, so the nearest point of the track, not the same instant)
    import scipy.io
    tr = scipy.io.loadmat(str(can_log / "truth.mat"), squeeze_me=True)
    dn = (lat[-1] - tr["lat_deg"]) * 111_320.0
    de = (lon[-1] - tr["lon_deg"]) * 111_320.0 * np.cos(np.radians(lat[-1]))
    moved = np.hypot((lat[-1] - lat[0]) * 111_320.0, (lon[-1] - lon[0]) * 71_500.0)
    assert np.hypot(dn, de).min() < 5.0 and moved > 30.0, (np.hypot(dn, de).min(), moved)
    msgs = [json.loads(x) for x in rx.read_text().splitlines()]
    kinds = {m["mavpackettype"] for m in msgs}
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "ATTITUDE", "STATUSTEXT"} <= kinds, kinds
    gpi = [m for m in msgs if m["mavpackettype"] == "GLOBAL_POSITION_INT"]
    assert abs(gpi[-1]["lat"] / 1e7 - lat[-1]) < 1e-4, (gpi[-1], lat[-1])
    os.close(master)
    os.close(slave)


def test_twin_jn_bad_ports_are_told_in_one_line(tmp_path, capsys):
    for args, what in ((["--can-interface", "nosuchbus", "--vcp", "/dev/null"], "cannot open CAN interface"),
                       (["--can-interface", "virtual", "--can-channel", "x", "--vcp", str(tmp_path / "nope")],
                        "nope"),
                       (["--can-interface", "virtual", "--vcp", "/dev/null", "--speed", "0"], "--speed")):
        assert cli.main(["twin", "jn", *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
