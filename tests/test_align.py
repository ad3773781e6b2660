"""Static alignment: exact on exact inputs, and on the JSD twin's real CAN output within its sigmas."""
import math

import numpy as np
import pytest

from hil.world import scenarios
from hil.rigs.jsd import JsdRig
from hil.world.trajectory import dcm_from_euler
from mcu_twin.link import can_frames as cf
from mcu_twin.nav import earth
from mcu_twin.nav.align import Align, OMEGA_E_DPS

DEG = math.pi / 180.0


@pytest.mark.parametrize("att", [(0.0, 0.0, 130.5), (3.0, -2.0, 300.0), (-10.0, 5.0, 10.0)])
def test_exact_inputs_give_exact_attitude_and_bias(att):
    lat, dec = 50.0 * DEG, 3.8 * DEG
    c_nb = dcm_from_euler(*(np.radians(att)))
    g = earth.gravity(lat, 300.0) / 9.80665
    f_b = c_nb.T @ np.array([0.0, 0.0, -g])
    bias = np.array([1e-4, -2e-4, 3e-4])
    w_b = c_nb.T @ np.array([OMEGA_E_DPS * math.cos(lat), 0.0, -OMEGA_E_DPS * math.sin(lat)]) + bias
    H, I = 200.0, 66.5 * DEG
    m_b = c_nb.T @ np.array([H * math.cos(dec), H * math.sin(dec), H * math.tan(I)])
    a = Align(gyro_bias_sigma_dps=1e-9)
    for _ in range(100):
        a.add(f_b, w_b - bias, m_b)        # gyrocompassing without bias: both yaws exact
    assert a.solve(lat, dec)
    assert np.allclose(np.degrees([a.roll, a.pitch]), att[:2], atol=1e-9)
    assert abs(math.degrees(a.yaw_mag) % 360 - att[2]) < 1e-9 and abs(math.degrees(a.yaw_gc) % 360 - att[2]) < 1e-6
    a2 = Align()
    for _ in range(100):
        a2.add(f_b, w_b, m_b)
    a2.solve(lat, dec)
    assert np.allclose(a2.gyro_bias, bias, atol=1e-6)     # mag-dominated yaw, so the bias is recovered


def test_yaw_sources_are_weighted_by_their_variances():
    a = Align()
    a.sigma_yaw_mag = 0.0
    lat = 50 * DEG
    f = [0.0, 0.0, -1.0]
    w = [OMEGA_E_DPS * math.cos(lat), 0.0, -OMEGA_E_DPS * math.sin(lat)]       # gyrocompass: yaw 0
    m = [math.cos(20 * DEG) * 200, -math.sin(20 * DEG) * 200, 400.0]          # magnetometer: yaw 20 deg
    for _ in range(6000):
        a.add(f, w, m)
    a.solve(lat)
    vm, vg = a.sigma_yaw_mag ** 2, a.sigma_yaw_gc ** 2
    assert math.degrees(a.yaw_mag) == pytest.approx(20.0, abs=1e-9)
    assert math.degrees(a.yaw) == pytest.approx(20.0 * vg / (vm + vg), abs=1e-6)
    assert a.sigma_yaw < min(a.sigma_yaw_mag, a.sigma_yaw_gc)


def test_a_magnetometer_that_sends_zeros_leaves_the_yaw_to_gyrocompassing():
    """A JSD whose HMR2300 did not come up sends 0 mG (found in HIL: the alignment divided by the
    horizontal field): no magnetic yaw, no share of it, the gyrocompass's yaw."""
    lat = 50 * DEG
    f = [0.0, 0.0, -1.0]
    w = [OMEGA_E_DPS * math.cos(lat) * math.cos(30 * DEG), -OMEGA_E_DPS * math.cos(lat) * math.sin(30 * DEG),
         -OMEGA_E_DPS * math.sin(lat)]                                           # gyrocompass: yaw 30 deg
    for m in ([0.0, 0.0, 0.0], [3.0, -2.0, 0.0]):                               # silent; a few mG of noise
        a = Align()
        for _ in range(600):
            a.add(f, w, m)
        assert a.solve(lat, 0.1)
        assert a.mag_share() == 0.0 and a.sigma_yaw == a.sigma_yaw_gc
        assert math.degrees(a.yaw) == pytest.approx(30.0, abs=1e-6)


