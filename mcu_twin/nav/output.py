"""The navigation unit's output values at the output time, in the order of its output layouts.

The filter lives at IMU time (the FIR's delay behind); position and attitude are brought
forward to the output time with the velocity and the latest body rate
(``Mechanisation.extrapolate``) by the newest sample's age on the unit's own clock.  Values: the thesis fields (SPEC 6.1: time [ms], the sensors in
wire units, LAT/LON [deg], ALT [m], velocity NED [m/s], roll/pitch/yaw [deg], yaw 0..360), then
-- for the extended layout -- the filter's standard deviations (only where it has a covariance:
position NED [m], velocity [m/s], attitude [deg]), the GPS course [deg] and the magnetic
heading [deg] (``serial_frames.layout_fields``).
"""
import math
import struct
from array import array

from mcu_twin.compat import float_array, ticks_diff
from mcu_twin.link.jsd_data import IMU_DELAY_S, TIME_FRAME_DELAY_S
from mcu_twin.nav.covariance import N
from mcu_twin.nav.mechanisation import IA, IP, IV, ST_XDT, ST_XE, ST_XH, ST_XLAT, ST_XLON, extrapolate_st
from mcu_twin.twofloat import FLOAT32

try:                                    # a Cortex-M4F board: the sigmas and the angles on its FPU
    from mcu_twin.nav.output_thumb import interval as _interval, sigmas as _sigmas
    from mcu_twin.nav.angles_thumb import angles as _euler
    from mcu_twin.dsp.scale_thumb import copy_pairs as _copy_pairs
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _euler = _sigmas = _copy_pairs = _interval = None

DEG = math.pi / 180.0
N1 = N + 1                      # the covariance's diagonal stride
I_LAT = 10                      # the values' LAT and LON
I_LON = 11
I_SIGMA = 19                    # the first standard deviation
# the sensors' values' places (``scale_thumb.copy_pairs``: count, then value index, sensor axis)
PAIRS_ACC = bytes((3, 1, 0, 2, 1, 3, 2))
PAIRS_GYR = bytes((3, 4, 0, 5, 1, 6, 2))
PAIRS_MAG = bytes((3, 7, 0, 8, 1, 9, 2))
# the extrapolation's results in the strapdown's ``st``: LAT, LON (their float32: the high parts) and ALT
# into the values, the two-floats into ``ll``; the velocity
PAIRS_POS = bytes((3, I_LAT, ST_XLAT, I_LON, ST_XLON, 12, ST_XH))
PAIRS_LL = bytes((4, 0, ST_XLAT, 1, ST_XLAT + 1, 2, ST_XLON, 3, ST_XLON + 1))
PAIRS_VEL = bytes((3, 13, 0, 14, 1, 15, 2))
# ``angles_thumb.angles``'s constants (its ``EK_*`` order): 0, 1, tan(pi/8), pi/4, pi/2, pi, Cephes'
# atanf coefficients (z^6 .. z^0 of atan(z) = z + z^3 p(z^2)), DEG (the bytecode's), 360, and the
# rests of pi/4, pi/2 and pi beyond their float32 -- as float32 words, each the correctly rounded
# value: a board's decimal parse and its ``math.pi`` are an ulp off (its pi is 3.1415925)
_EK = struct.unpack("<14f", bytes.fromhex("000000000000803fcd13d43edb0f493fdb0fc93fdb0f4940d1f0a43d851b0ebe"
                                          "5f924c3e2aaaaabe0000b4432ebdbbb22ebd3bb32ebdbbb3"))
EULER_K = _EK[:10] + (DEG,) + _EK[10:]
EULER_K_WORDS = array("f", EULER_K)     # the kernel's constants as it reads them (read only: shared)


