"""The EKF's error dynamics against finite differences of the nominal dynamics, and its update algebra."""
import math
from array import array

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mcu_twin.nav import earth
from mcu_twin.nav import covariance as cov
from mcu_twin.nav.attitude import heading_of
from mcu_twin.nav.covariance import IE, IM, IMS, N, error_dynamics
from mcu_twin.nav.ekf import Ekf, EkfParams
from mcu_twin.config import UnitConfig
from mcu_twin.nav.mechanisation import IA, IBA, IBG, IP, IV
from test_covariance_numpy import interval

DEG = math.pi / 180.0


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _nominal_rates(lat, h, v, C, w_meas, f_meas, bg, ba, mis=(0.0, 0.0)):
    """Continuous nominal dynamics: (dv/dt [m/s^2], dC/dt) for measured rate/force, biases and the
    x, y gyros' misalignment to z (``mis``: their sensitivity to the z rate)."""
    rm, rn = earth.radii(lat)
    wie = np.array([earth.OMEGA_E * math.cos(lat), 0.0, -earth.OMEGA_E * math.sin(lat)])
    wen = np.array([v[1] / (rn + h), -v[0] / (rm + h), -v[1] * math.tan(lat) / (rn + h)])
    f = C @ (f_meas - ba)
    vdot = f + np.array([0, 0, earth.gravity(lat, h)]) - np.cross(2 * wie + wen, v)
    w = w_meas - bg - np.array([mis[0] * w_meas[2], mis[1] * w_meas[2], 0.0])
    cdot = C @ _skew(w) - _skew(wie + wen) @ C
    return vdot, cdot, wie, wen


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_error_dynamics_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    lat, h = 50.0 * DEG, 300.0
    v = np.array([12.0, -7.0, 0.3])
    C = Rotation.from_euler("ZYX", rng.uniform([-3, -0.2, -0.3], [3, 0.2, 0.3])).as_matrix()
    w_meas = rng.normal(0, 0.2, 3)
    f_meas = C.T @ np.array([0.5, -1.2, -9.8]) + rng.normal(0, 0.3, 3)
    bg, ba = rng.normal(0, 1e-5, 3), rng.normal(0, 1e-3, 3)
    mis = rng.normal(0, 1e-3, 2)
    vdot0, cdot0, wie, wen = _nominal_rates(lat, h, v, C, w_meas, f_meas, bg, ba, mis)
    F = array("f", [0.0] * (N * N))
    rows = tuple(tuple(r) for r in C)
    error_dynamics(F, interval(rows, tuple(C @ (f_meas - ba)), tuple(wie + wen), tuple(2 * wie + wen), 100.0, 300.0,
                               w_meas[2]))
    F = np.array(F, dtype=float).reshape(N, N)
    dt = 1e-4
    for col, eps in [(IV + k, 1e-2) for k in range(3)] + [(IA + k, 1e-5) for k in range(3)] + \
                    [(IBG + k, 1e-6) for k in range(3)] + [(IBA + k, 1e-3) for k in range(3)] + \
                    [(IMS + k, 1e-4) for k in range(2)]:
        d = np.zeros(N)
        d[col] = eps
        # the true state = estimate (+) error (docs/ekf.md conventions)
        v_t = v + d[IV:IV + 3]
        C_t = Rotation.from_rotvec(d[IA:IA + 3]).as_matrix() @ C
        bg_t, ba_t = bg + d[IBG:IBG + 3], ba + d[IBA:IBA + 3]
        vdot_t, cdot_t, _, _ = _nominal_rates(lat, h, v_t, C_t, w_meas, f_meas, bg_t, ba_t, mis + d[IMS:IMS + 2])
        dvdot = vdot_t - vdot0
        # attitude error after a short step of both attitudes, by the rotation between them
        C1 = C + cdot0 * dt
        C1t = C_t + cdot_t * dt
        phi1 = Rotation.from_matrix(_orth(C1t @ C1.T)).as_rotvec()
        dphidot = (phi1 - d[IA:IA + 3]) / dt
        pred = F @ d
        assert np.allclose(dvdot, pred[IV:IV + 3], atol=1e-6 * eps / 1e-3 + 1e-9, rtol=2e-3), (col, dvdot, pred[IV:IV + 3])
        assert np.allclose(dphidot, pred[IA:IA + 3], atol=2e-3 * eps + 1e-9, rtol=5e-3), (col, dphidot, pred[IA:IA + 3])
    assert np.all(F[IP:IP + 3, IV:IV + 3] == np.eye(3)) and np.allclose(np.diag(F)[IE:IE + 3], -0.01)


