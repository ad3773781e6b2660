"""The world is deterministic; tgins simulate writes what it promises and rejects bad input in one line."""
import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.io

from tools import cli, simulate
from hil.world import scenarios

SHARED = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "real", "gpsd")


def _digest(d):
    h = hashlib.sha256()
    for f in sorted(os.listdir(d)):
        if f.endswith((".bin", ".idx")):
            h.update(f.encode())
            h.update(open(os.path.join(d, f), "rb").read())
    return h.hexdigest()


def test_same_seed_same_bytes_different_seed_different(tmp_path):
    a, b, c = (tmp_path / x for x in "abc")
    simulate.run(scenarios.get("drive"), 6.0, 11, str(a), progress=False)
    simulate.run(scenarios.get("drive"), 6.0, 11, str(b), progress=False)
    simulate.run(scenarios.get("drive"), 6.0, 12, str(c), progress=False)
    assert _digest(a / "streams") == _digest(b / "streams")
    assert _digest(a / "streams") != _digest(c / "streams")


def test_simulate_cli_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    rc = cli.main(["simulate", "--scenario", "drive", "--duration", "12", "--seed", "3", "--out", str(out), "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "real time" in text and "gyro_x" in text
    m = scipy.io.loadmat(str(out / "truth.mat"))
    for k in ("t", "lat_deg", "lon_deg", "alt_m", "vel_ned_mps", "roll_deg", "pitch_deg", "yaw_deg",
              "dtheta_b_rad", "dvel_b_mps", "scenario", "seed"):
        assert k in m, k
    assert m["t"].shape == (1201, 1) and m["vel_ned_mps"].shape == (1201, 3)
    assert np.allclose(np.diff(m["t"][:, 0]), 0.01)
    meta = json.loads(str(m["scenario"][0]))
    assert meta["name"] == "drive" and meta["gyro"]["arw_deg_sqrt_h"] == 0.0648
    info = json.load(open(out / "streams" / "streams.json"))
    assert set(info) >= {"gyro_x", "gyro_y", "gyro_z", "adc_x", "adc_y", "adc_z", "mag", "gps"}
    summary = json.load(open(out / "summary.json"))
    assert summary["realtime_factor"] > 1


@pytest.mark.parametrize("scenario", ["static", "tumble", "thermal", "outage", "faults"])
def test_every_scenario_runs(tmp_path, scenario):
    s = simulate.run(scenarios.get(scenario), 3.0, 1, str(tmp_path), progress=False)
    assert s["streams"]["gyro_x"]["bursts"] > 2900


def test_tumble_visits_many_orientations():
    sc = scenarios.get("tumble")
    tr = sc.trajectory()
    ups = set()
    for ch in tr.chunks(tr.duration, chunk_s=50.0):
        g_b = -ch.f_b / np.linalg.norm(ch.f_b, axis=1)[:, None]
        ups |= {tuple(np.round(v, 1)) for v in g_b[::5000]}
    assert len(ups) >= 24 and sc.default_duration_s > 1000


def test_set_override_changes_parameters(tmp_path):
    out = tmp_path / "o"
    rc = cli.main(["simulate", "--duration", "2", "--out", str(out), "--quiet", "--set", "gps.remembered_baud=115200",
                   "--set", "faults.gyro_checksum_error_rate=0.5"])
    assert rc == 0
    s = json.load(open(out / "summary.json"))
    assert s["gyro_bad_frames"][0] > 500


@pytest.mark.parametrize("args,msg", [
    (["--scenario", "moon"], "unknown scenario"),
    (["--duration", "-5"], "bad --duration"),
    (["--duration", "nan"], "bad --duration"),
    (["--set", "gps.nosuch=3"], "unknown parameter"),
    (["--set", "noequals"], "KEY=VALUE"),
    (["--set", "gps.sigma_h_fast_m=\"abc\""], "needs a number"),
])
def test_bad_input_one_line_error(tmp_path, args, msg):
    r = subprocess.run([sys.executable, "-m", "tools.cli", "simulate", "--out", str(tmp_path / "x")] + args,
                       capture_output=True, text=True, cwd=os.path.join(os.path.dirname(__file__), ".."))
    assert r.returncode == 2
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_unwritable_out_dir(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "file").write_text("x")
    r = subprocess.run([sys.executable, "-m", "tools.cli", "simulate", "--duration", "1", "--out", str(ro / "file" / "sub")],
                       capture_output=True, text=True, cwd=os.path.join(os.path.dirname(__file__), ".."))
    assert r.returncode == 2 and "cannot write" in r.stderr and "Traceback" not in r.stderr


def test_nmea_checksum_on_real_receiver_captures():
    """The NMEA checksum rule (mcu_twin.drivers.nmea) agrees with real u-blox output and with pynmea2."""
    import pynmea2
    from mcu_twin.drivers import nmea
    checked = 0
    for name in ("neo-m8n.log", "ublox-lea-5h.log", "nmea-fuzzy-cases.log"):
        for raw in open(os.path.join(SHARED, name), "rb").read().split(b"\n"):
            line = raw.strip()
            if not line.startswith(b"$") or b"*" not in line or len(line) < line.index(b"*") + 3:
                continue
            star = line.index(b"*")
            try:
                given = int(line[star + 1:star + 3], 16)
            except ValueError:
                continue
            ours = nmea.nmea_checksum(line, 1, star) == given
            try:
                pynmea2.parse(line.decode(errors="replace"), check=True)
                theirs = True
            except pynmea2.ChecksumError:
                theirs = False
            except pynmea2.ParseError:
                continue
            assert ours == theirs, line
            if name != "nmea-fuzzy-cases.log":
                assert ours, line          # a real receiver's sentences all check
            checked += 1
    assert checked > 300


def test_world_run_resumes_where_it_stopped(tmp_path):
    """Running 0..3 s then 3..7 s gives the same bytes as running 0..7 s at once."""
    from hil.world.world import World
    got = {}
    for name, stops in (("once", [7.0]), ("twice", [3.0, 7.0])):
        w = World(scenarios.get("drive"), 9, gyro_mode="deliver")
        rx = []
        for line in w.gyro_lines + [w.mag_tx, w.gps_tx]:
            line.connect(lambda t, d, rx=rx: rx.append((t, d)))
        for s in stops:
            w.run(s)
        got[name] = (rx, w.chunk.lat[-1])
    assert got["once"] == got["twice"]
    with pytest.raises(ValueError):
        World(scenarios.get("drive"), 9).traj.cursor().advance_to(0)


def test_the_command_line_answers_bad_input_before_importing_scipy():
    """The argument checks need none of the numerics: scipy (~0.8 s to import) is not loaded for them."""
    code = ("import sys\nfrom tools import cli\nrc = cli.main(['demo', '--duration', '0', '--out', 'x'])\n"
            "print(rc, 'scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=os.path.join(os.path.dirname(__file__), ".."))
    assert out.stdout.split() == ["2", "False"], out.stdout + out.stderr


# ---------------------------------------------------------------- issue 11: bad input, one line
def _settable_numbers(obj, prefix=""):
    import dataclasses
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        key = prefix + f.name
        if dataclasses.is_dataclass(v):
            yield from _settable_numbers(v, key + ".")
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and key not in scenarios.NOT_SETTABLE:
            yield key


def test_every_settable_number_has_its_limits():
    keys = set(_settable_numbers(scenarios.get("drive")))
    assert keys and keys <= set(scenarios.LIMITS), keys - set(scenarios.LIMITS)
    assert "gps.rate_hz" not in keys                      # a knob nothing read: removed


@pytest.mark.parametrize("args", [
    ["demo", "--duration", "abc"], ["demo", "--seed", "x"], ["simulate"], ["demo", "--duration", "1e-4"],
    ["demo", "--set", "gps.latency_s=-1"], ["demo", "--set", "gps.outages=5"], ["simulate", "--set", "gps.tc_fast_s=0"],
    ["simulate", "--set", "faults.dead_adc=7"], ["simulate", "--set", "gps.rate_hz=5"], ["demo", "--set", "gyro.sem=1"],
    ["demo", "--set", "gps.start_utc=[2015,13,1,0,0,0]"], ["demo", "--set", "mag.disturbances=[[1,2]]"], ["nonsense"]])
def test_bad_input_is_one_line_and_exit_2(args, tmp_path, capsys):
    if args[0] == "simulate" and len(args) > 1:
        args = args + ["--out", str(tmp_path)]
    assert cli.main(args + ["--quiet"]) == 2
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tgins: error: ") and not out.out, out


def test_a_failure_in_the_jsd_process_is_one_line_with_the_traceback_in_a_log(tmp_path):
    """The JSD side raises in the forked process: one line on stderr, exit 1, both tracebacks in
    tgins-error.log in the output directory."""
    code = ("import sys\nfrom mcu_twin.units import jsd\n"
            "def boom(self, now_us):\n    raise ZeroDivisionError('injected')\n"
            "jsd.Jsd._on_tick = boom\nfrom tools import cli\n"
            "sys.exit(cli.main(['demo', '--duration', '5', '--quiet', '--no-plots', '--out', %r]))\n" % str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=os.path.join(os.path.dirname(__file__), ".."))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    assert "ZeroDivisionError: injected" in lines[0] and "tgins-error.log" in lines[0]
    log = open(tmp_path / "tgins-error.log").read()
    assert "in the process it came from" in log and "in boom" in log and "ZeroDivisionError: injected" in log
