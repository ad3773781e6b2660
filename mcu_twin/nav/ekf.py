"""Error-state EKF for the navigation unit: equations in docs/ekf.md.

Nominal state in Python floats (lat/lon/h need double: SPEC 2); covariance and
all filter work in preallocated ``array('f')`` float32 buffers.  The error
state is x = [dp, dv, phi, db_g, db_a, e_gps] (18), NED, SI units.
Inputs are plain samples -- time, body rate [rad/s], specific force
[m/s^2] -- so the filter is not welded to CAN frames (ROADMAP).
"""
import math
from array import array

from mcu_twin.compat import const
from mcu_twin.nav import earth
from mcu_twin.nav.attitude import euler_from_quat, qmul as _qmul, qnormalize, qrot as _qrot, quat_from_euler, quat_to_dcm

N = const(18)
IP = const(0)
IV = const(3)
IA = const(6)
IBG = const(9)
IBA = const(12)
IE = const(15)
HIST = const(128)          # nominal-state history: 1.28 s at 100 Hz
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


def _skew_into(m, r0, c0, v, s):
    """Write s * [v x] into the 18x18 flat matrix m at block (r0, c0)."""
    m[r0 * N + c0 + 1] = -s * v[2]
    m[r0 * N + c0 + 2] = s * v[1]
    m[(r0 + 1) * N + c0] = s * v[2]
    m[(r0 + 1) * N + c0 + 2] = -s * v[0]
    m[(r0 + 2) * N + c0] = -s * v[1]
    m[(r0 + 2) * N + c0 + 1] = s * v[0]


def _block_into(m, r0, c0, c, s):
    for i in range(3):
        for j in range(3):
            m[(r0 + i) * N + c0 + j] = s * c[i][j]


def error_dynamics(F, c_nb, f_n, w_in, w_cor, tc_e):
    """Fill the continuous error-dynamics matrix F (18x18 flat) -- docs/ekf.md.

    c_nb: 3x3 (tuple of rows); f_n, w_in = w_ie + w_en, w_cor = 2 w_ie + w_en: NED 3-vectors.
    """
    for i in range(N * N):
        F[i] = 0.0
    for i in range(3):
        F[(IP + i) * N + IV + i] = 1.0
        F[(IE + i) * N + IE + i] = -1.0 / tc_e
    _skew_into(F, IV, IA, f_n, -1.0)           # -[f_n x]
    _skew_into(F, IV, IV, w_cor, -1.0)          # -(2 w_ie + w_en) x
    _block_into(F, IV, IBA, c_nb, -1.0)         # -C_nb
    _skew_into(F, IA, IA, w_in, -1.0)           # -[w_in x]
    _block_into(F, IA, IBG, c_nb, -1.0)         # -C_nb


def _mag_heading(m, roll, pitch):
    """Magnetic heading [rad] of body field ``m`` levelled with ``roll``, ``pitch``."""
    sr, cr, sp, cp = math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch)
    mn = m[0] * cp + (m[1] * sr + m[2] * cr) * sp
    me = m[1] * cr - m[2] * sr
    return math.atan2(-me, mn)