def test_error_dynamics_write_their_whole_pattern_so_a_reused_matrix_needs_no_clearing():
    """``error_dynamics`` writes the pattern only (the board's step skips clearing F): on a matrix
    that held another step's F, scaled as ``propagate`` leaves it, it gives the fresh matrix's F --
    and its non-zeros lie inside ``transition_pattern``."""
    from mcu_twin.nav.covariance import transition_pattern
    rng = np.random.default_rng(4)

    def args():
        C = Rotation.from_euler("ZYX", rng.uniform(-3, 3, 3)).as_matrix()
        return (tuple(tuple(r) for r in C), tuple(rng.normal(0, 5, 3)), tuple(rng.normal(0, 1e-4, 3)),
                tuple(rng.normal(0, 1e-4, 3)), 100.0, 300.0, rng.normal(0, 0.3))
    used = array("f", [0.0] * (N * N))
    error_dynamics(used, interval(*args()))
    for i in range(N * N):
        used[i] *= 0.1
    a = args()
    error_dynamics(used, interval(*a))
    fresh = array("f", [0.0] * (N * N))
    error_dynamics(fresh, interval(*a))
    assert list(used) == list(fresh)
    nzr = transition_pattern()
    assert all(fresh[i * N + j] == 0.0 for i in range(N) for j in range(N) if j not in nzr[i])


def _error_dynamics_blocks(F, c_nb, f_n, w_in, w_cor, tc_e, tc_m, w_z):
    """The error dynamics as written block by block before its table (``covariance.DYNAMICS``)."""
    def skew(r0, c0, v, s):
        F[r0 * N + c0 + 1] = -s * v[2]
        F[r0 * N + c0 + 2] = s * v[1]
        F[(r0 + 1) * N + c0] = s * v[2]
        F[(r0 + 1) * N + c0 + 2] = -s * v[0]
        F[(r0 + 2) * N + c0] = -s * v[1]
        F[(r0 + 2) * N + c0 + 1] = s * v[0]

    def block(r0, c0, s):
        for i in range(3):
            for j in range(3):
                F[(r0 + i) * N + c0 + j] = s * c_nb[i][j]
    for i in range(3):
        F[(IP + i) * N + IV + i] = 1.0
        F[(IE + i) * N + IE + i] = -1.0 / tc_e
    F[IM * N + IM] = -1.0 / tc_m
    skew(IV, IA, f_n, -1.0)
    skew(IV, IV, w_cor, -1.0)
    block(IV, IBA, -1.0)
    skew(IA, IA, w_in, -1.0)
    block(IA, IBG, -1.0)
    for i in range(3):
        F[(IA + i) * N + IMS] = -c_nb[i][0] * w_z
        F[(IA + i) * N + IMS + 1] = -c_nb[i][1] * w_z


