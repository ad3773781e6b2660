"""The truth obeys the strapdown equations: an independent integration of the
increments reproduces it (issue 2: <= 0.05 m and <= 0.001 deg after 600 s)."""
import math

import numpy as np
import pytest
import scipy.io

from estimator.strapdown import Strapdown
from mcu_twin.nav.attitude import euler_from_quat
from hil.world import scenarios
from hil.world.trajectory import DEG, Segment, Trajectory, radii_np
from hil.world.truth import TruthRecorder


class _W:
    pass


@pytest.fixture(scope="module")
def drive_truth(tmp_path_factory):
    sc = scenarios.get("ideal")
    tr = sc.trajectory()
    rec = TruthRecorder(100)
    for ch in tr.chunks(tr.duration):
        rec(_W(), ch)
    path = tmp_path_factory.mktemp("truth") / "truth.mat"
    rec.save(str(path))
    return scipy.io.loadmat(str(path), squeeze_me=False), tr


def test_drive_is_long_and_moves(drive_truth):
    m, tr = drive_truth
    assert tr.duration >= 600 + 60
    speed = np.linalg.norm(m["vel_ned_mps"], axis=1)
    assert speed.max() > 15 and speed[m["t"][:, 0] < 60].max() == 0.0


def _strapdown(m, gyro_bias_x=0.0):
    """Integrate the truth's 100 Hz increments from its first row; returns (Strapdown, horizontal error [m])."""
    t = m["t"][:, 0]
    row0 = [m[k][0, 0] * DEG for k in ("lat_deg", "lon_deg")]
    att0 = [m[k][0, 0] * DEG for k in ("roll_deg", "pitch_deg", "yaw_deg")]
    sd = Strapdown(row0[0], row0[1], m["alt_m"][0, 0], m["vel_ned_mps"][0], *att0)
    dth, dv = m["dtheta_b_rad"].tolist(), m["dvel_b_mps"].tolist()
    for k in range(1, len(t)):
        th = dth[k]
        sd.step((th[0] + gyro_bias_x * (t[k] - t[k - 1]), th[1], th[2]), tuple(dv[k]), t[k] - t[k - 1])
    lat, lon = m["lat_deg"][-1, 0] * DEG, m["lon_deg"][-1, 0] * DEG
    rm, rn = radii_np(lat)
    return sd, math.hypot((sd.lat - lat) * rm, (sd.lon - lon) * rn * math.cos(lat))


def test_strapdown_reproduces_truth(drive_truth):
    m, _ = drive_truth
    assert np.all(m["dtheta_b_rad"][0] == 0) and np.all(m["dvel_b_mps"][0] == 0)
    sd, err_h = _strapdown(m)
    assert err_h <= 0.05
    assert abs(sd.h - m["alt_m"][-1, 0]) <= 0.05
    r, p, y = (math.degrees(a) for a in euler_from_quat(sd.q))
    assert abs(r - m["roll_deg"][-1, 0]) <= 0.001 and abs(p - m["pitch_deg"][-1, 0]) <= 0.001
    assert abs((y - m["yaw_deg"][-1, 0] + 180) % 360 - 180) <= 0.001


def test_strapdown_check_is_sensitive(drive_truth):
    """A 1e-6 rad/s gyro bias (0.2 deg/h) must break the 0.05 m bound: the check can fail."""
    m, _ = drive_truth
    assert _strapdown(m, gyro_bias_x=1e-6)[1] > 0.05


def test_static_specific_force_and_earth_rate():
    tr = Trajectory([Segment("static", 2.0)], 50.0, 14.0, 300.0, yaw0_deg=90.0)
    ch = next(tr.chunks(1.0))
    from mcu_twin.nav import earth
    g = earth.gravity(math.radians(50.0), 300.0)
    assert np.allclose(ch.f_b, [0.0, 0.0, -g], atol=1e-12)
    w = earth.OMEGA_E
    # yaw 90: body x = east, body y = south
    assert np.allclose(ch.w_ib_b[0], [0.0, -w * math.cos(math.radians(50)), -w * math.sin(math.radians(50))], atol=1e-15)


