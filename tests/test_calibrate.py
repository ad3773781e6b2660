"""``tgins calibrate accel|gyro|export`` (issue 16, part): the SEM fit recovers what the world
distorts with, within its reported uncertainty; loaded into the JSD twin the corrected output's
magnitude error falls by >= 1000x (thesis); bad data told in one line."""
import json
import math

import numpy as np
import pytest

from estimator import sem_fit
from hil.world import scenarios, sensors
from hil.world.world import World
from mcu_twin.dsp import sem
from tools import calibrate, cli

IDENTITY = {"accel": {"S": [1, 1, 1], "b": [0, 0, 0]}, "gyro": {"S": [1, 1, 1], "b": [0, 0, 0]}}
WARM = "thermal.t_start_c=39.85"              # calibrated at the steady temperature, as the thesis did
SITE = ["--lat", "50.087", "--alt", "300"]    # the scenarios' site (hil/world/scenarios.py)


# an installation's iron for the magnetometer calibration (a symmetric soft iron: W = its inverse)
HARD_IRON = [80.0, -45.0, 30.0]                                        # [mGauss]
SOFT_IRON = [[1.06, 0.03, -0.02], [0.03, 0.95, 0.015], [-0.02, 0.015, 1.01]]
IRON = ["--set", "mag.hard_iron_mgauss=" + json.dumps(HARD_IRON), "--set", "mag.soft_iron=" + json.dumps(SOFT_IRON)]


def _tumble(out, params, duration, seed=2, extra=()):
    rc = cli.main(["simulate", "--scenario", "tumble", "--duration", str(duration), "--seed", str(seed), "--set", WARM,
                   "--params", str(params), "--can-log", str(out / "can.csv"), "--out", str(out), "--quiet", *extra])
    assert rc == 0
    assert cli.main(["calibrate", "export", str(out / "can.csv"), "--out", str(out)]) == 0


@pytest.fixture(scope="module")
def raw_tumble(tmp_path_factory):
    """The tumble (31 static positions) with the JSD sending its raw readings (an identity SEM), the
    magnetometer in an installation's iron (``IRON``)."""
    out = tmp_path_factory.mktemp("tumble")
    (out / "identity.json").write_text(json.dumps(IDENTITY))
    _tumble(out, out / "identity.json", 1100, extra=IRON)
    return out


def _truth(kind, seed=2):
    """The world's distortion of this unit: the thesis SEM (the raw output is its inverse) and the
    turn-on bias drawn for it; the flicker's slow states add a bias of their stationary spread."""
    w = World(scenarios.get("tumble"), seed)
    params = sem.THESIS_ACC if kind == "accel" else sem.THESIS_GYRO
    devs = w.adcs if kind == "accel" else w.gyros
    p = scenarios.get("tumble").accel if kind == "accel" else scenarios.get("tumble").gyro
    B = p.bias_instability_g if kind == "accel" else p.bias_instability_deg_h / 3600.0
    slow = math.sqrt(sum(s * s for _, s in sensors.flicker_bank(B)))
    b = np.array(params[1]) + np.array([d.err.bias for d in devs])
    return np.concatenate([params[0], b, params[2]]), slow


@pytest.mark.parametrize("kind", ["accel", "gyro"])
def test_the_fit_recovers_the_worlds_distortion_within_its_uncertainty(raw_tumble, kind, capsys):
    out = raw_tumble
    args = ["calibrate", kind, str(out / f"{kind}_positions.csv"), "-o", str(out / f"{kind}.json")]
    assert cli.main(args + (SITE if kind == "accel" else [])) == 0
    assert "RMSE of |u| - G" in capsys.readouterr().out
    r = json.load(open(out / f"{kind}.json"))
    assert set(r) >= {"S", "b", "T", "rmse_before", "rmse_after", "sigma"} and r["positions"] == 32
    T = np.array(r["T"])
    assert np.allclose(np.triu(T, 1), 0) and np.allclose(np.diag(T), 1)
    p = np.array(r["S"] + r["b"] + [T[1][0], T[2][0], T[2][1]])
    sig = np.array([r["sigma"][k] for k in sem_fit.NAMES])
    truth, slow = _truth(kind)
    # the reported sigmas are the white scatter's (independent positions); the flicker's slow
    # states wander over the run too: they add their spread to the biases and, as a bias change
    # between positions, slow / G to the scale factors and non-orthogonalities (docs/calibration.md)
    tol = 3.0 * np.sqrt(sig ** 2 + (slow / r["G"]) ** 2)
    tol[3:6] = 3.0 * np.sqrt(sig[3:6] ** 2 + slow ** 2)
    z = (p - truth) / tol
    assert np.all(np.abs(z) <= 1.0), dict(zip(sem_fit.NAMES, np.round(z * 3, 2)))
    if kind == "accel":
        assert sig[:3].max() < 1e-5 and r["rmse_after"] < 1e-5        # well determined by gravity
    else:
        assert 0.005 < sig[:3].max() < 0.1                              # Earth rate alone: weakly (SPEC 4.2)


