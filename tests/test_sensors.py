"""Sensor error models: Allan parameters recovered, SEM inverse exact, drift model."""
import math

import allantools
import numpy as np

from hil.world import sensors
from mcu_twin.dsp import sem, tempcomp


def _allan_params(y, rate):
    taus, adev, _, _ = allantools.oadev(y, rate=rate, data_type="freq", taus="octave")[:4]
    keep = taus <= len(y) / rate / 9.0          # m <= N/9: < 25 % error per point
    taus, adev = taus[keep], adev[keep]
    N = float(np.exp(np.interp(0.0, np.log(taus), np.log(adev))))     # sigma(1 s)
    resid = adev ** 2 - N ** 2 / taus                                  # remove the white part (add in variance)
    B = math.sqrt(np.median(resid[taus >= 20])) / 0.664                # plateau: B = sigma / 0.664
    return N, B


def test_gyro_allan_recovers_arw_and_bias_instability():
    p = sensors.GyroParams()
    N0, B0 = p.arw_deg_sqrt_h / 60.0, p.bias_instability_deg_h / 3600.0
    proc = sensors.ErrorProcess(sensors.rng_for(3, "allan-gyro"), 0.01, N=N0, B=B0)
    y = np.concatenate([proc.sample(360000) for _ in range(6)])        # 6 h at 100 Hz, chunked
    N, B = _allan_params(y, 100.0)
    assert abs(N / N0 - 1) < 0.10, (N, N0)
    assert abs(B / B0 - 1) < 0.10, (B, B0)


def test_accel_allan_recovers_vrw_and_bias_instability():
    p = sensors.AccelParams()
    N0, B0 = p.vrw_mps_sqrt_h / 60.0 / sensors.G0, p.bias_instability_g
    proc = sensors.ErrorProcess(sensors.rng_for(4, "allan-acc"), 0.01, N=N0, B=B0)
    y = proc.sample(2160000)
    N, B = _allan_params(y, 100.0)
    assert abs(N / N0 - 1) < 0.10, (N, N0)
    assert abs(B / B0 - 1) < 0.10, (B, B0)
    assert abs(N0 - 2.1536e-5) < 1e-8            # SPEC 3.2: sigma(1 s) = 2.1536e-5 g


def test_allan_check_detects_a_wrong_bias_instability():
    proc = sensors.ErrorProcess(sensors.rng_for(5, "allan-wrong"), 0.01, N=1e-3 / 60, B=2 * 0.347 / 3600)
    _, B = _allan_params(proc.sample(2160000), 100.0)
    assert abs(B / (0.347 / 3600) - 1) > 0.5


def test_sem_inverse_is_exact_inverse_of_firmware_sem():
    rng = np.random.default_rng(0)
    u = rng.normal(0, 1, (50, 3))
    for params in (sem.THESIS_ACC, sem.THESIS_GYRO):
        y = sensors.sem_inverse(params, u)
        out = [0.0] * 3
        for i in range(50):
            sem.apply(params, y[i], out)
            assert np.allclose(out, u[i], atol=1e-12)


def test_temperature_drift_is_the_thesis_polynomial_difference():
    for poly in tempcomp.THESIS_POLY:
        tau = np.linspace(0.28, 0.34, 13)
        direct = np.polyval(poly, tau) - np.polyval(poly, 0.313)
        assert np.allclose(sensors.temp_drift_v(poly, 0.313, tau), direct, atol=1e-11)
        assert sensors.temp_drift_v(poly, 0.313, np.array([0.313]))[0] == 0.0


def test_no_noise_process_is_exactly_zero_and_turn_on_bias_constant():
    p = sensors.ErrorProcess(sensors.rng_for(1, "x"), 0.001, bias=0.25)
    assert np.all(p.sample(1000) == 0.25)


def test_magnetic_field_defaults():
    m = sensors.MagParams().field_ned_mgauss()
    assert abs(np.linalg.norm(m) - 493.0) < 1e-9
    assert abs(math.degrees(math.atan2(m[2], math.hypot(m[0], m[1]))) - 66.5) < 1e-9
    assert abs(math.degrees(math.atan2(m[1], m[0])) - 3.8) < 1e-9


def test_gps_errors_have_the_documented_size():
    p = sensors.GpsParams()
    g = sensors.GpsFixModel(p, sensors.rng_for(2, "gps"), True)
    e = np.array([g.error_ned(k * 0.2) for k in range(60000)])        # 3.3 h at 5 Hz
    h_rms = math.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))
    assert 2.2 < h_rms < 2.8                                           # "2.5 m horizontal"
    assert 4.4 < math.sqrt(np.mean(e[:, 2] ** 2)) < 5.6                # "5 m vertical"
    # time correlation: consecutive 5 Hz errors are strongly correlated
    assert np.corrcoef(e[:-1, 0], e[1:, 0])[0, 1] > 0.7


def test_magnetometer_disturbance_hard_iron_and_attitude():
    p = sensors.MagParams(noise_mgauss=0.0, hard_iron_mgauss=(5.0, 0.0, 0.0),
                          disturbances=((10.0, 2.0, (40.0, 0.0, 0.0)),))
    m = sensors.MagModel(p, sensors.rng_for(1, "m"), noise=False)
    level = np.eye(3)
    base = m.mgauss(5.0, level)
    assert np.allclose(base, p.field_ned_mgauss() + [5.0, 0.0, 0.0])
    assert np.allclose(m.mgauss(11.0, level) - base, [40.0, 0.0, 0.0])
    assert np.allclose(m.mgauss(12.5, level), base)
    yaw90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # C_nb, heading east
    b = m.mgauss(5.0, yaw90) - [5.0, 0.0, 0.0]
    n = p.field_ned_mgauss()
    assert np.allclose(b, [n[1], -n[0], n[2]])                                 # north field is on body -y
    assert m.counts(5.0, level)[2] == round(base[2] * 15)


def test_error_process_does_not_depend_on_chunking():
    kw = dict(N=1e-3, B=1e-4, K=1e-6, bias=0.01)
    a = sensors.ErrorProcess(sensors.rng_for(8, "chunks"), 0.001, **kw)
    b = sensors.ErrorProcess(sensors.rng_for(8, "chunks"), 0.001, **kw)
    one = a.sample(5000)
    parts = np.concatenate([b.sample(n) for n in (1, 999, 1234, 2766)])
    assert np.allclose(one, parts, rtol=0, atol=1e-15)