def test_error_dynamics_from_its_table_are_the_blocks_bit_for_bit():
    """The table (one definition for the bytecode and the board's kernel) writes what the blocks
    wrote: every word, zeros of either sign among the inputs."""
    rng = np.random.default_rng(8)
    for k in range(40):
        C = Rotation.from_euler("ZYX", rng.uniform(-3, 3, 3)).as_matrix()
        if k % 10 == 9:
            C[0, 1], C[2, 0] = 0.0, -0.0
        a = (tuple(tuple(r) for r in C), tuple(rng.normal(0, 5, 3)), (rng.normal(0, 1e-4), -0.0, rng.normal(0, 1e-4)),
             tuple(rng.normal(0, 1e-4, 3)), float(rng.uniform(50, 500)), float(rng.uniform(50, 500)),
             0.0 if k % 7 == 0 else float(rng.normal(0, 0.3)))
        f_table, f_blocks = array("f", [0.0] * (N * N)), array("f", [0.0] * (N * N))
        error_dynamics(f_table, interval(*a))
        _error_dynamics_blocks(f_blocks, *a)
        assert f_table.tobytes() == f_blocks.tobytes(), k


def _orth(M):
    u, _, vt = np.linalg.svd(M)
    return u @ vt


def test_scalar_joseph_update_equals_the_matrix_form():
    e = Ekf(EkfParams(UnitConfig()))
    rng = np.random.default_rng(3)
    A = rng.normal(0, 1, (N, N))
    P0 = A @ A.T + N * np.eye(N)
    for i in range(N * N):
        e.P[i] = P0.flat[i]
    P0 = np.array(e.P, dtype=float).reshape(N, N)       # as stored in float32
    H = np.zeros(N)
    H[IA], H[IA + 2] = 0.3, 1.0
    R = 0.04
    assert cov.scalar_update(e.P, e.x, e.ph, e.k, 0.1, (IA, IA + 2), (0.3, 1.0), R, 25.0)
    S = H @ P0 @ H + R
    K = P0 @ H / S
    I_KH = np.eye(N) - np.outer(K, H)
    P_ref = I_KH @ P0 @ I_KH.T + R * np.outer(K, K)
    P1 = np.array(e.P, dtype=float).reshape(N, N)
    assert np.allclose(P1, P_ref, rtol=1e-4, atol=1e-4) and np.allclose(P1, P1.T)
    assert np.all(np.linalg.eigvalsh(P1) > 0)
    assert np.allclose(np.array(e.x), K * 0.1, atol=1e-6)


def test_gating_rejects_an_outlier():
    e = Ekf(EkfParams(UnitConfig()))
    for i in range(N):
        e.P[i * N + i] = 1.0
    assert not e._scalar(100.0, (IP,), (1.0,), 1.0, 0) and e.rejected == 1
    assert all(x == 0.0 for x in e.x)
    assert not cov.scalar_update(e.P, e.x, e.ph, e.k, 5.01, (IP,), (1.0,), 0.0, 25.0)     # just past 5 sigma
    assert cov.scalar_update(e.P, e.x, e.ph, e.k, 4.99, (IP,), (1.0,), 0.0, 25.0) and e.x[IP] != 0.0


def test_ekf_in_micropython(micropython):
    code = ("from mcu_twin.nav.ekf import Ekf, EkfParams\nfrom mcu_twin.config import UnitConfig\nimport math\ne = Ekf(EkfParams(UnitConfig()))\n"
            "e.init(0.0, 0.874, 0.2517, 300.0, 0.0, 0.0, 2.27, (0.0, 0.0, 0.0), (2.0, 2.0, 5.0), 0.05, (1e-3, 1e-3, 1e-2))\n"
            "for k in range(1, 101):\n    e.predict(k * 0.01, (0.0, 0.0, 0.01), (0.1, 0.0, -9.81))\n"
            "e.update_gps(0.95, 0.874 + 1e-7, 0.2517, 300.5)\n"
            "print('%.10f %.10f %.6f %.8f' % (e.nav.lat, e.nav.lon, e.nav.h, e.P[0]))")
    out = micropython.exec(code).split()
    g = {}
    import io, contextlib
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(code, g)
    ref = buf.getvalue().split()
    assert out[:3] == ref[:3] and abs(float(out[3]) - float(ref[3])) < 1e-6


