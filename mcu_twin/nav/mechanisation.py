"""Strapdown mechanisation on WGS-84: the nominal navigation state both filters share (docs/ekf.md).

State: ``t`` [s], ``lat``, ``lon`` [rad] (for the trigonometry), ``h`` [m] as floats; ``v``
(NED) [m/s], ``q`` (q_nb, Hamilton), gyro and accelerometer bias estimates ``bg`` [rad/s],
``ba`` [m/s^2] in float storage changed in place (``compat.float_array``: float32 on a board,
where ``mechanisation_thumb.step`` does a step on the FPU without a float object, issue 17).
``step`` advances it with one IMU sample -- time, body rate [rad/s], specific force [m/s^2], point
values of the FIR-smoothed signals -- and keeps, for a covariance propagation, the interval's
``dt``, the DCM ``c`` (row-major) and the specific force in NED ``fn`` it used.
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
from mcu_twin.compat import byte_view, const, float_array
from mcu_twin.nav import earth
from mcu_twin.nav.attitude import QC1, QC2, QC3, QROT_SERIES_A2, QS1, QS2, QS3, dcm_into, euler_from_entries
from mcu_twin.nav.attitude import euler_from_quat, qmul, qnormalize, qrot, quat_from_euler

try:                                    # a Cortex-M4F board: the strapdown on its FPU (mechanisation_thumb)
    from mcu_twin.nav import mechanisation_thumb as _thumb
    from mcu_twin.nav.earth_thumb import terms as _earth
    from mcu_twin.dsp.scale_thumb import copy_pairs as _copy_pairs
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _thumb = _earth = _copy_pairs = None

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
TERMS_STEPS = const(10)    # the Earth's terms renewed every 10 steps (``earth_terms``)
# ``et``: the Earth's terms
ET_RM = const(0)
ET_RN = const(1)
ET_CL = const(2)
ET_G = const(3)
ET_COR = const(4)          # 2 w_ie + w_en
ET_ROT = const(7)          # w_ie + w_en
ET_N = const(10)
# ``st``: the kernel's scalars (``mechanisation_thumb.step`` reads them at these offsets)
ST_DT = const(0)
ST_H = const(1)
ST_T = const(2)
ST_K = const(3)            # ST_CONSTANTS from here, then the kernel's scratch
ST_CONSTANTS = (0.5, 1.0, 2.0, R2D, QROT_SERIES_A2, QC1, QC2, QC3, QS1, QS2, QS3, DEG)
ST_LAT = const(40)         # the kernel's lat, lon [rad] (``_sync``'s)
ST_LON = const(41)
ST_CR = const(56)          # the correction's (``correct``): R_M, R_N, cos(lat) in
ST_XDT = const(56)         # the extrapolation's (``extrapolate``): dt, the body rate (3) in,
ST_XW = const(57)
ST_XLAT = const(60)        # lat, lon [deg] two-floats, h, the Euler angles' five C_nb entries out
ST_XLON = const(62)
ST_XH = const(64)
ST_XE = const(65)
ST_N = const(70)
PAIRS_XW = bytes((3, ST_XW, 0, ST_XW + 1, 1, ST_XW + 2, 2))     # the body rate into st (``scale_thumb.copy_pairs``)


class Mechanisation:
    def __init__(self):
        self.t = 0.0
        self.lat = self.lon = self.h = 0.0
        self.plat = float_array(2)          # [deg] two-floats: the position
        self.plon = float_array(2)
        self.xlat = [0.0, 0.0]              # [deg] ``extrapolate``'s results
        self.xlon = [0.0, 0.0]
        # the state in float storage, changed in place (a board's kernel writes it: no object a step)
        self.v = float_array(3)
        self.q = float_array(4)
        self.q[0] = 1.0
        self.bg = float_array(3)
        self.ba = float_array(3)
        self.w_prev = float_array(3)        # the previous IMU sample: body rate [rad/s], specific force [m/s^2]
        self.f_prev = float_array(3)
        self.w_in = float_array(3)          # this step's sample, copied for the kernel
        self.f_in = float_array(3)
        self.have_prev = False
        self.running = False
        self.c = float_array(9)             # the last step's C_nb (row-major) and f_n [m/s^2]
        self.fn = float_array(3)
        # the Earth's terms (``earth_terms``, every TERMS_STEPS steps): R_M, R_N [m], cos(lat), g [m/s^2],
        # 2 w_ie + w_en (Coriolis), w_ie + w_en (the frame's rotation) [rad/s]
        self.et = float_array(ET_N)
        self.et_age = 0
        self.st = float_array(ST_N)         # the kernel's scalars: dt, h, t, its constants, scratch
        for i in range(len(ST_CONSTANTS)):
            self.st[ST_K + i] = ST_CONSTANTS[i]
        self.h_t = float_array(HIST)
        self.h_lat = float_array(HIST)      # [deg] the two-floats' high ...
        self.h_lon = float_array(HIST)
        self.h_lat_lo = float_array(HIST)   # ... and low parts
        self.h_lon_lo = float_array(HIST)
        self.h_h = float_array(HIST)
        self.h_vn = array("f", [0.0] * HIST)
        self.h_ve = array("f", [0.0] * HIST)
        self.h_i = 0
        self.h_n = 0
        self.kt = self.etab = None          # a board: the kernels' argument tables (``board_tables``)
        if _thumb:
            board_tables(self)

    def init(self, t, lat, lon, h, roll, pitch, yaw, bg):
        """Start at rest at time ``t`` [s] with the alignment's attitude [rad] and gyro bias [rad/s]."""
        self.t = t
        self.h = h
        self.set_position_deg(lat * R2D, 0.0, lon * R2D, 0.0)
        self.set_q(quat_from_euler(roll, pitch, yaw))
        for i in range(3):
            self.v[i] = 0.0
            self.bg[i] = bg[i]
            self.ba[i] = 0.0
        self.h_n = 0
        self.earth_terms()                  # for an output before the first step (renewed at it)
        self.et_age = 0
        self.have_prev = False
        self.running = True
        self.push_history()

    def set_q(self, q):
        """The attitude q_nb (a 4-sequence), copied into the state."""
        for i in range(4):
            self.q[i] = q[i]

    def set_position_deg(self, lat_hi, lat_lo, lon_hi, lon_lo):
        """The position as two-floats [deg] (a fix's, on a float32 board to ~1e-14 deg)."""
        twofloat.set_pair(self.plat, lat_hi, lat_lo)
        twofloat.set_pair(self.plon, lon_hi, lon_lo)
        self._sync()

    def _sync(self):
        self.lat = (self.plat[0] + self.plat[1]) * DEG
        self.lon = (self.plon[0] + self.plon[1]) * DEG

    def earth_terms(self, et=None):
        """The Earth's terms (``ET_*``) at the present position and velocity into ``et`` (None: the
        strapdown's, every TERMS_STEPS steps: in 0.1 s a car moves them by less than a float32 resolves
        of them, and they take the sines and roots); on a board by ``earth_thumb.terms``."""
        et = self.et if et is None else et
        if self.etab is not None:
            self.ein[0], self.ein[1] = self.lat, self.h
            _earth(self.etab, et, ET_N)
            return
        v = self.v
        rm, rn, cl, wie, wen, g = earth.step_terms(self.lat, self.h, v[0], v[1])
        et[ET_RM], et[ET_RN], et[ET_CL], et[ET_G] = rm, rn, cl, g
        for i in range(3):
            et[ET_COR + i] = 2 * wie[i] + wen[i]
            et[ET_ROT + i] = wie[i] + wen[i]

    def step(self, t, w_b, f_b):
        """Advance to time ``t`` [s] with body rate ``w_b`` [rad/s] and specific force ``f_b`` [m/s^2];
        returns the interval [s] (0.0: a sample at the state's time, or the first one, only kept)."""
        dt = t - self.t
        if dt <= 0.0 or not self.have_prev:    # a sample at the filter's time (or the first one)
            self.keep_sample(w_b, f_b)         # starts the next interval
            if dt <= 0.0:
                return 0.0
        if self.et_age == 0:
            self.earth_terms()
        self.et_age = self.et_age + 1 if self.et_age < TERMS_STEPS - 1 else 0
        self.t = t
        kt = self.kt
        if kt is not None:
            st = self.st
            st[ST_DT], st[ST_H], st[ST_T] = dt, self.h, t
            if w_b is not self.w_in:            # (the JN's board path scales the sample into them)
                for i in range(3):
                    self.w_in[i] = w_b[i]
                    self.f_in[i] = f_b[i]
            if _thumb.step(kt, self.h_i * 4, 0):  # 0: a rotation beyond the series (the bytecode below)
                self.h = st[ST_H]
                self.lat, self.lon = st[ST_LAT], st[ST_LON]
                self._history_advanced()
                return dt
        advance(self, dt, w_b, f_b)
        self._sync()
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
        gyro and accelerometer bias errors); on a board with ``x`` a float32 array, the arithmetic
        on its FPU (``mechanisation_thumb``, the same operations)."""
        if self.kt is not None and isinstance(x, array) and _fpu_correct(self, x):
            return
        rm, rn = earth.radii(self.lat)
        twofloat.add(self.plat, x[IP] / (rm + self.h) * R2D)
        twofloat.add(self.plon, x[IP + 1] / ((rn + self.h) * math.cos(self.lat)) * R2D)
        self._sync()
        self.h -= x[IP + 2]
        for i in range(3):
            self.v[i] += x[IV + i]
            self.bg[i] += x[IBG + i]
            self.ba[i] += x[IBA + i]
        self.set_q(qnormalize(qmul(qrot(x[IA], x[IA + 1], x[IA + 2]), self.q)))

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
        self._history_advanced()

    def _history_advanced(self):
        """The sample at ``h_i`` written (``push_history`` or the kernel): the ring moves on."""
        self.h_i = (self.h_i + 1) % HIST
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
        hl, hll = self.h_lat, self.h_lat_lo         # (pairs: no tuple on MicroPython)
        ho, hol = self.h_lon, self.h_lon_lo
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
        if self.kt is not None:         # a board: the arithmetic on its FPU, the same operations
            r = _fpu_extrapolate(self, dt, w_b)
            if r:
                return r
        lat, lon = self.xlat, self.xlon
        et = self.et                    # the radii and cos(lat) of the Earth's terms (<= 90 ms old)
        lat[0], lat[1] = self.plat[0], self.plat[1]
        lon[0], lon[1] = self.plon[0], self.plon[1]
        twofloat.add(lat, self.v[0] * dt / (et[ET_RM] + self.h) * R2D)
        twofloat.add(lon, self.v[1] * dt / ((et[ET_RN] + self.h) * et[ET_CL]) * R2D)
        bg = self.bg
        q = qmul(self.q, qrot((w_b[0] - bg[0]) * dt, (w_b[1] - bg[1]) * dt, (w_b[2] - bg[2]) * dt))
        r, p, y = euler_from_quat(q)
        return lat, lon, self.h - self.v[2] * dt, r, p, y


def extrapolate_st(m, dt, w_b):
    """A board: ``m.extrapolate`` on its FPU (``mechanisation_thumb.step(kt, -1, 0)``: the bytecode's
    operations), its results left in ``m.st`` (``ST_XLAT`` .. ``ST_XE`` + 4); False beyond the
    rotation's series (the bytecode's then).  ``w_b``: a float32 array (copied without a float object);
    ``dt`` None: the interval is in ``st[ST_XDT]`` already (``output_thumb.interval``)."""
    st = m.st
    if dt is not None:
        st[ST_XDT] = dt
    st[ST_H] = m.h
    if isinstance(w_b, array):
        _copy_pairs(st, w_b, PAIRS_XW)
    else:
        st[ST_XW], st[ST_XW + 1], st[ST_XW + 2] = w_b
    return _thumb.step(m.kt, -1, 0)


def _fpu_extrapolate(m, dt, w_b):
    """``m.extrapolate`` on a board's FPU (``extrapolate_st``): its results, or None beyond the
    rotation's series (the bytecode's then)."""
    if not extrapolate_st(m, dt, w_b):
        return None
    st = m.st
    lat, lon = m.xlat, m.xlon
    lat[0], lat[1], lon[0], lon[1] = st[ST_XLAT], st[ST_XLAT + 1], st[ST_XLON], st[ST_XLON + 1]
    return (lat, lon, st[ST_XH]) + euler_from_entries(st[ST_XE], st[ST_XE + 1], st[ST_XE + 2], st[ST_XE + 3],
                                                      st[ST_XE + 4])


def board_tables(m):
    """A board's kernels' argument tables for ``m`` (their arrays live, unresized, with it): the
    strapdown's (``kt``; ``kt_src`` the history's sources) and the Earth's terms' (``etab``: the
    latitude and height in ``ein``, the constants ``earth.THUMB_K``; ``st_cr`` the correction's
    radii and cos(lat) in ``st``)."""
    m.kt_src = _thumb.history_sources(m.st, m.plat, m.plon, m.v)
    m.kt = _thumb.table(m.st, m.w_in, m.f_in, m.w_prev, m.f_prev, m.bg, m.ba, m.v, m.q, m.c, m.fn, m.plat, m.plon,
                        m.et, m.h_t, m.h_lat, m.h_lon, m.h_lat_lo, m.h_lon_lo, m.h_h, m.h_vn, m.h_ve,
                        _thumb.DCM_PROGRAM, m.kt_src)
    m.ein, m.ek = float_array(2), array("f", earth.THUMB_K)
    m.etab = _thumb.table(m.ein, m.v, m.ek)
    m.st_cr = byte_view(m.st, ST_CR * 4, 12)


def _fpu_correct(m, x):
    """``m.correct(x)`` on a board's FPU (``mechanisation_thumb.step(kt, -2, x)``, ``x`` float32; the
    radii and cos(lat) by ``earth_thumb.terms``): False beyond the rotation's series (nothing changed)."""
    st = m.st
    m.ein[0], m.ein[1] = m.lat, m.h
    _earth(m.etab, m.st_cr, 3)
    st[ST_H] = m.h
    if not _thumb.step(m.kt, -2, x):
        return False
    m.h = st[ST_H]
    m.lat, m.lon = st[ST_LAT], st[ST_LON]
    return True


