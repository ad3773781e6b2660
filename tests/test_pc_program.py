"""The PC program (issue 14): record from a unit on a real (pty) serial port, parse captures in
bulk exactly as the byte-fed decoder does, .mat logs that scipy and GNU Octave read, replay with
seeking, the terminal and browser views, and one-line errors for bad input."""
import glob
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import scipy.io
from hypothesis import given, settings, strategies as st

from mcu_twin.link import serial_frames as sf
from tools import capture_parser, cli, matlog
from tools.recorder import Recorder

ROOT = os.path.join(os.path.dirname(__file__), "..")
RECORD_GET_INFO = b"$$;25;001;GET info about UNIT!;" + bytes((111,)) + b";\r\n"     # SPEC 6.1's example
PY = sys.executable


# ---------------------------------------------------------------- the bulk parser = the byte-fed decoder
def _capture(n, fields, seed):
    lay = sf.Layout(fields)
    enc = sf.DataEncoder(lay)
    rng = random.Random(seed)
    out = bytearray(sf.status_message(sf.STATUS_WAITING) + sf.info_message(fields) + sf.status_message(sf.STATUS_INIT))
    for k in range(n):
        out += enc.encode([k * 10] + [rng.uniform(-100, 100) for _ in range(lay.n_values - 1)])
        if k == n // 2:
            out += sf.status_message(sf.STATUS_EKF)
    return bytes(out)


BASE = _capture(300, sf.EXTENDED_FIELDS, 1) + _capture(60, sf.THESIS_FIELDS, 2) + _capture(40, sf.EXTENDED_FIELDS, 3)
PIECES = [b"##;", b"$$;", b"#", b"$", b"##;135;", b"##;81;", b"$$;512;", b"$$;25;001;", b"\r\n", b";",
          sf.status_message("x"), sf.info_message(sf.THESIS_FIELDS), sf.info_message(sf.EXTENDED_FIELDS)[:-3]]


def _state(r):
    return ([(lay.names, lay.types, bytes(b)) for lay, b in r.segments], r.n_records, r.texts, r.text_records,
            r.skipped, r.crc_errors, r.bad_info, r.decoder.text, r.decoder.data, r.decoder.bad, r.decoder.data_x)


damage_op = st.tuples(st.integers(0, 5), st.floats(0, 1), st.integers(1, 400), st.integers(0, 2 ** 32 - 1))


@settings(max_examples=150, deadline=None)
@given(st.lists(damage_op, max_size=60))
def test_bulk_parse_gives_exactly_the_byte_fed_result_on_damaged_captures(ops):
    """Bit flips, deletions, random junk, false headers, stray info/status messages, truncation:
    the bulk parser leaves the recorder as feeding the bytes one by one and closing it does --
    segments, texts and their places, every counter (the decoder's failed candidates included)."""
    c = bytearray(BASE)
    for op, where, size, seed in ops:
        if len(c) < 2:
            break
        rng = random.Random(seed)
        k = int(where * (len(c) - 1))
        if op == 0:
            c[k] ^= 1 << rng.randrange(8)
        elif op == 1:
            del c[k:k + size]
        elif op == 2:
            c[k:k] = bytes(rng.randrange(256) for _ in range(size))
        elif op == 3:
            c[k:k] = rng.choice(PIECES)
        elif op == 4:
            c[k:k] = c[rng.randrange(len(c)):][:size]             # a piece of the capture again
        else:
            del c[max(k, len(c) - size):]                         # truncated
    c = bytes(c)
    byte_fed = Recorder()
    byte_fed.feed(c)
    byte_fed.close()
    assert _state(capture_parser.parse(c)) == _state(byte_fed)


def test_bulk_parse_of_an_intact_capture_takes_every_message():
    r = capture_parser.parse(BASE)
    assert r.n_records == 400 and r.decoder.bad == 0 and r.crc_errors == 0 and len(r.segments) == 3
    assert [f[1] for _, f in r.texts if f[0] == "004"] == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF] * 3