class Ekf:
    def __init__(self, params=None):
        self.p = params or EkfParams()
        self.P = array("f", [0.0] * (N * N))
        self.F = array("f", [0.0] * (N * N))
        self.A2 = array("f", [0.0] * (N * N))
        self.M = array("f", [0.0] * (N * N))
        self.x = array("f", [0.0] * N)
        self.ph = array("f", [0.0] * N)
        self.k = array("f", [0.0] * N)
        # sparsity of Phi = I + A + A^2/2 (fixed by the model): column indices per row
        self._pattern()
        self.lat = self.lon = self.h = 0.0
        self.v = [0.0, 0.0, 0.0]
        self.q = [1.0, 0.0, 0.0, 0.0]
        self.bg = [0.0, 0.0, 0.0]
        self.ba = [0.0, 0.0, 0.0]
        self.e_gps = [0.0, 0.0, 0.0]
        self.w_prev = [0.0, 0.0, 0.0]       # the previous IMU sample: body rate [rad/s], specific force [m/s^2]
        self.f_prev = [0.0, 0.0, 0.0]
        self.have_prev = False
        self.t = 0.0
        self.h_t = array("d", [0.0] * HIST)
        self.h_lat = array("d", [0.0] * HIST)
        self.h_lon = array("d", [0.0] * HIST)
        self.h_h = array("d", [0.0] * HIST)
        self.h_vn = array("f", [0.0] * HIST)
        self.h_ve = array("f", [0.0] * HIST)
        self.h_i = 0
        self.h_n = 0
        self._acc_T = 0.0
        self._acc_n = 0
        self._acc = [0.0] * 15          # sums: C_nb (9), f_n (3), nothing else
        self.gps_updates = 0
        self.heading_updates = 0
        self.speed_updates = 0
        self.rejected = 0
        self.last_innov = 0.0
        self.running = False

    def _pattern(self):
        nz = [[False] * N for _ in range(N)]
        for i in range(N):
            nz[i][i] = True
        blocks = ((IP, IV), (IV, IV), (IV, IA), (IV, IBA), (IA, IA), (IA, IBG), (IE, IE))
        a = [[False] * N for _ in range(N)]
        for r0, c0 in blocks:
            for i in range(3):
                for j in range(3):
                    a[r0 + i][c0 + j] = True
        for i in range(N):
            for j in range(N):
                if a[i][j]:
                    nz[i][j] = True
                else:
                    for k in range(N):
                        if a[i][k] and a[k][j]:
                            nz[i][j] = True
                            break
        self.nzr = [tuple(j for j in range(N) if nz[i][j]) for i in range(N)]

    # ------------------------------------------------------------------ start
    def init(self, t, lat, lon, h, roll, pitch, yaw, bg, sig_pos, sig_vel, sig_att, sig_bg, sig_ba):
        self.t = t
        self.lat, self.lon, self.h = lat, lon, h
        self.v = [0.0, 0.0, 0.0]
        self.q = quat_from_euler(roll, pitch, yaw)
        self.bg = list(bg)
        self.ba = [0.0, 0.0, 0.0]
        self.e_gps = [0.0, 0.0, 0.0]
        P = self.P
        for i in range(N * N):
            P[i] = 0.0
        diag = (sig_pos, sig_vel, sig_att, sig_bg, sig_ba, self.p.gps_sig_slow)
        for b in range(6):
            for i in range(3):
                s = diag[b][i] if isinstance(diag[b], (tuple, list)) else diag[b]
                P[(3 * b + i) * N + 3 * b + i] = s * s
        self.h_n = 0
        self._acc_T = 0.0
        self._acc_n = 0
        self.have_prev = False
        self.running = True
        self._push_history()

    # ------------------------------------------------------------------ prediction
    def predict(self, t, w_b, f_b):
        """Advance to time ``t`` [s] with body rate ``w_b`` [rad/s] and specific force ``f_b`` [m/s^2]."""
        dt = t - self.t
        if dt <= 0.0 or not self.have_prev:    # a sample at the filter's time (or the first one)
            self._keep_sample(w_b, f_b)        # starts the next interval
            if dt <= 0.0:
                return
        self.t = t
        lat, h, v = self.lat, self.h, self.v
        rm, rn = earth.radii(lat)
        sl, cl = math.sin(lat), math.cos(lat)
        om = earth.OMEGA_E
        wie = (om * cl, 0.0, -om * sl)
        wen = (v[1] / (rn + h), -v[0] / (rm + h), -v[1] * sl / cl / (rn + h))
        # the samples are point values at their times (FIR-smoothed): over [t_prev, t] the mean is
        # the trapezoid of the two (a rectangle with the newer one would lead by dt/2 -- 5 ms of yaw in a turn)
        wp, fp = self.w_prev, self.f_prev
        wx = 0.5 * (w_b[0] + wp[0]) - self.bg[0]
        wy = 0.5 * (w_b[1] + wp[1]) - self.bg[1]
        wz = 0.5 * (w_b[2] + wp[2]) - self.bg[2]
        fx = 0.5 * (f_b[0] + fp[0]) - self.ba[0]
        fy = 0.5 * (f_b[1] + fp[1]) - self.ba[1]
        fz = 0.5 * (f_b[2] + fp[2]) - self.ba[2]
        self._keep_sample(w_b, f_b)
        # the specific force in the mid-interval body frame: f + (theta x f) / 2, theta = w dt
        hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
        fx, fy, fz = fx + hy * fz - hz * fy, fy + hz * fx - hx * fz, fz + hx * fy - hy * fx
        c = quat_to_dcm(self.q)
        fn = (c[0][0] * fx + c[0][1] * fy + c[0][2] * fz,
              c[1][0] * fx + c[1][1] * fy + c[1][2] * fz,
              c[2][0] * fx + c[2][1] * fy + c[2][2] * fz)
        g = earth.gravity(lat, h)
        cx = 2 * wie[0] + wen[0]
        cy = 2 * wie[1] + wen[1]
        cz = 2 * wie[2] + wen[2]
        an = fn[0] - (cy * v[2] - cz * v[1])
        ae = fn[1] - (cz * v[0] - cx * v[2])
        ad = fn[2] - (cx * v[1] - cy * v[0]) + g
        v_new = [v[0] + an * dt, v[1] + ae * dt, v[2] + ad * dt]
        # attitude: body rotation then navigation-frame rotation
        q = _qmul(self.q, _qrot(wx * dt, wy * dt, wz * dt))
        q = _qmul(_qrot(-(wie[0] + wen[0]) * dt, -(wie[1] + wen[1]) * dt, -(wie[2] + wen[2]) * dt), q)
        self.q = qnormalize(q)
        # position (trapezoid in velocity)
        self.lat = lat + 0.5 * (v[0] + v_new[0]) / (rm + h) * dt
        self.lon += 0.5 * (v[1] + v_new[1]) / ((rn + h) * cl) * dt
        self.h = h - 0.5 * (v[2] + v_new[2]) * dt
        self.v = v_new
        # accumulate the quantities of F over the covariance interval
        acc = self._acc
        k = 0
        for i in range(3):
            for j in range(3):
                acc[k] += c[i][j] * dt
                k += 1
        acc[9] += fn[0] * dt
        acc[10] += fn[1] * dt
        acc[11] += fn[2] * dt
        self._acc_T += dt
        self._acc_n += 1
        self._push_history()
        if self._acc_n >= COV_STEPS:
            self._propagate()

    def _keep_sample(self, w_b, f_b):
        """The sample that starts the next interval (the trapezoid's earlier end)."""
        for i in range(3):
            self.w_prev[i] = w_b[i]
            self.f_prev[i] = f_b[i]
        self.have_prev = True

    def _push_history(self):
        i = self.h_i
        self.h_t[i] = self.t
        self.h_lat[i] = self.lat
        self.h_lon[i] = self.lon
        self.h_h[i] = self.h
        self.h_vn[i] = self.v[0]
        self.h_ve[i] = self.v[1]
        self.h_i = (i + 1) % HIST
        if self.h_n < HIST:
            self.h_n += 1

    def _history_index(self, t):
        """(j, k, a): history samples around time ``t`` and the weight of k; None for 'now'."""
        n = self.h_n
        newest = (self.h_i - 1) % HIST
        if n == 0 or t >= self.h_t[newest]:
            return None
        k = newest
        for _ in range(n - 1):
            j = (k - 1) % HIST
            if self.h_t[j] <= t:
                return j, k, (t - self.h_t[j]) / (self.h_t[k] - self.h_t[j])
            k = j
        return k, k, 0.0

    def position_at(self, t):
        """Nominal (lat, lon, h) at an earlier time ``t`` (linear between history samples)."""
        r = self._history_index(t)
        if r is None:
            return self.lat, self.lon, self.h
        j, k, a = r
        return (self.h_lat[j] + a * (self.h_lat[k] - self.h_lat[j]),
                self.h_lon[j] + a * (self.h_lon[k] - self.h_lon[j]),
                self.h_h[j] + a * (self.h_h[k] - self.h_h[j]))

    def velocity_at(self, t):
        """Nominal horizontal velocity (v_N, v_E) at an earlier time ``t``."""
        r = self._history_index(t)
        if r is None:
            return self.v[0], self.v[1]
        j, k, a = r
        return (self.h_vn[j] + a * (self.h_vn[k] - self.h_vn[j]),
                self.h_ve[j] + a * (self.h_ve[k] - self.h_ve[j]))

    def _propagate(self):
        T = self._acc_T
        if T <= 0.0:
            return
        acc = self._acc
        inv = 1.0 / T
        c = ((acc[0] * inv, acc[1] * inv, acc[2] * inv),
             (acc[3] * inv, acc[4] * inv, acc[5] * inv),
             (acc[6] * inv, acc[7] * inv, acc[8] * inv))
        fn = (acc[9] * inv, acc[10] * inv, acc[11] * inv)
        for i in range(15):
            acc[i] = 0.0
        self._acc_T = 0.0
        self._acc_n = 0
        lat, h, v = self.lat, self.h, self.v
        rm, rn = earth.radii(lat)
        om = earth.OMEGA_E
        wie = (om * math.cos(lat), 0.0, -om * math.sin(lat))
        wen = (v[1] / (rn + h), -v[0] / (rm + h), -v[1] * math.tan(lat) / (rn + h))
        w_in = (wie[0] + wen[0], wie[1] + wen[1], wie[2] + wen[2])
        w_cor = (2 * wie[0] + wen[0], 2 * wie[1] + wen[1], 2 * wie[2] + wen[2])
        F = self.F
        error_dynamics(F, c, fn, w_in, w_cor, self.p.gps_tc_slow)
        nzr = self.nzr
        # A = F T;  Phi = I + A + A^2/2, into A2 (sparse by pattern)
        A2 = self.A2
        for i in range(N * N):
            F[i] *= T
        for i in range(N):
            ri = i * N
            for j in nzr[i]:
                s = 0.0
                for k in nzr[i]:
                    a = F[ri + k]
                    if a != 0.0:
                        s += a * F[k * N + j]
                A2[ri + j] = F[ri + j] + 0.5 * s + (1.0 if i == j else 0.0)
        # M = Phi P
        P, M = self.P, self.M
        for i in range(N):
            ri = i * N
            row = nzr[i]
            for j in range(N):
                s = 0.0
                for k in row:
                    s += A2[ri + k] * P[k * N + j]
                M[ri + j] = s
        # P = M Phi^T (upper triangle, mirrored) + Q
        for i in range(N):
            ri = i * N
            for j in range(i, N):
                s = 0.0
                rj = j * N
                for k in nzr[j]:
                    s += M[ri + k] * A2[rj + k]
                P[ri + j] = s
                P[rj + i] = s
        p = self.p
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
        if self._acc_n:
            self._propagate()

    # ------------------------------------------------------------------ updates
    def _scalar(self, z, hidx, hval, r):
        """One scalar update z = H x + noise (H sparse: indices, values); False if gated out."""
        P, x, ph, k = self.P, self.x, self.ph, self.k
        nh = len(hidx)
        for i in range(N):
            s = 0.0
            ri = i * N
            for m in range(nh):
                s += P[ri + hidx[m]] * hval[m]
            ph[i] = s
        hph = 0.0
        hx = 0.0
        for m in range(nh):
            hph += hval[m] * ph[hidx[m]]
            hx += hval[m] * x[hidx[m]]
        s_inn = hph + r
        innov = z - hx
        self.last_innov = innov / math.sqrt(s_inn)
        if innov * innov > self.p.gate_sigma ** 2 * s_inn:
            self.rejected += 1
            return False
        for i in range(N):
            k[i] = ph[i] / s_inn
            x[i] += k[i] * innov
        # Joseph form for a scalar update: P - K PH^T - PH K^T + S K K^T (symmetric by construction)
        for i in range(N):
            ri = i * N
            ki = k[i]
            pi = ph[i]
            for j in range(i, N):
                val = P[ri + j] - ki * ph[j] - pi * k[j] + s_inn * ki * k[j]
                P[ri + j] = val
                P[j * N + i] = val
        return True

    def update_gps(self, t_fix, lat, lon, h, sig=None, dt_fix=0.2):
        """GPS position fix of time ``t_fix`` (lat/lon [rad], h ellipsoidal [m]); returns #accepted."""
        self.flush()
        la, lo, hh = self.position_at(t_fix)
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
        vn, ve = self.velocity_at(t_fix)
        s = math.sqrt(vn * vn + ve * ve)
        if s < 2.0:
            return False
        ok = self._scalar(speed - s, (IV, IV + 1), (vn / s, ve / s), sigma * sigma)
        self._inject()
        if ok:
            self.speed_updates += 1
        return ok

    def update_heading(self, psi_meas, sigma):
        """Magnetic (true) heading [rad] at the current state time."""
        self.flush()
        r, p_, y = self.euler()
        d = psi_meas - y
        d = math.atan2(math.sin(d), math.cos(d))
        tp = math.tan(p_)
        ok = self._scalar(d, (IA, IA + 1, IA + 2), (tp * math.cos(y), tp * math.sin(y), 1.0), sigma * sigma)
        self._inject()
        if ok:
            self.heading_updates += 1
        return ok

    def update_mag(self, m_b, declination, sigma):
        """Magnetometer field ``m_b`` (body): the heading it gives through the *estimated* tilt.

        z = psi_m(m_b, C) - psi(C).  Tilt errors reach psi_m amplified by ~tan(inclination), so
        H is the derivative of z with respect to all three attitude errors, by central
        differences with the field in NED taken from the measurement (m_n = C m_b) and
        m_b(phi) = C^T (I - [phi x]) m_n (docs/ekf.md)."""
        self.flush()
        c = quat_to_dcm(self.q)
        r, p_, y = self.euler()
        mn = [c[i][0] * m_b[0] + c[i][1] * m_b[1] + c[i][2] * m_b[2] for i in range(3)]
        z0 = _mag_heading(m_b, r, p_) + declination - y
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
                d = _mag_heading(mb, r, p_) - _mag_heading(m_b, r, p_)
                zz.append(math.atan2(math.sin(d), math.cos(d)))
            # z(phi) = psi_m(m_b(phi)) + D - psi(C): only the data move with the true attitude
            h[k] = (zz[0] - zz[1]) / (2 * eps)
        ok = self._scalar(z0, (IA, IA + 1, IA + 2), (h[0], h[1], h[2]), sigma * sigma)
        self._inject()
        if ok:
            self.heading_updates += 1
        return ok

    def _inject(self):
        x = self.x
        rm, rn = earth.radii(self.lat)
        self.lat += x[IP] / (rm + self.h)
        self.lon += x[IP + 1] / ((rn + self.h) * math.cos(self.lat))
        self.h -= x[IP + 2]
        for i in range(3):
            self.v[i] += x[IV + i]
            self.bg[i] += x[IBG + i]
            self.ba[i] += x[IBA + i]
            self.e_gps[i] += x[IE + i]
        self.q = qnormalize(_qmul(_qrot(x[IA], x[IA + 1], x[IA + 2]), self.q))
        for i in range(N):
            x[i] = 0.0

    # ------------------------------------------------------------------ outputs
    def euler(self):
        """(roll, pitch, yaw) [rad], yaw in (-pi, pi]."""
        return euler_from_quat(self.q)

    def sigma(self, i):
        """Standard deviation of error state ``i``."""
        return math.sqrt(max(0.0, self.P[i * N + i]))
