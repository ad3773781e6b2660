"""Strapdown mechanisation on WGS-84: the nominal navigation state both filters share (docs/ekf.md).

State in Python floats: ``t`` [s], ``lat``, ``lon`` [rad] (for the trigonometry), ``h``
[m], ``v`` (NED) [m/s], ``q`` (q_nb, Hamilton), gyro and accelerometer bias estimates ``bg``
[rad/s], ``ba`` [m/s^2].  ``step`` advances it with one IMU sample -- time, body rate [rad/s],
specific force [m/s^2], point values of the FIR-smoothed signals -- and keeps, for a covariance
propagation, the interval's ``dt``, the DCM ``c`` and the specific force in NED ``fn`` it used.
A short history of position and horizontal velocity (``HIST`` samples) lets a measurement of an
earlier epoch be compared with the state of that epoch (``position_at``, ``velocity_at``).

The position itself is ``plat``, ``plon``: latitude and longitude [deg] as two-floats
(``mcu_twin.twofloat``, issue 17) -- a float32 board resolves 0.4 m in a latitude and its 10 ms
steps are below that; ``lat``/``lon`` follow them.  A fix is compared in degrees
(``offset_at``), the output takes them as they are (``extrapolate``).
"""
import math
from array import array

from mcu_twin import twofloat
from mcu_twin.compat import const
from mcu_twin.nav import earth
from mcu_twin.nav.attitude import euler_from_quat, qmul, qnormalize, qrot, quat_from_euler, quat_to_dcm

HIST = const(128)          # nominal-state history: 1.28 s at 100 Hz
DEG = math.pi / 180.0
R2D = 180.0 / math.pi
# the error state's layout (docs/ekf.md): position, velocity, attitude, gyro bias, accelerometer bias
IP = const(0)
IV = const(3)
IA = const(6)
IBG = const(9)
IBA = const(12)
N_NAV = const(15)


