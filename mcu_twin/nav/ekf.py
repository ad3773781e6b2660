"""Error-state EKF of the navigation unit: equations in docs/ekf.md.

The nominal state is a ``Mechanisation`` (``nav``, double where SPEC 2 needs it); the error state
x = [dp, dv, phi, db_g, db_a, e_gps] (18, NED, SI) and its covariance live in preallocated
``array('f')`` float32 buffers, worked by the functions of ``nav.covariance``.  Inputs are
plain samples -- time, body rate [rad/s], specific force [m/s^2] -- so the filter is not welded
to CAN frames (ROADMAP).

The navigation-filter interface (``Ekf`` and ``cf.ComplementaryFilter``; the unit and the aiding
modules use only this): ``nav`` (the nominal state), ``init``, ``predict``, ``update_gps``,
``update_speed``, ``update_mag``, ``covariance()`` (the 18x18 flat P, or None for a filter without
one), ``sigma(i)``, and the counters ``gps_updates``, ``speed_updates``, ``heading_updates``,
``rejected``.
"""
import math
from array import array

from mcu_twin.compat import const
from mcu_twin.nav import covariance as cov, earth
from mcu_twin.nav.attitude import heading_of, quat_to_dcm
from mcu_twin.nav.covariance import IE, N
from mcu_twin.nav.mechanisation import IA, IBA, IBG, IP, IV, Mechanisation

COV_STEPS = const(10)      # covariance propagation every 10 IMU samples

DEG = math.pi / 180.0


class EkfParams:
    """Noise and model constants (docs/ekf.md); every one a default a parameters file may replace."""

    def __init__(self):
        self.q_g = (0.0648 * DEG / 60.0) ** 2          # gyro ARW^2 [rad^2/s]
        self.q_a = (0.012671 / 60.0) ** 2              # accelerometer VRW^2 [(m/s)^2/s]
        # gyro bias random walk [(rad/s)^2/s]: the DSP-3100's flicker (B = 0.347 deg/h) as the random
        # walk of equal Allan deviation at tau = 250 s, K = 0.664 B sqrt(3 / tau) = 0.025 deg/h/sqrt(s)
        self.q_bg = (0.025 * DEG / 3600.0) ** 2
        self.q_ba = (5e-6 * 9.80665) ** 2 / 30.0       # accelerometer bias random walk [(m/s^2)^2/s]
        self.gps_tc_slow = 100.0                       # [s]
        self.gps_sig_slow = (0.3, 0.3, 1.0)            # [m] N, E, D
        self.gps_sig_fast = (1.74, 1.74, 4.9)          # [m]
        self.gps_tc_fast = 1.0                         # [s]
        self.gate_sigma = 5.0