def test_turn_segment_turns_by_its_angle():
    tr = Trajectory([Segment("accelerate", 5.0, 10.0), Segment("turn", 10.0, 90.0), Segment("cruise", 1.0)],
                    50.0, 14.0, 300.0, yaw0_deg=0.0)
    ch = list(tr.chunks(tr.duration))[-1]
    assert abs(ch.yaw[-1] / DEG - 90.0) < 1e-9
    assert abs(np.linalg.norm(ch.vel_n[-1]) - 10.0) < 1e-9
    # specific force in a coordinated turn: lateral = v * yaw rate (positive y, right turn)
    mid = list(tr.chunks(tr.duration))[0]
    assert mid.f_b[:, 1].max() > 0.5


def test_chunking_does_not_change_truth():
    sc = scenarios.get("ideal")
    tr = sc.trajectory()
    a = list(tr.chunks(120.0, chunk_s=10.0))
    b = list(tr.chunks(120.0, chunk_s=7.0))
    assert abs(a[-1].lat[-1] - b[-1].lat[-1]) * 6.4e6 < 1e-6
    assert np.allclose(np.vstack([c.dtheta for c in a]), np.vstack([c.dtheta for c in b]), atol=1e-15)


def test_interval_means_match_a_100x_finer_truth_grid():
    """RunningIntegral (1 kHz nodes) against the same trajectory integrated on a 5 us grid,
    for gyro-like (~1.02 ms) and ADC-like (125 us) intervals during a turn and an acceleration.
    The manoeuvre is hard on purpose (0.5 s ramps: 4 m/s^2 and ~2 rad/s^2, beyond a car's jerk);
    the bound is 0.05 LSB of each sensor."""
    from hil.world.trajectory import RunningIntegral
    tr = Trajectory([Segment("accelerate", 1.0, 2.0, ramp_s=0.5), Segment("turn", 1.0, 30.0, ramp_s=0.5)],
                    50.0, 14.0, 300.0)
    coarse = [c for c in tr.chunks(2.0, chunk_s=0.37)]         # odd chunking on purpose
    fine = tr.cursor(dt=5e-6).advance_to(400000)
    cum = {k: np.vstack([np.zeros((1, 3)), np.cumsum(getattr(fine, k), axis=0)]) for k in ("dtheta", "dvel")}
    rng = np.random.default_rng(0)
    for which, key, lsb in (("w", "dtheta", 2.384e-5 * DEG), ("f", "dvel", 1.02e-8 * 9.80665)):
        integ = RunningIntegral(which)
        for ch in coarse:
            integ.extend(ch)
            for length in (0.00102, 0.000125):
                if ch.t[0] < 0.0015:
                    continue
                k_end = np.round(rng.uniform(ch.t[0] + 0.0012, ch.t[-1], 40) * 2e5).astype(int)
                k_start = k_end - int(round(length * 2e5))
                ends = k_end / 2e5
                ref = (cum[key][k_end] - cum[key][k_start]) / length
                got = integ.mean(ends, length)
                assert np.abs(got - ref).max() < 0.05 * lsb, (which, np.abs(got - ref).max() / lsb)


def test_body_motion_rates_are_the_derivatives_of_its_angles_and_velocities():
    """The realistic car body (suspension, oscillation, vibration lines whose frequency wanders):
    every rate it adds is the time derivative of the angle it adds, and its vibration acceleration
    that of its velocity -- what keeps the truth obeying the strapdown equations."""
    from hil.world.trajectory import BodyMotion
    v = scenarios.get("drive").vehicle
    assert v.vibration and v.vibration_fm[0] > 0
    body = BodyMotion(v, (0.001, -0.002, 0.003))
    t = np.arange(100.0, 100.5, 1e-5)
    zeros = np.zeros_like(t)
    kin = {k: zeros.copy() for k in ("phi", "th", "ps", "phi_dot", "th_dot", "ps_dot", "s_dot", "c_dot",
                                      "s_ddot", "c_ddot")}
    kin["s"] = np.full_like(t, 15.0)
    body.add(t, kin)
    for k in ("phi", "th", "ps"):
        d = np.gradient(kin[k], t)
        scale = np.max(np.abs(kin[k + "_dot"]))
        assert np.max(np.abs(d[1:-1] - kin[k + "_dot"][1:-1])) < 1e-6 * scale + 1e-9
    d = np.gradient(kin["v_vib"], t, axis=0)
    assert np.max(np.abs(d[1:-1] - kin["a_vib"][1:-1])) < 1e-3 * np.max(np.abs(kin["a_vib"]))