def test_loaded_into_the_unit_the_magnitude_error_falls_1000x(raw_tumble, tmp_path):
    """The fitted accelerometer SEM as the JSD's parameters: the corrected output's |u| - G, over
    the positions of a new tumble, falls by >= 1000x against the raw readings' (thesis 3.4)."""
    assert cli.main(["calibrate", "accel", str(raw_tumble / "accel_positions.csv"), "-o", str(tmp_path / "acc.json")]
                    + SITE) == 0
    _tumble(tmp_path, tmp_path / "acc.json", 450, seed=2)
    G = calibrate.magnitude("accel", 50.087, 300.0)
    y0, _ = calibrate.read_positions(raw_tumble / "accel_positions.csv")
    y1, _ = calibrate.read_positions(tmp_path / "accel_positions.csv")
    before = np.sqrt(np.mean((np.linalg.norm(y0, axis=1) - G) ** 2))
    after = np.sqrt(np.mean((np.linalg.norm(y1, axis=1) - G) ** 2))
    assert len(y1) >= 10 and before / after >= 1000, (before, after)


def test_bad_positions_are_told_in_one_line(tmp_path, capsys):
    def one_line(path, what):
        assert cli.main(["calibrate", "accel", str(path), "-o", str(tmp_path / "p.json")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
    rng = np.random.default_rng(0)
    d = rng.normal(size=(30, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]

    def write(name, rows, header="x,y,z,n"):
        p = tmp_path / name
        p.write_text(header + "\n" + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
        return p
    one_line(write("few.csv", [list(r) + [100] for r in d[:8]]), "at least 12")
    flat = d.copy()
    flat[:, 2] = 0.0
    flat /= np.linalg.norm(flat, axis=1)[:, None]
    one_line(write("flat.csv", [list(r) + [100] for r in flat]), "degenerate geometry")
    nan = [list(r) + [100] for r in d]
    nan[3][1] = float("nan")
    one_line(write("nan.csv", nan), "not finite")
    one_line(write("cols.csv", [list(r) for r in d], header="x,y,z"), "header x,y,z,n")
    one_line(write("text.csv", [["a", "b", "c", "d"]]), "not a number")


# ---------------------------------------------------------------- the temperature model (SPEC 4.1, Tab. 7)
NO_TEMPERATURE_MODEL = {"temperature": {"poly": [[0, 0, 0, 0, 0]] * 3}}


@pytest.fixture(scope="module")
def warm_up(tmp_path_factory):
    """A static cold start (25 degC, warming to 39.85 with 600 s) with the JSD not correcting the
    drift, 600 s; exported and fitted."""
    out = tmp_path_factory.mktemp("warmup")
    (out / "notemp.json").write_text(json.dumps(NO_TEMPERATURE_MODEL))
    assert cli.main(["simulate", "--scenario", "static", "--duration", "600", "--params", str(out / "notemp.json"),
                     "--can-log", str(out / "can.csv"), "--out", str(out), "--quiet"]) == 0
    assert cli.main(["calibrate", "export", str(out / "can.csv"), "--out", str(out)]) == 0
    assert cli.main(["calibrate", "temperature", str(out / "temperature.csv"), "-o", str(out / "temp.json")]) == 0
    return out


def test_the_temperature_fit_recovers_the_worlds_drift_within_its_uncertainty(warm_up):
    """The fitted correction F(tau) - F(tau_ref) against the world's drift (the thesis' Tab. 7
    polynomials) over the temperatures the record went through: within 3 sigma of the fit's own
    uncertainty and of the bias the accelerometers' flicker adds meanwhile (its slow states' spread,
    which no static record can tell from a temperature drift)."""
    _check_temperature_fit(json.load(open(warm_up / "temp.json")), calibrate.read_temperature(warm_up / "temperature.csv"))


def _check_temperature_fit(r, d, scenario="static"):
    from estimator import temp_fit
    from mcu_twin.drivers import ads1282
    from mcu_twin.dsp import tempcomp
    B = scenarios.get(scenario).accel.bias_instability_g
    slow_v = math.sqrt(sum(s * s for _, s in sensors.flicker_bank(B))) * ads1282.V_PER_G
    for i, a in enumerate(r["axes"]):
        tau = np.linspace(d[:, 4 + i].min(), d[:, 4 + i].max(), 60)
        ref = np.array([a["tau_ref"]])
        truth = (sensors.temp_drift_v(tempcomp.THESIS_POLY[i], tempcomp.TAU_REF_DEFAULT, tau)
                 - sensors.temp_drift_v(tempcomp.THESIS_POLY[i], tempcomp.TAU_REF_DEFAULT, ref))
        err = np.abs(temp_fit.correction(a, tau) - truth)
        tol = 3.0 * np.sqrt(temp_fit.curve_sigma(a, tau) ** 2 + slow_v ** 2)
        assert np.all(err <= tol), ("xyz"[i], err.max(), tol.min())
        assert a["std_after"] < 0.3 * a["std_before"] and 2 <= a["degree"] <= 4
    # the parameters file as the firmware takes it: F in powers of tau, re-expanded it is the fit
    t0 = r["temperature"]["tau_ref_v"]                   # one tau_ref for the three axes (their mean)
    for i, a in enumerate(r["axes"]):
        dfw = tempcomp.reexpand(r["temperature"]["poly"][i], t0)
        want = temp_fit.correction(a, [t0 + 0.004, t0])
        assert abs(tempcomp.delta_a(dfw, 0.004) - (want[0] - want[1])) < 1e-12


def test_the_18h_thermal_record_runs_on_the_sensors_alone(tmp_path):
    """The ``thermal`` scenario (+-15 degC sweep) through ``simulate --sensors 10`` (the world's
    sensors without the MCUs, ~160x real time): its first hour -- a quarter of the sweep, 15 K up --
    fitted from ``sensors.npz`` recovers the world's drift as the warm-up does."""
    assert cli.main(["simulate", "--scenario", "thermal", "--duration", "3600", "--sensors", "10",
                     "--out", str(tmp_path), "--quiet"]) == 0
    assert cli.main(["calibrate", "temperature", str(tmp_path / "sensors.npz"), "-o", str(tmp_path / "t.json")]) == 0
    d = calibrate.read_temperature(str(tmp_path / "sensors.npz"))
    assert len(d) > 35000 and np.ptp(d[:, 4]) > 0.01                # > 10 K of the sweep
    _check_temperature_fit(json.load(open(tmp_path / "t.json")), d, "thermal")


def test_loaded_into_the_unit_the_warm_up_drift_goes(warm_up, tmp_path):
    """The fitted model as the JSD's temperature parameters on the same warm-up's first 300 s (its
    steepest part; CI's time): the output's std over them (the thesis' Tab. 7 "after") against the
    uncorrected record's over the same 300 s falls to the noise, y by ~100x."""
    assert cli.main(["simulate", "--scenario", "static", "--duration", "300", "--params", str(warm_up / "temp.json"),
                     "--can-log", str(tmp_path / "can.csv"), "--out", str(tmp_path), "--quiet"]) == 0
    assert cli.main(["calibrate", "export", str(tmp_path / "can.csv"), "--out", str(tmp_path)]) == 0
    before = calibrate.read_temperature(warm_up / "temperature.csv")
    after = calibrate.read_temperature(tmp_path / "temperature.csv")
    before = before[before[:, 0] <= after[-1, 0]]                # the same window of the warm-up
    assert abs(before[0, 0] - after[0, 0]) < 0.5 and abs(before[-1, 0] - after[-1, 0]) < 0.5
    for i in range(3):
        s0, s1 = np.std(before[:, 1 + i]), np.std(after[:, 1 + i])
        assert s1 < 2.5e-5, ("xyz"[i], s1)                       # ~1.8e-5 V: the 10 Hz noise, 80 ug
        if i > 0:
            assert s0 / s1 > 40, ("xyz"[i], s0, s1)              # y, z: the large drifts of Tab. 7


def test_the_tumble_has_the_thesis_160_positions():
    sc = scenarios.get("tumble")
    rot = [x.target_att for x in sc.segments if x.kind == "rotate"]
    assert len(rot) == 160 and len(set(rot)) == 160
    assert sum(1 for x in sc.segments if x.kind == "static") == 161 and sc.default_duration_s == 30 + 160 * 35


# ---------------------------------------------------------------- the magnetometer's iron (issue 16)
SITE_MAG = ["--lat", "50.087", "--lon", "14.421", "--alt", "300", "--date", "2015-05-20"]


@pytest.fixture(scope="module")
def mag_cal(raw_tumble):
    out = raw_tumble
    assert cli.main(["calibrate", "mag", str(out / "can.csv"), "-o", str(out / "mag.json"), *SITE_MAG]) == 0
    return json.loads((out / "mag.json").read_text())


def test_the_iron_fit_recovers_the_installation_within_its_uncertainty(mag_cal):
    """Hard iron b and soft-iron correction W = A^-1 within 4 sigma of the world's; W's overall scale
    carries WMM's field against the world's (|F| differs by 0.7 %: no heading moves with it)."""
    r = mag_cal
    F_true = float(np.linalg.norm(World(scenarios.get("tumble"), 2).mag_model.m_n))
    sg = r["sigma"]
    db = np.array(r["hard_iron_mgauss"]) - HARD_IRON
    assert all(abs(db[i]) < 4 * sg["b_" + a] for i, a in enumerate("xyz")), (db, sg)
    dW = np.array(r["soft_iron_correction"]) * F_true / r["field_mgauss"] - np.linalg.inv(SOFT_IRON)
    for (i, j), n in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), ("W_xx", "W_yy", "W_zz", "W_xy", "W_xz", "W_yz")):
        assert abs(dW[i, j]) < 4 * sg[n] and sg[n] < 1e-4, (n, dW[i, j], sg[n])
    assert r["rmse_before"] > 30.0 and r["rmse_after"] < 0.2            # 0.1 mGauss: the HMR-2300's noise
    h = r["heading_error_deg"]
    assert h["before_rms_deg"] > 10.0 and h["after_rms_deg"] < 0.1, h


def test_loaded_into_the_navigation_unit_the_magnetic_heading_error_falls(mag_cal, raw_tumble, tmp_path):
    """The fit into a unit configuration (``unit-config --mag-cal``), a drive in the same iron: the
    JN's magnetic heading error against the truth falls >= 10x, to the level the realistic world's
    residual iron, mounting and declination model leave."""
    unit = tmp_path / "unit.json"
    assert cli.main(["unit-config", *SITE_MAG, "--mag-cal", str(raw_tumble / "mag.json"), "--out", str(unit)]) == 0
    cfg = json.loads(unit.read_text())
    assert cfg["mag"]["hard_iron_mgauss"] == mag_cal["hard_iron_mgauss"] and len(cfg["mag"]["soft_iron_correction"]) == 9
    rep = {}
    for name, extra in (("raw", []), ("calibrated", ["--unit-config", str(unit)])):
        assert cli.main(["demo", "--duration", "200", "--seed", "2", *IRON, *extra, "--out", str(tmp_path / name),
                         "--quiet", "--no-plots"]) == 0
        rep[name] = json.loads((tmp_path / name / "report.json").read_text())
    before, after = rep["raw"]["mag_heading_rmse_deg"], rep["calibrated"]["mag_heading_rmse_deg"]
    assert before > 10.0 * after and after < 1.5, (before, after)
    assert rep["calibrated"]["yaw_rmse_deg"] <= 0.3, rep["calibrated"]


def test_the_calibration_applies_w_times_y_minus_b():
    from mcu_twin.config import UnitConfig
    from mcu_twin.nav.mag_cal import MagCalibration
    W = np.array(SOFT_IRON)
    c = MagCalibration(UnitConfig({"mag": {"hard_iron_mgauss": HARD_IRON, "soft_iron_correction": W.ravel().tolist()}}))
    y = [120.0, -300.5, 410.25]
    assert np.allclose(c.correct(y), W @ (np.array(y) - HARD_IRON), rtol=0, atol=1e-12)
    ident = MagCalibration(UnitConfig())
    assert ident.identity and ident.correct(y) is y                    # uncalibrated: the JSD's field as it came


def test_bad_magnetometer_data_is_told_in_one_line(tmp_path, capsys):
    def one_line(path, what, args=SITE_MAG):
        assert cli.main(["calibrate", "mag", str(path), "-o", str(tmp_path / "m.json"), *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
    rng = np.random.default_rng(0)
    d = rng.normal(size=(400, 3))
    d = 490.0 * d / np.linalg.norm(d, axis=1)[:, None] + HARD_IRON

    def write(name, rows, header="mag_x,mag_y,mag_z"):
        p = tmp_path / name
        p.write_text(header + "\n" + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
        return p
    good = write("good.csv", d)
    one_line(good, "--field-nT", [])                                  # no site, no field
    one_line(write("few.csv", d[:20]), "at least 50")
    level = d.copy()
    level[:, 2] = 440.0                                                # a car turning on level ground only
    one_line(write("level.csv", level), "degenerate geometry")
    nan = d.copy()
    nan[7, 1] = float("nan")
    one_line(write("nan.csv", nan), "not finite")
    one_line(write("cols.csv", d, header="x,y,z"), "header mag_x,mag_y,mag_z")
    one_line(good, "--field-nT must be", ["--field-nT", "5"])
    (tmp_path / "bad.json").write_text('{"sensor": "accel"}')
    assert cli.main(["unit-config", *SITE_MAG, "--mag-cal", str(tmp_path / "bad.json"), "--out", str(tmp_path / "u.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "calibrate mag" in err[0] and not (tmp_path / "u.json").exists(), err
    assert cli.main(["calibrate", "mag", str(good), "-o", str(tmp_path / "m.json"), "--field-nT", "49000"]) == 0