class Ekf:
    def __init__(self, params=None):
        self.p = params or EkfParams()
        self.nav = Mechanisation()
        self.P = array("f", [0.0] * (N * N))
        self.F = array("f", [0.0] * (N * N))
        self.A2 = array("f", [0.0] * (N * N))
        self.M = array("f", [0.0] * (N * N))
        self.x = array("f", [0.0] * N)
        self.ph = array("f", [0.0] * N)
        self.k = array("f", [0.0] * N)
        self.nzr = cov.transition_pattern()
        self.e_gps = [0.0, 0.0, 0.0]
        self.acc_T = 0.0                # the covariance interval so far [s], its steps, and the sums
        self.acc_n = 0                  # of C_nb (9) and f_n (3) over it
        self.acc = [0.0] * 12
        self.gps_updates = 0
        self.heading_updates = 0
        self.speed_updates = 0
        self.rejected = 0

    # ------------------------------------------------------------------ start
    def init(self, t, lat, lon, h, roll, pitch, yaw, bg, sig_pos, sig_vel, sig_att, sig_bg, sig_ba):
        """Start at time ``t`` [s] from the alignment; the sigmas (per axis, or one for all three) are
        the initial standard deviations of position [m], velocity [m/s], attitude [rad], gyro bias
        [rad/s] and accelerometer bias [m/s^2]."""
        self.nav.init(t, lat, lon, h, roll, pitch, yaw, bg)
        self.e_gps = [0.0, 0.0, 0.0]
        P = self.P
        for i in range(N * N):
            P[i] = 0.0
        diag = (sig_pos, sig_vel, sig_att, sig_bg, sig_ba, self.p.gps_sig_slow)
        for b in range(6):
            for i in range(3):
                s = diag[b][i] if isinstance(diag[b], (tuple, list)) else diag[b]
                P[(3 * b + i) * N + 3 * b + i] = s * s
        self.acc_T = 0.0
        self.acc_n = 0

    # ------------------------------------------------------------------ prediction
    def predict(self, t, w_b, f_b):
        """Advance to time ``t`` [s] with body rate ``w_b`` [rad/s] and specific force ``f_b`` [m/s^2]."""
        nav = self.nav
        dt = nav.step(t, w_b, f_b)
        if dt <= 0.0:
            return
        # accumulate the quantities of F over the covariance interval
        acc, c, fn = self.acc, nav.c, nav.fn
        k = 0
        for i in range(3):
            for j in range(3):
                acc[k] += c[i][j] * dt
                k += 1
        acc[9] += fn[0] * dt
        acc[10] += fn[1] * dt
        acc[11] += fn[2] * dt
        self.acc_T += dt
        self.acc_n += 1
        if self.acc_n >= COV_STEPS:
            self.propagate()

    def propagate(self):
        """The covariance over the accumulated interval, with the interval's mean C_nb and f_n."""
        T = self.acc_T
        if T <= 0.0:
            return
        acc = self.acc
        inv = 1.0 / T
        c = ((acc[0] * inv, acc[1] * inv, acc[2] * inv),
             (acc[3] * inv, acc[4] * inv, acc[5] * inv),
             (acc[6] * inv, acc[7] * inv, acc[8] * inv))
        fn = (acc[9] * inv, acc[10] * inv, acc[11] * inv)
        for i in range(12):
            acc[i] = 0.0
        self.acc_T = 0.0
        self.acc_n = 0
        nav = self.nav
        v = nav.v
        wie = earth.earth_rate_n(nav.lat)
        wen = earth.transport_rate_n(nav.lat, nav.h, v[0], v[1])
        w_in = (wie[0] + wen[0], wie[1] + wen[1], wie[2] + wen[2])
        w_cor = (2 * wie[0] + wen[0], 2 * wie[1] + wen[1], 2 * wie[2] + wen[2])
        F = self.F
        p = self.p
        cov.error_dynamics(F, c, fn, w_in, w_cor, p.gps_tc_slow)
        P = self.P
        cov.propagate(P, F, self.A2, self.M, self.nzr, T)
        phi_e = math.exp(-T / p.gps_tc_slow)
        for i in range(3):
            P[(IV + i) * N + IV + i] += p.q_a * T
            P[(IA + i) * N + IA + i] += p.q_g * T
            P[(IBG + i) * N + IBG + i] += p.q_bg * T
            P[(IBA + i) * N + IBA + i] += p.q_ba * T
            s = p.gps_sig_slow[i]
            P[(IE + i) * N + IE + i] += s * s * (1.0 - phi_e * phi_e)
            self.e_gps[i] *= phi_e

    def flush(self):
        """Propagate the covariance to the present (before a measurement)."""
        if self.acc_n:
            self.propagate()

    # ------------------------------------------------------------------ updates
    def _scalar(self, z, hidx, hval, r):
        """One scalar update z = H x + noise; False (counted) if gated out."""
        if cov.scalar_update(self.P, self.x, self.ph, self.k, z, hidx, hval, r, self.p.gate_sigma):
            return True
        self.rejected += 1
        return False

    def update_gps(self, t_fix, lat, lon, h, sig=None, dt_fix=0.2):
        """GPS position fix of time ``t_fix`` (lat/lon [rad], h ellipsoidal [m]); returns #accepted."""
        self.flush()
        la, lo, hh = self.nav.position_at(t_fix)
        rm, rn = earth.radii(la)
        z = ((lat - la) * (rm + hh) - self.e_gps[0],
             (lon - lo) * (rn + hh) * math.cos(la) - self.e_gps[1],
             -(h - hh) - self.e_gps[2])
        p = self.p
        rho = math.exp(-dt_fix / p.gps_tc_fast)
        infl = (1.0 + rho) / (1.0 - rho)
        ok = 0
        for i in range(3):
            s = (sig[i] if sig else p.gps_sig_fast[i])
            if self._scalar(z[i], (IP + i, IE + i), (1.0, 1.0), s * s * infl):
                ok += 1
        self._inject()
        if ok:
            self.gps_updates += 1
        return ok

    def update_speed(self, t_fix, speed, sigma):
        """GPS speed over ground [m/s] of time ``t_fix``: z = speed - |v_h|, H = [v_N, v_E] / |v_h|."""
        self.flush()
        vn, ve = self.nav.velocity_at(t_fix)
        s = math.sqrt(vn * vn + ve * ve)
        if s < 2.0:
            return False
        ok = self._scalar(speed - s, (IV, IV + 1), (vn / s, ve / s), sigma * sigma)
        self._inject()
        if ok:
            self.speed_updates += 1
        return ok

    def update_mag(self, m_b, declination, sigma):
        """Magnetometer field ``m_b`` (body): the heading it gives through the *estimated* tilt.

        z = psi_m(m_b, C) - psi(C).  Tilt errors reach psi_m amplified by ~tan(inclination), so
        H is the derivative of z with respect to all three attitude errors, by central
        differences with the field in NED taken from the measurement (m_n = C m_b) and
        m_b(phi) = C^T (I - [phi x]) m_n (docs/ekf.md)."""
        self.flush()
        c = quat_to_dcm(self.nav.q)
        r, p_, y = self.nav.euler()
        mn = [c[i][0] * m_b[0] + c[i][1] * m_b[1] + c[i][2] * m_b[2] for i in range(3)]
        z0 = heading_of(m_b, r, p_) + declination - y
        z0 = math.atan2(math.sin(z0), math.cos(z0))
        h = [0.0, 0.0, 0.0]
        eps = 1e-5
        for k in range(3):
            zz = []
            for sgn in (1.0, -1.0):
                ph = [0.0, 0.0, 0.0]
                ph[k] = sgn * eps
                # (I - [phi x]) m_n, then back into the body with the estimated attitude
                v = (mn[0] - (ph[1] * mn[2] - ph[2] * mn[1]),
                     mn[1] - (ph[2] * mn[0] - ph[0] * mn[2]),
                     mn[2] - (ph[0] * mn[1] - ph[1] * mn[0]))
                mb = [c[0][i] * v[0] + c[1][i] * v[1] + c[2][i] * v[2] for i in range(3)]
                d = heading_of(mb, r, p_) - heading_of(m_b, r, p_)
                zz.append(math.atan2(math.sin(d), math.cos(d)))
            # z(phi) = psi_m(m_b(phi)) + D - psi(C): only the data move with the true attitude
            h[k] = (zz[0] - zz[1]) / (2 * eps)
        ok = self._scalar(z0, (IA, IA + 1, IA + 2), (h[0], h[1], h[2]), sigma * sigma)
        self._inject()
        if ok:
            self.heading_updates += 1
        return ok

    def _inject(self):
        """The error-state estimate into the nominal state; x back to zero."""
        x = self.x
        self.nav.correct(x)
        for i in range(3):
            self.e_gps[i] += x[IE + i]
        for i in range(N):
            x[i] = 0.0

    # ------------------------------------------------------------------ outputs
    def covariance(self):
        """The error-state covariance (18x18 flat float32, docs/ekf.md order)."""
        return self.P

    def sigma(self, i):
        """Standard deviation of error state ``i``."""
        return math.sqrt(max(0.0, self.P[i * N + i]))