def advance(m, dt, w_b, f_b):
    """``m`` (a ``Mechanisation``) by the strapdown over ``dt`` [s]: ``step``'s arithmetic in bytecode (a
    board's ``mechanisation_thumb.step`` does the same operations in the same order, float32 as the
    bytecode rounds them)."""
    et, v, q, c, fn = m.et, m.v, m.q, m.c, m.fn
    h = m.h
    # the samples are point values at their times (FIR-smoothed): over [t_prev, t] the mean is
    # the trapezoid of the two (a rectangle with the newer one would lead by dt/2 -- 5 ms of yaw in a turn)
    wp, fp, bg, ba = m.w_prev, m.f_prev, m.bg, m.ba
    wx = 0.5 * (w_b[0] + wp[0]) - bg[0]
    wy = 0.5 * (w_b[1] + wp[1]) - bg[1]
    wz = 0.5 * (w_b[2] + wp[2]) - bg[2]
    fx = 0.5 * (f_b[0] + fp[0]) - ba[0]
    fy = 0.5 * (f_b[1] + fp[1]) - ba[1]
    fz = 0.5 * (f_b[2] + fp[2]) - ba[2]
    m.keep_sample(w_b, f_b)
    # the specific force in the mid-interval body frame: f + (theta x f) / 2, theta = w dt
    hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
    fx, fy, fz = fx + hy * fz - hz * fy, fy + hz * fx - hx * fz, fz + hx * fy - hy * fx
    dcm_into(q, c)
    for i in range(3):
        fn[i] = c[3 * i] * fx + c[3 * i + 1] * fy + c[3 * i + 2] * fz
    cx, cy, cz = et[ET_COR], et[ET_COR + 1], et[ET_COR + 2]
    v0, v1, v2 = v[0], v[1], v[2]
    n0 = v0 + (fn[0] - (cy * v2 - cz * v1)) * dt
    n1 = v1 + (fn[1] - (cz * v0 - cx * v2)) * dt
    n2 = v2 + (fn[2] - (cx * v1 - cy * v0) + et[ET_G]) * dt
    # attitude: body rotation then navigation-frame rotation
    a = qmul(q, qrot(wx * dt, wy * dt, wz * dt))
    m.set_q(qnormalize(qmul(qrot(-et[ET_ROT] * dt, -et[ET_ROT + 1] * dt, -et[ET_ROT + 2] * dt), a)))
    # position (trapezoid in velocity), in degrees as two-floats
    twofloat.add(m.plat, 0.5 * (v0 + n0) / (et[ET_RM] + h) * dt * R2D)
    twofloat.add(m.plon, 0.5 * (v1 + n1) / ((et[ET_RN] + h) * et[ET_CL]) * dt * R2D)
    m.h = h - 0.5 * (v2 + n2) * dt
    v[0], v[1], v[2] = n0, n1, n2
