"""``tgins allan`` (issue 16, part): the overlapping Allan deviation equal to allantools', the
noise terms recovered from simulated sensors, the unit's CAN output analysed end to end, bad
data told in one line."""
import csv
import json
import math
import os

import allantools
import numpy as np
import pytest

from estimator import allan as av
from hil.world import scenarios, sensors
from mcu_twin.dsp import sem
from tools import cli


def _gyro_record(hours=6.0, seed=3, B_scale=1.0):
    p = sensors.GyroParams()
    N0, B0 = p.arw_deg_sqrt_h / 60.0, B_scale * p.bias_instability_deg_h / 3600.0
    proc = sensors.ErrorProcess(sensors.rng_for(seed, "allan-gyro"), 0.01, N=N0, B=B0)
    n = int(hours * 360000)
    return np.concatenate([proc.sample(360000) for _ in range(n // 360000)]), N0, p.bias_instability_deg_h / 3600.0


def test_the_overlapping_deviation_is_allantools_and_the_terms_come_back():
    y, N0, B0 = _gyro_record()
    tau, s, e = av.adev(y, 100.0)
    t2, s2, _, _ = allantools.oadev(y, rate=100.0, data_type="freq", taus=tau)[:4]
    assert np.array_equal(tau, t2) and np.max(np.abs(s / s2 - 1)) < 1e-9          # the same estimator
    assert tau[-1] <= len(y) / 100.0 / 9.0 and np.allclose(e, 1 / np.sqrt(2 * (len(y) / (tau * 100) - 1)))
    r = av.analyse(y, 100.0, "deg/s")
    assert abs(r["N"] / N0 - 1) < 0.10 and abs(r["B"] / B0 - 1) < 0.10, (r["N"] / N0, r["B"] / B0)
    assert abs(r["arw_deg_sqrt_h"] - r["N"] * 60) < 1e-12 and abs(r["bias_instability_deg_h"] - r["B"] * 3600) < 1e-9
    pa = sensors.AccelParams()
    N0, B0 = pa.vrw_mps_sqrt_h / 60.0 / sensors.G0, pa.bias_instability_g
    proc = sensors.ErrorProcess(sensors.rng_for(4, "allan-acc"), 0.01, N=N0, B=B0)
    r = av.analyse(proc.sample(2160000), 100.0, "g")
    assert abs(r["N"] / N0 - 1) < 0.10 and abs(r["B"] / B0 - 1) < 0.10, (r["N"] / N0, r["B"] / B0)
    assert abs(r["vrw_mps_sqrt_h"] - pa.vrw_mps_sqrt_h) / pa.vrw_mps_sqrt_h < 0.10


def test_each_term_is_read_where_its_slope_is():
    """A made-up curve of all five terms comes back term by term (the joint fit)."""
    tau = 2.0 ** np.arange(-6, 14)
    p = {"Q": 1e-4, "N": 2e-3, "B": 3e-4, "K": 1e-5, "R": 2e-8}
    s, _ = av.model(tau, p)
    got = av.noise_parameters(tau, s, np.full(len(tau), 0.05))
    assert all(abs(got[k] / p[k] - 1) < 1e-6 for k in p), got


def test_a_wrong_bias_instability_is_seen():
    y, _, B0 = _gyro_record(hours=3.0, seed=5, B_scale=2.0)
    assert abs(av.analyse(y, 100.0, "deg/s")["B"] / B0 - 1) > 0.5


@pytest.fixture(scope="module")
def static_can_log(tmp_path_factory):
    """The measurement unit at rest, warm (no warm-up transient), 400 s of its CAN output; the
    temperature channel without its reading noise: the correction carries each reading on at its
    rate over ~10 s (docs/jsd.md), and a noisy rate makes 10 s ramps of up to ~3e-5 g on y that the
    fit takes partly from the white term (its N 15 % low on y with the noise, within 2 % without)."""
    out = tmp_path_factory.mktemp("static")
    rc = cli.main(["simulate", "--scenario", "static", "--duration", "400", "--set", "thermal.t_start_c=39.85",
                   "--set", "accel.temp_noise_k=0.0",
                   "--can-log", str(out / "can.csv"), "--out", str(out), "--quiet"])
    assert rc == 0
    return out


def test_allan_of_the_units_can_output(static_can_log, tmp_path):
    """The JSD's 100 Hz output of the simulated thesis sensors: the white terms (ARW, VRW) of all
    six channels within 10 % of the raw sensors' through the unit's SEM (the world's errors are
    the raw sensor's, SPEC 4.2: the firmware's scale factors shrink them) -- the accelerometers'
    with the firmware's temperature reading: every 10 s (the first ten a second apart) the ADCs
    switch to the temperature channel (8 ms settling + a tick each way, ``ads1282.SETTLE_WAIT_US``) and the last
    acceleration sample is held for those h = 18 ticks, one noise sample counted h times: the
    variance grows by h (h - 1) samples' worth per reading, the VRW by sqrt(1 + h (h - 1) /
    TEMP_PERIOD_MS) = 1.015 (1.14 at the thesis' 1 s).  JSON, plot."""
    from mcu_twin.drivers import ads1282
    assert cli.main(["allan", str(static_can_log / "can.csv"), "--out", str(tmp_path)]) == 0
    res = json.load(open(tmp_path / "allan.json"))
    assert os.path.getsize(tmp_path / "allan.png") > 10_000
    sc = scenarios.get("static")
    h = 2 * ads1282.SETTLE_WAIT_US // 1000 + 2                      # ticks without a new acceleration
    hold = math.sqrt(1.0 + h * (h - 1) / (ads1282.TEMP_PERIOD_MS * 1.0))
    n_raw = {"GYR": sc.gyro.arw_deg_sqrt_h / 60.0, "ACC": sc.accel.vrw_mps_sqrt_h / 60.0 / sensors.G0 * hold}
    for kind, params in (("GYR", sem.THESIS_GYRO), ("ACC", sem.THESIS_ACC)):
        ts = sensors.sem_ts(params)
        for i, ax in enumerate("xyz"):
            r = res[f"{kind}{ax}[{'deg/s' if kind == 'GYR' else 'g'}]"]
            want = n_raw[kind] * float(np.linalg.norm(ts[i]))
            assert abs(r["N"] / want - 1) < 0.10, (kind, ax, r["N"], want)
            assert r["tau_min_s"] == 0.1 and r["rate_hz"] == pytest.approx(100.0)
    for k in ("N", "B", "K", "Q", "R", "arw_deg_sqrt_h", "bias_instability_deg_h"):
        assert k in res["GYRx[deg/s]"]
    assert "bias_instability_ug" in res["ACCz[g]"] and "vrw_mps_sqrt_h" in res["ACCz[g]"]


def test_allan_of_a_csv_and_bad_data(tmp_path, capsys):
    y, N0, _ = _gyro_record(hours=1.0, seed=7)
    path = tmp_path / "gyro.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "rate[deg/s]"])
        for k in range(0, len(y), 1):
            w.writerow([k / 100.0, repr(float(y[k]))])
    assert cli.main(["allan", str(path), "--out", str(tmp_path / "a"), "--no-plots"]) == 0
    r = json.load(open(tmp_path / "a" / "allan.json"))["rate[deg/s]"]
    assert abs(r["N"] / N0 - 1) < 0.10 and r["unit"] == "deg/s" and abs(r["arw_deg_sqrt_h"] - 60 * r["N"]) < 1e-12
    capsys.readouterr()

    def one_line(args, what):
        assert cli.main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
    bad = tmp_path / "nan.csv"
    bad.write_text("t_s,x\n" + "".join(f"{k / 100},{'nan' if k == 50 else 0.1}\n" for k in range(100)))
    one_line(["allan", str(bad), "--out", str(tmp_path / "b")], "not finite")
    short = tmp_path / "short.csv"
    short.write_text("t_s,x\n" + "".join(f"{k / 100},{k}\n" for k in range(10)))
    one_line(["allan", str(short), "--out", str(tmp_path / "b")], "at least 18")
    one_line(["allan", str(path), "--column", "nope", "--out", str(tmp_path / "b")], "not in the data")
    uneven = tmp_path / "uneven.csv"
    uneven.write_text("t_s,x\n" + "".join(f"{k * k / 100},{k}\n" for k in range(100)))
    one_line(["allan", str(uneven), "--out", str(tmp_path / "b")], "not evenly spaced")
    norate = tmp_path / "norate.csv"
    norate.write_text("x\n" + "".join(f"{k}\n" for k in range(100)))
    one_line(["allan", str(norate), "--out", str(tmp_path / "b")], "--rate")
    one_line(["allan", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "b")], "no such file")


def test_the_sensor_tap_decodes_as_the_driver_does():
    """``simulate --sensors`` decodes gyro frames on arrays by the driver's rules: the same good frames
    and rates as ``GyroParser`` frame by frame, broken checksums and invalid frames dropped."""
    from hil.rigs.sensor_tap import decode_frames
    from mcu_twin.drivers import dsp3100
    rng = np.random.default_rng(3)
    fr = bytearray(5 * 600)
    for k in range(600):
        dsp3100.encode_into(fr, 5 * k, int(rng.integers(dsp3100.COUNT_MIN, dsp3100.COUNT_MAX)),
                            dsp3100.STATUS_VALID if k % 37 else 0)
        if k % 23 == 0:
            fr[5 * k + 4] ^= 0x5A
    ok, rate = decode_frames(bytes(fr))
    p = dsp3100.GyroParser()
    for k in range(600):
        good = p.good
        p.on_burst(memoryview(fr)[5 * k:5 * k + 5], 5)
        assert ok[k] == (p.good > good) and (not ok[k] or rate[k] == p.count * dsp3100.LSB_DPS), k
    assert 0 < ok.sum() < 600


def test_the_raw_sensors_record_gives_the_drawn_white_noise(tmp_path, capsys):
    """``simulate --sensors 100`` (the world's sensors alone, 20 min warm) into ``tgins allan``: the
    white terms of all six within 10 % of the figures the world drew (summary.json); bad options
    told in one line."""
    out = tmp_path / "s"
    assert cli.main(["simulate", "--scenario", "static", "--duration", "1200", "--set", "thermal.t_start_c=39.85",
                     "--sensors", "100", "--out", str(out), "--quiet"]) == 0
    truth = json.load(open(out / "summary.json"))["unit_truth"]
    assert cli.main(["allan", str(out / "sensors.npz"), "--out", str(out), "--no-plots"]) == 0
    res = json.load(open(out / "allan.json"))
    assert set(res) == set(truth) and len(res) == 6
    for name, r in res.items():
        assert abs(r["N"] / truth[name]["N"] - 1) < 0.10 and r["tau_min_s"] < 0.011, (name, r["N"], truth[name])
    capsys.readouterr()
    for args, what in ((["--sensors", "100", "--mcu-runtime", "cpython"], "without the MCUs"),
                       (["--sensors", "0"], "--sensors must be")):
        assert cli.main(["simulate", "--scenario", "static", "--duration", "10", *args, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