# ---------------------------------------------------------------- a unit on a pty, tgins record on the other end
class Unit:
    """``python -m hil.rigs.serial_unit`` in its own process: the simulated unit on a pty."""

    def __init__(self, tmp, *args, duration=30, speed=10):
        self.tap = str(tmp / "sent.bin")
        self.p = subprocess.Popen([PY, "-m", "hil.rigs.serial_unit", "--duration", str(duration), "--speed", str(speed),
                                   "--init-s", "5", "--tap", self.tap, *args], cwd=ROOT, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        line = self.p.stdout.readline()
        assert line.startswith("PORT "), line + self.p.stderr.read()
        self.port = line.split()[1]

    def wait(self):
        out, err = self.p.communicate(timeout=120)
        assert self.p.returncode == 0, err
        return out

    def sent_records(self):
        """What the unit sent, decoded by the byte-fed recorder: time [ms] -> record."""
        r = Recorder()
        r.feed(open(self.tap, "rb").read())
        r.close()
        return {rec[0]: rec for rec in r.records}, r


def _record(tmp, port, *args, timeout=120):
    out = tmp / "rec"
    p = subprocess.run([PY, "-m", "tools.cli", "record", "--port", port, "--out", str(out), "--view", "plain", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    return p, out


def _log(out):
    logs = glob.glob(str(out / "log_*.mat"))
    assert len(logs) == 1, logs
    return logs[0]


def _records(arrays):
    names = list(arrays)
    return {int(t): tuple(arrays[n][i] for n in names) for i, t in enumerate(arrays["time[ms]"])}


def _same_values(log_arrays, sent, names):
    """Every record of the log equals the one the unit sent at that time (float32 fields as sent)."""
    for i, t in enumerate(log_arrays["time[ms]"]):
        s = sent[int(t)]
        for k, n in enumerate(names):
            a, b = log_arrays[n][i], s[k]
            assert a == b or (a != a and b != b), (n, t, a, b)


def test_record_from_the_twin_on_a_pty_and_parse_of_its_capture(tmp_path):
    unit = Unit(tmp_path, duration=30)
    p, out = _record(tmp_path, unit.port)
    unit.wait()
    assert p.returncode == 0, p.stderr
    assert "recording ended: the port" in p.stdout and "closed" in p.stdout       # the unit's end of stream
    arrays, meta = matlog.load_recording(_log(out))
    sent, byte_fed = unit.sent_records()
    t = arrays["time[ms]"]
    assert len(t) > 1500 and np.all(np.diff(t) == 10)                # every message, none lost, in order
    assert int(t[-1]) == max(sent)                                   # up to the last one the unit sent
    _same_values(arrays, sent, byte_fed.layout.names)
    assert meta["status"][-1][1] == sf.STATUS_EKF and meta["info"].startswith("002;TG-INS_v1.00;")
    m = scipy.io.loadmat(_log(out), squeeze_me=True)
    assert np.allclose(m["time_s"], t / 1000.0) and np.array_equal(m["time_ms"], t) and m["units"]["ACCx"] == "g"
    assert m["counters"]["bad_frames"] == 0 and np.all(np.atleast_1d(m["status_rx_s"]) >= 0)
    # the capture is what came in; tgins parse makes the same log of it
    rc = cli.main(["parse", str(out / "capture.bin"), "-o", str(tmp_path / "parsed.mat")])
    assert rc == 0
    parsed, pmeta = matlog.load_recording(str(tmp_path / "parsed.mat"))
    assert parsed.keys() == arrays.keys()
    assert all(np.array_equal(parsed[k], arrays[k], equal_nan=True) for k in arrays)
    assert pmeta["counters"] == meta["counters"]
    assert [x for _, x in pmeta["status"]] == [x for _, x in meta["status"]]   # (a file has no receipt times)


def test_record_a_unit_that_answers_late_sends_junk_and_disappears(tmp_path):
    """The unit ignores the first GET info requests (2.5 s), puts junk on the line every 2 s and
    vanishes at 40 s: the recorder asks again, keeps every intact message, and writes the log when
    the port goes."""
    unit = Unit(tmp_path, "--deaf-s", "2.5", "--junk-every-s", "2", "--stop-s", "40", duration=60, speed=5)
    p, out = _record(tmp_path, unit.port, "--answer-s", "1")
    said = unit.wait().split()
    assert p.returncode == 0, p.stderr
    assert "closed" in p.stdout
    host, ignored = int(said[said.index("HOST") + 1]), int(said[said.index("IGNORED") + 1])
    n = len(RECORD_GET_INFO)
    from tools.record import GET_STATUS                             # and GET status once after the info
    assert ignored >= 2 * n and host > ignored and (host - len(GET_STATUS)) % n == 0   # asked again until heard
    arrays, meta = matlog.load_recording(_log(out))
    sent, byte_fed = unit.sent_records()
    m = scipy.io.loadmat(_log(out), squeeze_me=True)
    assert m["counters"]["bad_frames"] > 5                          # the junk was seen and skipped
    t = arrays["time[ms]"]
    # it vanished: what was still on the line (<= 0.1 s) may be lost with it
    assert len(t) > 1500 and max(sent) - 100 <= int(t[-1]) <= max(sent) <= 40000
    # every message the unit sent after the first one recorded is in the log: none lost to the junk
    assert [k for k in sorted(sent) if t[0] <= k <= t[-1]] == [int(x) for x in t]
    _same_values(arrays, sent, byte_fed.layout.names)


def test_a_killed_recording_leaves_a_capture_that_parses(tmp_path):
    unit = Unit(tmp_path, duration=40)
    out = tmp_path / "rec"
    p = subprocess.Popen([PY, "-m", "tools.cli", "record", "--port", unit.port, "--out", str(out), "--view", "none"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    cap = out / "capture.bin"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and (not cap.exists() or cap.stat().st_size < 150_000):
        time.sleep(0.1)
    time.sleep(1.5)
    p.send_signal(signal.SIGKILL)
    p.wait()
    size_at_kill = cap.stat().st_size
    unit.wait()
    assert not glob.glob(str(out / "log_*.mat"))                    # killed: it wrote no log
    assert size_at_kill >= 150_000                                  # but what came in was on disk
    rc = cli.main(["parse", str(cap), "-o", str(tmp_path / "killed.mat")])
    assert rc == 0
    arrays, _ = matlog.load_recording(str(tmp_path / "killed.mat"))
    sent, byte_fed = unit.sent_records()
    t = arrays["time[ms]"]
    assert len(t) > 900 and np.all(np.diff(t) == 10)
    _same_values(arrays, sent, byte_fed.layout.names)


def test_no_answer_is_one_line_and_keeps_the_capture(tmp_path):
    """A port with no unit on it (a pty whose other end only sends line noise): GET info twice, then
    one line and exit status 1; what came in is in the capture."""
    import tty
    master, slave = os.openpty()
    tty.setraw(slave)
    name = os.ttyname(slave)
    out = tmp_path / "rec"
    try:
        p = subprocess.Popen([PY, "-m", "tools.cli", "record", "--port", name, "--out", str(out), "--view", "none",
                              "--tries", "2", "--answer-s", "0.7"], cwd=ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        asked = os.read(master, len(RECORD_GET_INFO))            # the first request: the port is open
        os.write(master, b"\x00\xff noise ##;12; $$;")
        p.stdout.read()
        p.stderr_text = p.stderr.read()
        p.wait(30)
        asked += os.read(master, 4096)
    finally:
        os.close(master)
        os.close(slave)
    assert p.returncode == 1
    err = p.stderr_text.strip().splitlines()
    assert len(err) == 1 and "no info message" in err[0] and "after 2 GET info requests" in err[0], err
    assert asked == RECORD_GET_INFO * 2
    assert (out / "capture.bin").read_bytes() == b"\x00\xff noise ##;12; $$;"


def test_record_serves_the_browser_view(tmp_path):
    """``--web`` on a recording: the page and its state from 127.0.0.1 while the unit streams."""
    import urllib.request
    unit = Unit(tmp_path, duration=25)
    out = tmp_path / "rec"
    p = subprocess.Popen([PY, "-m", "tools.cli", "record", "--port", unit.port, "--out", str(out), "--view", "plain",
                          "--web", "--web-port", "0"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    assert line.startswith("live view in the browser: http://127.0.0.1:"), line + p.stderr.read()
    url = line.split()[-1]
    page = urllib.request.urlopen(url, timeout=5).read().decode()
    assert "<canvas id=\"horizon\"" in page
    got = None
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        s = json.loads(urllib.request.urlopen(url + "state.json", timeout=5).read())
        if s["counters"].get("data_messages", 0) > 200 and s["track"]:
            got = s
            break
        time.sleep(0.3)
    p.communicate(timeout=60)
    unit.wait()
    assert got is not None and got["mode"] == "record" and got["info"].startswith("002;TG-INS_v1.00;")
    names = [f["name"] for f in got["fields"]]
    assert names[:4] == ["time", "ACCx", "ACCy", "ACCz"] and "YAW" in names and len(got["track"][0]) == 3


# ---------------------------------------------------------------- the log in scipy and in GNU Octave
@pytest.fixture(scope="module")
def demo_log(tmp_path_factory):
    from tools import demo
    from hil.world import scenarios
    out = tmp_path_factory.mktemp("demo")
    rep = demo.run(scenarios.get("drive"), 130.0, 3, str(out), progress=False, plot=False)
    return out, rep


def test_the_demo_writes_its_log_through_the_recorder_and_parse_agrees(demo_log, tmp_path):
    out, rep = demo_log
    log = str(out / rep["log"])
    arrays, meta = matlog.load_recording(log)
    assert [s for _, s in meta["status"]] == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF]
    m = scipy.io.loadmat(log, squeeze_me=True)
    assert m["status_rx_s"][0] < 0.01 and 0 < m["status_rx_s"][1] < 1.0    # power-up; the JSD's first CAN data
    assert abs(m["status_rx_s"][2] - m["status_rx_s"][1] - 60.0) < 0.02       # the 60 s alignment
    # data messages come after the EKF start: the unit times from the first one's, less the receipt gaps
    assert np.allclose(m["status_time_s"], m["status_rx_s"] - m["status_rx_s"][2] + arrays["time[ms]"][0] / 1000 - 0.01,
                       atol=0.011)
    assert m["recording_start"] == "2015-05-20T10:00:00"
    assert cli.main(["parse", str(out / "capture.bin"), "-o", str(tmp_path / "p.mat")]) == 0
    parsed, pmeta = matlog.load_recording(str(tmp_path / "p.mat"))
    assert all(np.array_equal(parsed[k], arrays[k], equal_nan=True) for k in arrays)
    # a file has no receipt times: statuses before the first data message have no unit time there
    assert [s for _, s in pmeta["status"]] == [s for _, s in meta["status"]]
    assert all(t is None for t, _ in pmeta["status"])


@pytest.mark.skipif(shutil.which("octave-cli") is None, reason="GNU Octave not installed (apt-get install octave)")
def test_gnu_octave_reads_the_log(demo_log):
    out, rep = demo_log
    log = str(out / rep["log"])
    m = scipy.io.loadmat(log, squeeze_me=True)
    script = ("s = load('%s'); printf('%%d %%.10f %%.6f %%s %%s %%s %%d\\n', numel(s.LAT), s.LAT(end), s.time_s(end), "
              "s.units.ACCx, class(s.time), strrep(s.status_text{end}, ' ', '_'), s.counters.data_messages);" % log)
    p = subprocess.run(["octave-cli", "--no-gui", "--quiet", "--eval", script], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    n, lat, t, unit, cls, status, count = p.stdout.split()
    assert int(n) == len(m["LAT"]) == int(count) and abs(float(lat) - m["LAT"][-1]) < 1e-9
    assert abs(float(t) - m["time_s"][-1]) < 1e-6 and unit == "g" and cls == "int64" and status == "EKF_start"


# ---------------------------------------------------------------- replay
def test_replay_plays_seeks_and_pauses(tmp_path):
    """A log with a status message in its middle (at 1.5 s of 3 s): playing, pausing and seeking
    show the record at the position, the status log up to it, the track rebuilt on a seek."""
    from tools import replay
    rec = capture_parser.parse(_capture(300, sf.EXTENDED_FIELDS, 5))
    matlog.save_recording(str(tmp_path / "log.mat"), rec)
    p = replay.Player(str(tmp_path / "log.mat"), speed=0.5, start_s=0.5)
    assert p.state.t_unit == 0.5 and [s for _, s in p.state.status] == [sf.STATUS_WAITING, sf.STATUS_INIT]
    p.step(1.0)                                          # 1 s of wall time at 0.5x
    assert abs(p.state.t_unit - 1.0) < 1e-9
    p.handle("space")
    p.step(1.0)
    assert p.state.paused and abs(p.state.t_unit - 1.0) < 1e-9
    p.seek(1.0)                                          # past the status message: it shows
    p.step(0.0)
    assert abs(p.state.t_unit - 2.0) < 1e-9 and [s for _, s in p.state.status][-1] == sf.STATUS_EKF
    n_track, epoch = len(p.state.track), p.state.track_epoch
    p.handle("left")                                     # -10 s: to the log's start, the status goes again
    p.step(0.0)
    assert p.state.t_unit == 0.0 and [s for _, s in p.state.status] == [sf.STATUS_WAITING, sf.STATUS_INIT]
    assert p.state.track_epoch > epoch and len(p.state.track) < n_track
    p.handle("right")
    p.step(0.0)
    assert p.state.t_unit == 2.99                        # the end (10 s on is past it)
    arrays, _ = matlog.load_recording(str(tmp_path / "log.mat"))
    assert p.state.value("LAT[") == arrays["LAT[deg]"][-1] and p.state.value("YAW[") == arrays["YAW[deg]"][-1]
    p.seek(-3.0)
    p.handle("space")
    p.state.speed = 100.0
    assert p.run() == 300                                # played to the end


def test_replay_of_the_demo_shows_the_unit_times_of_its_statuses(demo_log):
    from tools import replay
    out, rep = demo_log
    p = replay.Player(str(out / rep["log"]), speed=10.0, start_s=5.0)
    assert abs(p.state.t_unit - (p.t[0] + 5.0)) < 0.011
    st = p.state.status
    assert [s for _, s in st] == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF]
    assert st[0][0] < 0.01 and 0 < st[1][0] < 1 and abs(st[2][0] - st[1][0] - 60.0) < 0.02


def test_replay_command_line(demo_log):
    out, rep = demo_log
    p = subprocess.run([PY, "-m", "tools.cli", "replay", str(out / rep["log"]), "--speed", "50", "--start", "60",
                        "--view", "plain"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "status" in p.stdout and sf.STATUS_EKF in p.stdout
    n = len(matlog.load_recording(str(out / rep["log"]))[0]["time[ms]"])
    assert p.stdout.strip().splitlines()[-1].startswith(f"replayed {out / rep['log']}: up to record {n} of {n}")


def test_replay_keys_on_a_real_terminal(demo_log):
    """The dashboard on a pty: space pauses (PAUSED shown), right seeks 10 s, q quits."""
    import pty
    out, rep = demo_log
    pid, fd = pty.fork()
    if pid == 0:
        os.chdir(ROOT)
        os.execv(PY, [PY, "-m", "tools.cli", "replay", str(out / rep["log"]), "--speed", "1", "--start", "10"])
    buf = bytearray()

    def read_for(s):
        t0 = time.monotonic()
        while time.monotonic() - t0 < s:
            try:
                buf.extend(os.read(fd, 65536))
            except OSError:
                break

    import select

    def pump(s):
        t0 = time.monotonic()
        while time.monotonic() - t0 < s:
            if select.select([fd], [], [], 0.05)[0]:
                try:
                    buf.extend(os.read(fd, 65536))
                except OSError:
                    return

    pump(4.0)
    assert b"playing x1" in buf and b"ACCx" in buf
    os.write(fd, b" ")
    pump(1.0)
    os.write(fd, b"\x1b[C")                                  # right arrow: +10 s
    pump(1.0)
    frame = bytes(buf).split(b"\x1b[H\x1b[2J")[-1].decode(errors="replace")
    assert "PAUSED" in frame
    pos = float(frame.split("replay PAUSED x1")[1].split("/")[0])
    assert 19.5 < pos < 25.0, frame
    os.write(fd, b"q")
    pump(2.0)
    _, status = os.waitpid(pid, 0)
    os.close(fd)
    assert os.waitstatus_to_exitcode(status) == 0


# ---------------------------------------------------------------- bad input: one line, non-zero
def _one_line_error(args, capsys, code=2):
    assert cli.main(args) == code
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tgins: error: "), out
    return lines[0]


def test_bad_input(tmp_path, capsys):
    assert "could not open port /dev/nonexistent-tty" in _one_line_error(
        ["record", "--port", "/dev/nonexistent-tty", "--out", str(tmp_path)], capsys)
    junk = tmp_path / "junk.bin"
    junk.write_bytes(bytes(random.Random(1).randrange(256) for _ in range(100_000)))
    assert "not a capture" in _one_line_error(["parse", str(junk), "-o", str(tmp_path / "x.mat")], capsys)
    assert "no such file" in _one_line_error(["parse", str(tmp_path / "none.bin"), "-o", str(tmp_path / "x.mat")], capsys)
    bad = tmp_path / "bad.mat"
    bad.write_bytes(b"MATLAB 5.0 MAT-file" + bytes(200))
    assert "not a readable .mat" in _one_line_error(["replay", str(bad)], capsys)
    other = tmp_path / "other.mat"
    scipy.io.savemat(str(other), {"x": 1})
    assert "not a TG-INS log" in _one_line_error(["replay", str(other)], capsys)
    _one_line_error(["replay", str(other), "--speed", "0"], capsys)


def test_a_busy_port_is_told(tmp_path, capsys):
    import serial
    master, slave = os.openpty()
    name = os.ttyname(slave)
    holder = serial.Serial(name, exclusive=True)
    try:
        assert "busy" in _one_line_error(["record", "--port", name, "--out", str(tmp_path)], capsys)
    finally:
        holder.close()
        os.close(master)
        os.close(slave)


def test_ports_lists(capsys):
    assert cli.main(["ports"]) == 0
    assert capsys.readouterr().out.strip()


# ---------------------------------------------------------------- the browser view in headless Chromium
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
PLAYWRIGHT = os.path.join(ROOT, "node_modules", "playwright-core")


@pytest.mark.skipif(not (os.path.exists(CHROMIUM) and os.path.isdir(PLAYWRIGHT) and shutil.which("node")),
                    reason="needs Debian's chromium and npm's playwright-core (.ci/run installs both)")
def test_browser_view_screenshot(demo_log, tmp_path):
    """The page in headless Chromium, on a replay paused 40 s into the demo: it shows the log's
    values, the status log, a horizon (sky over ground) and the track; the screenshot is kept."""
    import matplotlib.image
    from tools import replay
    from tools.live.web import WebView
    out, rep = demo_log
    p = replay.Player(str(out / rep["log"]), speed=1.0, start_s=40.0)
    p.pause(True)
    web = WebView(p.state, port=0)
    try:
        shot = tmp_path / "web_view.png"
        r = subprocess.run(["node", os.path.join(ROOT, "tests", "web_screenshot.mjs"), web.url, str(shot)],
                           capture_output=True, text=True, timeout=120, cwd=ROOT)
    finally:
        web.close()
    assert r.returncode == 0, r.stderr
    shown = json.loads(r.stdout.strip().splitlines()[-1])
    arrays, _ = matlog.load_recording(str(out / rep["log"]))
    i = p.shown
    assert shown["values"]["LAT"] == "%.8f" % arrays["LAT[deg]"][i] and shown["values"]["LON"] == "%.8f" % arrays["LON[deg]"][i]
    assert shown["values"]["YAW"] == "%.4f" % arrays["YAW[deg]"][i]
    assert "PAUSED" in shown["time"] and any(sf.STATUS_EKF in s for s in shown["status"])
    assert shown["track_points"] == len(p.state.track) > 100
    img = (matplotlib.image.imread(str(shot))[:, :, :3] * 255).round().astype(int)

    def share(box, rgb, tol=12):
        x, y, w, h = (int(round(v)) for v in box)
        reg = img[y:y + h, x:x + w]
        return float(np.mean(np.all(np.abs(reg - np.array(rgb)) <= tol, axis=2)))
    x, y, w, h = shown["horizon"]
    sky, ground = share((x, y, w, h / 2), (61, 143, 214)), share((x, y + h / 2, w, h / 2), (138, 90, 43))
    assert sky > 0.5 and ground > 0.5, (sky, ground)         # level car: sky above, ground below
    assert share(shown["track"], (255, 210, 63), tol=40) > 0.0005     # the track drawn
    os.makedirs(os.path.join(ROOT, "out"), exist_ok=True)
    shutil.copy(shot, os.path.join(ROOT, "out", "web_view.png"))     # for a look (not committed)


def test_an_sd_card_style_capture_of_the_rs232_bytes_parses(demo_log, tmp_path):
    """The thesis logged the RS-232 bytes to an SD card: the UART's capture (thesis layout, float32
    positions) parses to the same messages as the USB port's, at float32 precision."""
    out, rep = demo_log
    assert cli.main(["parse", str(out / "uart_capture.bin"), "-o", str(tmp_path / "uart.mat")]) == 0
    uart, meta = matlog.load_recording(str(tmp_path / "uart.mat"))
    vcp, _ = matlog.load_recording(str(out / rep["log"]))
    assert list(uart) == [n for n, _ in sf.THESIS_FIELDS]
    assert np.array_equal(uart["time[ms]"], vcp["time[ms]"])
    assert np.array_equal(uart["LAT[deg]"], vcp["LAT[deg]"].astype(np.float32).astype(float))
    assert np.array_equal(uart["YAW[deg]"], vcp["YAW[deg]"])
    assert [s for _, s in meta["status"]] == [sf.STATUS_WAITING, sf.STATUS_INIT, sf.STATUS_EKF]


def test_ctrl_c_ends_a_recording_with_its_log(tmp_path):
    unit = Unit(tmp_path, duration=600, speed=5)     # longer than the test: the recording must end by the stop asked for, not the unit's end
    out = tmp_path / "rec"
    # Ctrl-C as in a terminal: SIGINT at its default in the child even when this test runs where it is
    # ignored (a job started with '&' by a non-interactive shell ignores it, and passes that on)
    p = subprocess.Popen([PY, "-m", "tools.cli", "record", "--port", unit.port, "--out", str(out), "--view", "plain"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    cap = out / "capture.bin"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and (not cap.exists() or cap.stat().st_size < 100_000):
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=30)
    unit.p.kill()
    unit.p.communicate()
    assert p.returncode == 0, stderr
    ended = [ln for ln in stdout.splitlines() if ln.startswith("recording ended")]
    assert ended == ["recording ended: stopped (Ctrl-C)"], (ended, stderr[-500:])
    arrays, _ = matlog.load_recording(_log(out))
    assert len(arrays["time[ms]"]) > 500 and np.all(np.diff(arrays["time[ms]"]) == 10)


def test_q_on_the_dashboard_stops_a_recording(tmp_path):
    import pty
    import select
    unit = Unit(tmp_path, duration=600, speed=5)     # longer than the test: the recording must end by the stop asked for, not the unit's end
    out = tmp_path / "rec"
    pid, fd = pty.fork()
    if pid == 0:
        os.chdir(ROOT)
        os.execv(PY, [PY, "-m", "tools.cli", "record", "--port", unit.port, "--out", str(out)])
    buf = bytearray()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 30 and b"YAW" not in buf:
        if select.select([fd], [], [], 0.1)[0]:
            buf.extend(os.read(fd, 65536))
    assert b"[q] stop the recording" in buf and b"YAW" in buf
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:                       # 2 s of data (10 s of the unit's)
        if select.select([fd], [], [], 0.1)[0]:
            buf.extend(os.read(fd, 65536))
    os.write(fd, b"q")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 20:
        try:
            if select.select([fd], [], [], 0.1)[0]:
                buf.extend(os.read(fd, 65536))
        except OSError:
            break
    _, status = os.waitpid(pid, 0)
    os.close(fd)
    unit.p.kill()
    unit.p.communicate()
    assert os.waitstatus_to_exitcode(status) == 0
    assert b"recording ended: stopped (q)" in buf
    assert len(matlog.load_recording(_log(out))[0]["time[ms]"]) > 100


def test_a_closed_capture_is_not_flushed_again(tmp_path):
    """The session's last view tick comes after the capture closed (``Session.finish``): once a
    second had passed since the last flush it flushed a closed file (a Ctrl-C at the wrong moment
    ended ``tgins record`` with an error instead of its log)."""
    from tools.recorder import CaptureFile
    c = CaptureFile(str(tmp_path / "c.bin"), flush_s=0.0)
    c.write(b"abc")
    c.close()
    c.tick()                                    # raised ValueError: flush of closed file
    assert (tmp_path / "c.bin").read_bytes() == b"abc"