def test_magnetometer_jacobian_includes_the_tilt_coupling():
    """Level, heading 0, field inclined 66.5 deg: a roll error moves the tilt-compensated heading by
    ~tan(I) times it (the field's vertical part leaks into east), which H must contain."""
    e = Ekf(EkfParams(UnitConfig()))
    e.init(0.0, 0.87, 0.25, 300.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 1.0, 0.1, (1e-3, 1e-3, 1e-3))
    inc = 66.5 * DEG
    m_b = (200.0, 0.0, 200.0 * math.tan(inc))
    captured = {}
    inner = e._scalar

    def spy(z, hidx, hval, r, src):
        captured["h"] = dict(zip(hidx, hval))
        return inner(z, hidx, hval, r, src)
    e._scalar = spy
    e.update_mag(m_b, 0.0, 0.01)
    h = captured["h"]
    assert h[IA + 2] == pytest.approx(1.0, abs=1e-4)                  # yaw error: one for one
    assert abs(h[IA]) == pytest.approx(math.tan(inc), rel=1e-3)       # roll error: tan(I)
    assert abs(h[IA + 1]) < 1e-4                                      # pitch at heading 0: no coupling
    assert heading_of(m_b, 0.0, 0.0) == 0.0


def test_magnetometer_jacobian_is_the_derivative_of_the_heading_it_predicts():
    """H (analytic: ``measurements.mag_heading``) against central differences of the model itself
    -- the heading through the estimated tilt of the field a true attitude (I + [phi x]) C would
    have made, m_b(phi) = C^T (I - [phi x]) C m_b -- on random attitudes and fields."""
    from mcu_twin.nav.attitude import quat_from_euler, quat_to_dcm
    from mcu_twin.nav.measurements import mag_heading
    from mcu_twin.nav.mechanisation import Mechanisation
    rng = np.random.default_rng(7)
    for _ in range(200):
        nav = Mechanisation()
        r, p, y = rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-3.1, 3.1)
        nav.set_q(quat_from_euler(r, p, y))
        m_b = rng.normal(0, 300, 3)
        z0, h = mag_heading(nav, m_b, 0.0)
        C = np.array(quat_to_dcm(nav.q))
        m_n = C @ m_b
        for k in range(3):
            d = np.zeros(3)
            d[k] = 1e-6
            zz = [heading_of(C.T @ (m_n - np.cross(s * d, m_n)), r, p) for s in (1.0, -1.0)]
            num = math.remainder(zz[0] - zz[1], 2 * math.pi) / 2e-6
            assert h[k] == pytest.approx(num, rel=1e-5, abs=1e-6), (k, h, num)


def _yaw_after_ramp(rate_of_t):
    """Yaw [rad] after 1 s of 100 Hz point samples of a body z rate (level, at rest, 50 deg N)."""
    e = Ekf(EkfParams(UnitConfig()))
    e.init(0.0, 50.0 * DEG, 14.0 * DEG, 300.0, 0.0, 0.0, 0.0, [0.0] * 3, 1.0, 0.05, (1e-4,) * 3)
    f = (0.0, 0.0, -earth.gravity(50.0 * DEG, 300.0))
    for k in range(0, 101):
        t = k / 100.0
        e.predict(t, (0.0, 0.0, rate_of_t(t)), f)
    return e.nav.euler()[2]


def test_attitude_integration_has_no_half_sample_lead():
    """A yaw rate ramping at 0.1 rad/s^2 from t = 0: the filter's yaw at t = 1 s is the integral,
    0.05 rad.  The rectangle rule with the newer sample leads by rate * dt / 2 = 5e-4 rad (a 5 ms
    time-tag error: in a turn that is twice the yaw sigma and broke the NEES bar)."""
    yaw = _yaw_after_ramp(lambda t: 0.1 * t) - _yaw_after_ramp(lambda t: 0.0)
    assert abs(yaw - 0.05) < 2e-6, yaw