def test_alignment_on_the_jsd_twins_can_output():
    sc = scenarios.get("ideal")
    rig = JsdRig(sc, seed=7)
    injected_err = [[] for _ in range(3)]          # every error sample each gyro's model drew
    for i, g in enumerate(rig.world.gyros):
        inner = g.err.sample

        def sample(n, inner=inner, i=i):
            e = inner(n)
            injected_err[i].extend(e.tolist())
            return e
        g.err.sample = sample
    rig.run(60.0)
    frames = {}
    for t, i, d in rig.can.sent:
        frames.setdefault(t, {})[i] = cf.unpack(i, d)
    a = Align()
    for t in sorted(frames):
        f = frames[t]
        if t < 1.5e9 or not {cf.ID_ACC_XY, cf.ID_ACC_Z_GYR_X, cf.ID_GYR_YZ, cf.ID_MAG_XY, cf.ID_MAG_ZZ} <= set(f):
            continue
        a.add((f[cf.ID_ACC_XY][0], f[cf.ID_ACC_XY][1], f[cf.ID_ACC_Z_GYR_X][0]),
              (f[cf.ID_ACC_Z_GYR_X][1], f[cf.ID_GYR_YZ][0], f[cf.ID_GYR_YZ][1]),
              (f[cf.ID_MAG_XY][0], f[cf.ID_MAG_XY][1], f[cf.ID_MAG_ZZ][0]))
    assert a.n > 5000
    assert a.solve(sc.lat0_deg * DEG, sc.mag.declination_deg * DEG)
    c = rig.world.chunk
    roll, pitch, yaw = (math.degrees(x[-1]) for x in (c.roll, c.pitch, c.yaw))
    err_y = (math.degrees(a.yaw) - yaw + 180) % 360 - 180
    # roll/pitch: accelerometer turn-on bias 100 ug -> ~0.006 deg; yaw: magnetometer-dominated
    assert abs(math.degrees(a.roll) - roll) < 0.02 and abs(math.degrees(a.pitch) - pitch) < 0.02
    assert abs(err_y) < 3 * math.degrees(a.sigma_yaw) and abs(err_y) < 0.3
    err_gc = (math.degrees(a.yaw_gc) - yaw + 180) % 360 - 180
    assert abs(err_gc) < 3 * math.degrees(a.sigma_yaw_gc)          # gyrocompassing within its own sigma
    # the gyro bias it finds is the mean error the sensor models injected over the window (turn-on bias
    # + flicker + white noise), seen through the firmware's SEM (u = w + T S e)
    from hil.world import sensors
    from mcu_twin.dsp import sem
    mean_e = []
    for g, e in zip(rig.world.gyros, injected_err):
        t = g.first_s + g.period_s * np.arange(len(e))
        mean_e.append(np.mean(np.array(e)[(t >= 1.5 - 0.025) & (t < c.t[-1] - 0.025)]))   # FIR delay 25 ms
    injected = sensors.sem_ts(sem.THESIS_GYRO) @ np.array(mean_e)
    err_b = (np.array(a.gyro_bias) - injected) * 3600
    assert np.linalg.norm(injected * 3600) > 1.0 and np.all(np.abs(err_b) < 0.1), (injected * 3600, err_b)


def test_align_in_micropython(micropython):
    out = micropython.exec(
        "from mcu_twin.nav.align import Align\nimport math\na = Align()\n"
        "for k in range(500):\n    a.add((0.01, -0.02, -1.0), (0.001, 0.0, -0.003), (150.0, 40.0, 420.0))\n"
        "a.solve(0.874, 0.066)\nprint('%.9f %.9f %.9f' % (a.roll, a.pitch, a.yaw))")
    a = Align()
    for _ in range(500):
        a.add((0.01, -0.02, -1.0), (0.001, 0.0, -0.003), (150.0, 40.0, 420.0))
    a.solve(0.874, 0.066)
    assert out.strip() == "%.9f %.9f %.9f" % (a.roll, a.pitch, a.yaw)