class NavOutput:
    """The values in storage filled in place (issue 17: no list, no float object where a board's
    assembler can do without): ``ms`` the time [ms], ``f[1..n-1]`` the other values in the layouts'
    order (``f[0]`` unused), ``ll`` LAT and LON [deg] as two-floats (hi, lo, hi, lo: the extended
    layout's float64 fields, ``serial_frames.DataEncoder.encode_into``); ``f[10]``, ``f[11]``
    their float32 on a board, hi + lo where floats are double."""

    def __init__(self, sigmas):
        self.sigmas = sigmas
        self.n = 30 if sigmas else 21
        self.ms = 0
        self.f = float_array(self.n)
        self.ll = float_array(4)
        # the covariance's words of the nine sigmas (position, velocity, attitude) and the kernel's 0, DEG
        self.sig_src = array("H", [(b + i) * N1 for b in (IP, IV, IA) for i in range(3)])
        self.sig_k = array("f", [0.0, DEG])
        self.euler_k = EULER_K_WORDS
        self.time_k = array("f", [0.0, IMU_DELAY_S, TIME_FRAME_DELAY_S, 1000.0, 1e6])   # ``output_thumb.interval``'s

    def fill(self, up, epoch_ms, filt, d, mag_heading_deg):
        """The values now -- the unit's run time ``up`` (``uptime.Uptime``), the filter's time being
        in seconds after ``epoch_ms`` -- from filter ``filt`` and the JSD data ``d``."""
        n = filt.nav
        v = self.f
        g = d.gyr
        # how far the output time is ahead of the filter: any newer sample not yet filtered, plus the
        # newest sample's age on this unit's own clock (its receipt), its delay behind its JSD time
        # stamp and the time frame's transit -- never the two units' clocks against each other (they
        # start when each boots: a JN booted 5 s before its JSD extrapolated 5 s of motion, found
        # with ``tgins twin jn``)
        self.ms = up.ms
        if _copy_pairs is not None and n.kt is not None:
            # a board: the sensors' float32 copied, and the body rate the strapdown's input -- the
            # newest sample x DEG, which the JN scaled into it on the FPU (``Jn._step``); the interval
            # as below into the kernel's storage (``output_thumb.interval``: the same word)
            _copy_pairs(v, d.acc, PAIRS_ACC)
            _copy_pairs(v, g, PAIRS_GYR)
            _copy_pairs(v, d.mag, PAIRS_MAG)
            self.time_k[0] = n.t
            _interval(d.jsd_ms - epoch_ms, ticks_diff(d.now_us, d.last_rx_us), self.time_k, n.st)
            if FLOAT32 and extrapolate_st(n, None, n.w_in):
                # the extrapolation's results copied from the kernel's storage and the Euler angles
                # from its attitude on the FPU: no float object
                st = n.st
                _copy_pairs(self.ll, st, PAIRS_LL)
                _copy_pairs(v, st, PAIRS_POS)
                _copy_pairs(v, n.v, PAIRS_VEL)
                _euler(st, v, self.euler_k, ST_XE * 4)
                return self._rest(filt, d, mag_heading_deg)
            lat, lon, h, r, p_, y = n.extrapolate(n.st[ST_XDT], n.w_in)     # beyond the kernel's rotation series
        else:
            dt = d.imu_time(epoch_ms) - n.t + IMU_DELAY_S + TIME_FRAME_DELAY_S + d.age_s(d.last_rx_us)
            lat, lon, h, r, p_, y = n.extrapolate(dt, (g[0] * DEG, g[1] * DEG, g[2] * DEG))
            v[1], v[2], v[3] = d.acc
            v[4], v[5], v[6] = g
            v[7], v[8], v[9] = d.mag
        ll = self.ll
        ll[0], ll[1], ll[2], ll[3] = lat[0], lat[1], lon[0], lon[1]
        if FLOAT32:
            v[I_LAT], v[I_LON] = lat[0], lon[0]
        else:
            v[I_LAT] = lat[0] + lat[1]
            v[I_LON] = lon[0] + lon[1]
        v[12] = h
        v[13], v[14], v[15] = n.v
        self._angles(r, p_, y)
        return self._rest(filt, d, mag_heading_deg)

    def _angles(self, r, p_, y):
        """Roll, pitch, yaw [rad] into the values [deg], the yaw 0..360."""
        v = self.f
        v[16] = r / DEG
        v[17] = p_ / DEG
        v[18] = y / DEG % 360.0

    def _rest(self, filt, d, mag_heading_deg):
        """The sigmas (the extended layout), the GPS course and the magnetic heading [deg]."""
        v = self.f
        k = I_SIGMA
        if self.sigmas:
            P = filt.covariance()
            src = self.sig_src
            if _sigmas is not None:     # a board: the same operations on its FPU, no float object
                _sigmas(P, v, src, self.sig_k)
            else:                       # the filter's ``sigma(i)`` without a call each (~2 k on a board)
                sqrt = math.sqrt
                for i in range(6):
                    v[I_SIGMA + i] = sqrt(max(0.0, P[src[i]]))
                for i in range(6, 9):
                    v[I_SIGMA + i] = sqrt(max(0.0, P[src[i]])) / DEG
            k = I_SIGMA + 9
        v[k] = d.gps_course
        v[k + 1] = mag_heading_deg
        return self