def test_car_constraint_jacobian_matches_finite_differences():
    """measurements.nhc: H on velocity, attitude and mounting against the vehicle-frame velocity
    recomputed for a perturbed true state (C_true = (I + [phi x]) C, mu_true = mu + d_mu)."""
    from mcu_twin.nav import measurements
    from mcu_twin.nav.attitude import quat_from_euler
    from mcu_twin.nav.covariance import IBM
    from mcu_twin.nav.mechanisation import Mechanisation
    rng = np.random.default_rng(5)
    for _ in range(5):
        nav = Mechanisation()
        nav.set_q(quat_from_euler(*rng.uniform([-0.1, -0.1, -3], [0.1, 0.1, 3])))
        nav.v[0], nav.v[1], nav.v[2] = rng.normal(0, 8, 3)
        mount = list(rng.normal(0, 0.01, 2))

        def v_vehicle(C, v, mu):
            vb = C.T @ v
            return vb - np.cross([0.0, mu[0], mu[1]], vb)
        C = Rotation.from_quat([nav.q[1], nav.q[2], nav.q[3], nav.q[0]]).as_matrix()
        for k in (1, 2):
            z, hidx, hval = measurements.nhc(nav, mount, k)
            assert abs(z + v_vehicle(C, np.array(nav.v), mount)[k]) < 1e-9
            dx = np.zeros(N)
            dx[IV:IV + 3], dx[IA:IA + 3], dx[IBM:IBM + 2] = rng.normal(0, 1e-3, 3), rng.normal(0, 1e-5, 3), rng.normal(0, 1e-5, 2)
            phi = dx[IA:IA + 3]
            Ct = (np.eye(3) + np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])) @ C
            true = v_vehicle(Ct, np.array(nav.v) + dx[IV:IV + 3], np.array(mount) + dx[IBM:IBM + 2])[k]
            lin = -z + sum(h * dx[i] for i, h in zip(hidx, hval))
            assert abs(true - lin) < 2e-7, (k, true, lin)


def _tilt_after_turn(mis, gyro_xy_per_wz):
    """Roll, pitch [rad] after a 1 s turn at 0.5 rad/s (level, at rest, 50 deg N), the filter's
    misalignment estimate ``mis`` and the gyros' x, y reading ``gyro_xy_per_wz`` x the z rate."""
    e = Ekf(EkfParams(UnitConfig()))
    e.init(0.0, 50.0 * DEG, 14.0 * DEG, 300.0, 0.0, 0.0, 0.0, [0.0] * 3, 1.0, 0.05, (1e-4,) * 3)
    e.mis.m[0], e.mis.m[1] = mis
    f = (0.0, 0.0, -earth.gravity(50.0 * DEG, 300.0))
    wz = 0.5
    for k in range(0, 101):
        e.predict(k / 100.0, (gyro_xy_per_wz[0] * wz, gyro_xy_per_wz[1] * wz, wz), f)
    if e.mis.pending:                  # the last interval's compensation, as the next update would
        e._inject()
    r, p, _ = e.nav.euler()
    return r, p


def test_misalignment_estimate_compensates_the_turn_as_corrected_gyros_would():
    """The x and y gyros' misalignment to z (error states IMS): with an estimate m, the filter's
    attitude after a turn is that of gyros corrected by m w_z -- the compensation, applied per
    covariance interval into the nominal attitude, does what correcting every sample would (to
    1e-6 rad of a 1.5e-4 rad effect)."""
    m = (2e-4, -3e-4)
    est = _tilt_after_turn(m, m)               # misaligned gyros, the filter knowing m
    corrected = _tilt_after_turn((0.0, 0.0), (0.0, 0.0))      # the same gyros, corrected
    raw = _tilt_after_turn((0.0, 0.0), m)      # misaligned, not compensated
    assert max(abs(est[0] - corrected[0]), abs(est[1] - corrected[1])) < 1e-6, (est, corrected)
    assert max(abs(raw[0] - corrected[0]), abs(raw[1] - corrected[1])) > 5e-5, (raw, corrected)