def test_vibration_lines_wander_so_that_nothing_phase_locks_with_whole_seconds():
    """Sampled once a second (as the JSD's temperature reading interrupts the accelerometer
    channel), the vibration must look random, its samples spread as widely as the lines' RMS:
    integer-Hz lines at a constant frequency gave the same value every second, which rectified
    into a steady bias (0.027 deg of tilt)."""
    import dataclasses
    from hil.world.trajectory import BodyMotion
    v = scenarios.get("drive").vehicle
    t = np.arange(0.0, 1800.0, 1.0) + 0.123
    rms = math.sqrt(sum(a[2] ** 2 for _, _, a in v.vibration) / 2.0)     # [m/s^2] the lines' RMS, down

    def sampled(params):
        kin = {k: np.zeros_like(t) for k in ("phi", "th", "ps", "phi_dot", "th_dot", "ps_dot", "s_dot", "c_dot",
                                              "s_ddot", "c_ddot")}
        kin["s"] = np.full_like(t, 15.0)
        BodyMotion(params).add(t, kin)
        return kin["a_vib"][:, 2]
    a = sampled(v)
    assert np.std(a) > 0.7 * rms and abs(np.mean(a)) < 0.1 * rms
    assert np.std(sampled(dataclasses.replace(v, vibration_fm=(0.0, 40.0)))) < 1e-6 * rms   # the locked lines: one value


def test_sideslip_in_a_turn_the_rear_axle_slips_as_its_tyres_and_the_imu_moves_into_the_turn():
    """The realistic car in a turn whose speed and rate change: the heading offset's rate is its
    derivative (the truth still obeys the strapdown equations), and in the bicycle model the body's
    point on the rear axle moves sideways only by the tyres' slip, -s K a, while the IMU ahead of it
    moves into the turn by ~ omega l -- the two cancel near s = sqrt(l / K)."""
    from hil.world.trajectory import sideslip_yaw
    v = scenarios.get("drive").vehicle
    K, l = math.radians(v.slip_per_lat_acc_deg), v.rear_axle_m
    assert K > 0 and l > 0
    t = np.arange(0.0, 2.0, 1e-4)
    s, sd, sdd = 8.0 + 3.0 * t, np.full_like(t, 3.0), np.zeros_like(t)
    cd, cdd = 0.08 * np.sin(t), 0.08 * np.cos(t)               # [rad/s]: a right turn tightening
    yaw, yaw_d = sideslip_yaw(v, s, sd, cd, cdd)
    d = np.gradient(yaw, t)
    assert np.max(np.abs(d[1:-1] - yaw_d[1:-1])) < 1e-6 * np.max(np.abs(yaw_d))
    # steady turns: the IMU's course is the path's, the body's heading c + yaw; body rate = c'
    for speed in (4.0, 8.0, 12.0, 20.0):
        w = 0.05                                               # [rad/s]
        psi, _ = sideslip_yaw(v, np.array([speed]), np.zeros(1), np.array([w]), np.zeros(1))
        v_imu_lat = speed * math.sin(-psi[0])                  # [m/s] right of the body's axis
        v_axle_lat = v_imu_lat - w * l                         # the point l behind: v + w x r
        assert abs(v_axle_lat - (-speed * K * speed * w)) < 2e-3, (speed, v_axle_lat)
    psi_slow, _ = sideslip_yaw(v, np.array([4.0]), np.zeros(1), np.array([0.05]), np.zeros(1))
    psi_fast, _ = sideslip_yaw(v, np.array([20.0]), np.zeros(1), np.array([0.05]), np.zeros(1))
    assert psi_slow[0] < 0 < psi_fast[0]                       # slow: the IMU's course into the turn
    still, _ = sideslip_yaw(v, np.zeros(1), np.zeros(1), np.array([0.05]), np.zeros(1))
    assert still[0] == 0.0