class Mechanisation:
    def __init__(self):
        self.t = 0.0
        self.lat = self.lon = self.h = 0.0
        self.plat = [0.0, 0.0]              # [deg] two-floats: the position
        self.plon = [0.0, 0.0]
        self.xlat = [0.0, 0.0]              # [deg] ``extrapolate``'s results
        self.xlon = [0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.q = [1.0, 0.0, 0.0, 0.0]
        self.bg = [0.0, 0.0, 0.0]
        self.ba = [0.0, 0.0, 0.0]
        self.w_prev = [0.0, 0.0, 0.0]       # the previous IMU sample: body rate [rad/s], specific force [m/s^2]
        self.f_prev = [0.0, 0.0, 0.0]
        self.have_prev = False
        self.running = False
        self.c = None                       # the last step's C_nb (rows) and f_n [m/s^2]
        self.fn = None
        self.h_t = array("d", [0.0] * HIST)
        self.h_lat = array("d", [0.0] * HIST)     # [deg] the two-floats' high ...
        self.h_lon = array("d", [0.0] * HIST)
        self.h_lat_lo = array("d", [0.0] * HIST)  # ... and low parts
        self.h_lon_lo = array("d", [0.0] * HIST)
        self.h_h = array("d", [0.0] * HIST)
        self.h_vn = array("f", [0.0] * HIST)
        self.h_ve = array("f", [0.0] * HIST)
        self.h_i = 0
        self.h_n = 0

    def init(self, t, lat, lon, h, roll, pitch, yaw, bg):
        """Start at rest at time ``t`` [s] with the alignment's attitude [rad] and gyro bias [rad/s]."""
        self.t = t
        self.h = h
        self.set_position_deg(lat * R2D, 0.0, lon * R2D, 0.0)
        self.v = [0.0, 0.0, 0.0]
        self.q = quat_from_euler(roll, pitch, yaw)
        self.bg = list(bg)
        self.ba = [0.0, 0.0, 0.0]
        self.h_n = 0
        self.have_prev = False
        self.running = True
        self.push_history()

    def set_position_deg(self, lat_hi, lat_lo, lon_hi, lon_lo):
        """The position as two-floats [deg] (a fix's, on a float32 board to ~1e-14 deg)."""
        twofloat.set_pair(self.plat, lat_hi, lat_lo)
        twofloat.set_pair(self.plon, lon_hi, lon_lo)
        self._sync()

    def _sync(self):
        self.lat = (self.plat[0] + self.plat[1]) * DEG
        self.lon = (self.plon[0] + self.plon[1]) * DEG

    def step(self, t, w_b, f_b):
        """Advance to time ``t`` [s] with body rate ``w_b`` [rad/s] and specific force ``f_b`` [m/s^2];
        returns the interval [s] (0.0: a sample at the state's time, or the first one, only kept)."""
        dt = t - self.t
        if dt <= 0.0 or not self.have_prev:    # a sample at the filter's time (or the first one)
            self.keep_sample(w_b, f_b)         # starts the next interval
            if dt <= 0.0:
                return 0.0
        self.t = t
        lat, h, v = self.lat, self.h, self.v
        rm, rn, cl, wie, wen, g = earth.step_terms(lat, h, v[0], v[1])
        # the samples are point values at their times (FIR-smoothed): over [t_prev, t] the mean is
        # the trapezoid of the two (a rectangle with the newer one would lead by dt/2 -- 5 ms of yaw in a turn)
        wp, fp = self.w_prev, self.f_prev
        wx = 0.5 * (w_b[0] + wp[0]) - self.bg[0]
        wy = 0.5 * (w_b[1] + wp[1]) - self.bg[1]
        wz = 0.5 * (w_b[2] + wp[2]) - self.bg[2]
        fx = 0.5 * (f_b[0] + fp[0]) - self.ba[0]
        fy = 0.5 * (f_b[1] + fp[1]) - self.ba[1]
        fz = 0.5 * (f_b[2] + fp[2]) - self.ba[2]
        self.keep_sample(w_b, f_b)
        # the specific force in the mid-interval body frame: f + (theta x f) / 2, theta = w dt
        hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
        fx, fy, fz = fx + hy * fz - hz * fy, fy + hz * fx - hx * fz, fz + hx * fy - hy * fx
        c = quat_to_dcm(self.q)
        fn = (c[0][0] * fx + c[0][1] * fy + c[0][2] * fz,
              c[1][0] * fx + c[1][1] * fy + c[1][2] * fz,
              c[2][0] * fx + c[2][1] * fy + c[2][2] * fz)
        self.c, self.fn = c, fn
        cx = 2 * wie[0] + wen[0]
        cy = 2 * wie[1] + wen[1]
        cz = 2 * wie[2] + wen[2]
        an = fn[0] - (cy * v[2] - cz * v[1])
        ae = fn[1] - (cz * v[0] - cx * v[2])
        ad = fn[2] - (cx * v[1] - cy * v[0]) + g
        v_new = [v[0] + an * dt, v[1] + ae * dt, v[2] + ad * dt]
        # attitude: body rotation then navigation-frame rotation
        q = qmul(self.q, qrot(wx * dt, wy * dt, wz * dt))
        q = qmul(qrot(-(wie[0] + wen[0]) * dt, -(wie[1] + wen[1]) * dt, -(wie[2] + wen[2]) * dt), q)
        self.q = qnormalize(q)
        # position (trapezoid in velocity), in degrees as two-floats
        twofloat.add(self.plat, 0.5 * (v[0] + v_new[0]) / (rm + h) * dt * R2D)
        twofloat.add(self.plon, 0.5 * (v[1] + v_new[1]) / ((rn + h) * cl) * dt * R2D)
        self._sync()
        self.h = h - 0.5 * (v[2] + v_new[2]) * dt
        self.v = v_new
        self.push_history()
        return dt

    def keep_sample(self, w_b, f_b):
        """The sample that starts the next interval (the trapezoid's earlier end)."""
        for i in range(3):
            self.w_prev[i] = w_b[i]
            self.f_prev[i] = f_b[i]
        self.have_prev = True

    def correct(self, x):
        """Apply an error-state estimate ``x`` (its first 15 entries, the layout ``IP``..``IBA``:
        position [m] N/E/D, velocity [m/s], attitude error [rad] with C_true = (I + [phi x]) C,
        gyro and accelerometer bias errors)."""
        rm, rn = earth.radii(self.lat)
        twofloat.add(self.plat, x[IP] / (rm + self.h) * R2D)
        twofloat.add(self.plon, x[IP + 1] / ((rn + self.h) * math.cos(self.lat)) * R2D)
        self._sync()
        self.h -= x[IP + 2]
        for i in range(3):
            self.v[i] += x[IV + i]
            self.bg[i] += x[IBG + i]
            self.ba[i] += x[IBA + i]
        self.q = qnormalize(qmul(qrot(x[IA], x[IA + 1], x[IA + 2]), self.q))

    def rebase(self, shift_s):
        """Times counted from an origin ``shift_s`` [s] later: the state's and its history's."""
        self.t -= shift_s
        for i in range(self.h_n):
            j = (self.h_i - 1 - i) % HIST
            self.h_t[j] -= shift_s

    def push_history(self):
        i = self.h_i
        self.h_t[i] = self.t
        self.h_lat[i] = self.plat[0]
        self.h_lon[i] = self.plon[0]
        self.h_lat_lo[i] = self.plat[1]
        self.h_lon_lo[i] = self.plon[1]
        self.h_h[i] = self.h
        self.h_vn[i] = self.v[0]
        self.h_ve[i] = self.v[1]
        self.h_i = (i + 1) % HIST
        if self.h_n < HIST:
            self.h_n += 1

    def history_index(self, t):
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
        """Nominal (lat, lon [rad], h [m]) at an earlier time ``t`` (linear between history samples;
        for the trigonometry -- a fix is compared by ``offset_at``)."""
        r = self.history_index(t)
        if r is None:
            return self.lat, self.lon, self.h
        j, k, a = r
        la = self.h_lat[j] + self.h_lat_lo[j]
        lo = self.h_lon[j] + self.h_lon_lo[j]
        return ((la + a * ((self.h_lat[k] + self.h_lat_lo[k]) - la)) * DEG,
                (lo + a * ((self.h_lon[k] + self.h_lon_lo[k]) - lo)) * DEG,
                self.h_h[j] + a * (self.h_h[k] - self.h_h[j]))

    def offset_at(self, t, lat_hi, lat_lo, lon_hi, lon_lo):
        """(dlat, dlon) [deg]: a position (two-floats [deg]) less the nominal one at the earlier time
        ``t`` -- the differences taken in the high parts first, exact however coarse a float is."""
        r = self.history_index(t)
        if r is None:
            return twofloat.diff(self.plat, lat_hi, lat_lo) * -1.0, twofloat.diff(self.plon, lon_hi, lon_lo) * -1.0
        j, k, a = r
        hl, hll, ho, hol = self.h_lat, self.h_lat_lo, self.h_lon, self.h_lon_lo
        dla = (lat_hi - hl[j]) + (lat_lo - hll[j]) - a * ((hl[k] - hl[j]) + (hll[k] - hll[j]))
        dlo = (lon_hi - ho[j]) + (lon_lo - hol[j]) - a * ((ho[k] - ho[j]) + (hol[k] - hol[j]))
        return dla, dlo

    def velocity_at(self, t):
        """Nominal horizontal velocity (v_N, v_E) at an earlier time ``t``."""
        r = self.history_index(t)
        if r is None:
            return self.v[0], self.v[1]
        j, k, a = r
        return (self.h_vn[j] + a * (self.h_vn[k] - self.h_vn[j]),
                self.h_ve[j] + a * (self.h_ve[k] - self.h_ve[j]))

    def acceleration_at(self, t, span):
        """Nominal horizontal acceleration (a_N, a_E) [m/s^2] over the ``span`` [s] before ``t``."""
        vn, ve = self.velocity_at(t)
        pn, pe = self.velocity_at(t - span)
        return (vn - pn) / span, (ve - pe) / span

    def euler(self):
        """(roll, pitch, yaw) [rad], yaw in (-pi, pi]."""
        return euler_from_quat(self.q)

    def extrapolate(self, dt, w_b):
        """Position and attitude ``dt`` [s] ahead of the state with its velocity and the body rate
        ``w_b`` [rad/s] (the output at the output time, the state being at IMU time):
        (xlat, xlon [deg] two-floats (``self.xlat``/``xlon``, valid until the next call), h [m],
        roll, pitch, yaw [rad])."""
        rm, rn = earth.radii(self.lat)
        lat, lon = self.xlat, self.xlon
        lat[0], lat[1] = self.plat[0], self.plat[1]
        lon[0], lon[1] = self.plon[0], self.plon[1]
        twofloat.add(lat, self.v[0] * dt / (rm + self.h) * R2D)
        twofloat.add(lon, self.v[1] * dt / ((rn + self.h) * math.cos(self.lat)) * R2D)
        bg = self.bg
        q = qmul(self.q, qrot((w_b[0] - bg[0]) * dt, (w_b[1] - bg[1]) * dt, (w_b[2] - bg[2]) * dt))
        r, p, y = euler_from_quat(q)
        return lat, lon, self.h - self.v[2] * dt, r, p, y
