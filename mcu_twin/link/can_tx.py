"""The measurement unit's CAN output (SPEC 5.1): one cycle of frames every 10 ms, slow data when new.

Every cycle: 0x14B-0x14D (the decimated IMU sample), one slow item on 0x14E (the first pending
of ``SLOW_ORDER``, each only when new), 0x14F (run time [ms] at sending), 0x150/0x151 (the
magnetometer), and our lossless 0x152/0x153 latitude/longitude when a fix is new.  CAN errors
stop transmission (``ok`` False, ``errors`` counted); every ``RETRY_MS`` one frame is tried
again (``retry``), and a frame received from the bus (e.g. the navigation unit's info request)
re-initialises CAN at once (``on_rx``).  IMU-only mode (no magnetometer) sends no GPS slow data.
The float frames go out of the arrays their values are in (``can_frames.ff_view``): nothing is
packed, and on a board no float object is made.
"""
from array import array

from mcu_twin import twofloat
from mcu_twin.compat import byte_view, const, float_array
from mcu_twin.drivers import nmea
from mcu_twin.link import can_frames as cf

try:                                    # a Cortex-M4F board: float32 words copied, not read (scale_thumb),
    from mcu_twin.dsp.scale_thumb import add as _add, copy as _copy, copy_pairs as _copy_pairs
    from mcu_twin.twofloat_thumb import f64_bits as _f64_bits        # ... the double's bits in registers
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _add = _copy = _copy_pairs = _f64_bits = None

SLOW_ORDER = (cf.SLOW_TEMP_X, cf.SLOW_TEMP_Y, cf.SLOW_TEMP_Z, cf.SLOW_GPS_TIME,
              cf.SLOW_LAT, cf.SLOW_LON, cf.SLOW_ALT, cf.SLOW_SPEED, cf.SLOW_STATUS, cf.SLOW_COURSE)
K_STATUS = const(8)            # index of SLOW_STATUS in SLOW_ORDER
_S_GPS = 0b1011111000          # the GPS items of SLOW_ORDER
_S_FIX = 0b0001111000          # time, latitude, longitude, altitude
_S_SPEED = 0b0010000000
_S_COURSE = 0b1000000000
RETRY_MS = const(100)
# a fix's values (``nmea.NmeaParser.v``) into the slow items (time, latitude, longitude) and the
# lossless frames' pairs: (count, then index in the destination, index in ``v``, ...)
_FIX_SLOW = bytes((3, 3, nmea.V_UTC, 4, nmea.V_LAT, 5, nmea.V_LON))
_FIX_POS = bytes((4, 0, nmea.V_LAT, 1, nmea.V_LAT_LO, 2, nmea.V_LON, 3, nmea.V_LON_LO))
_SPEED = bytes((1, 7, nmea.V_SPEED))
_SPEED_COURSE = bytes((2, 7, nmea.V_SPEED, 9, nmea.V_COURSE))


if _copy_pairs is None:
    def _copy_values(dst, src, pairs):
        """dst[i] = src[j] for the pairs of ``pairs`` (``_FIX_SLOW``); a board does it in one call."""
        for k in range(1, 2 * pairs[0], 2):
            dst[pairs[k]] = src[pairs[k + 1]]
else:
    _copy_values = _copy_pairs


class JsdCanTx:
    def __init__(self, can, out, mag=None):
        """``out``: the decimated sample (float32: acc x y z [g], rate x y z [deg/s]), ``mag``: the
        magnetometer [mGauss] (float32, 3; None: IMU-only) -- the arrays each cycle sends."""
        self.can = can
        self.imu_only = mag is None
        self.frame = bytearray(8)
        self.slow_val = array("f", [0.0] * len(SLOW_ORDER))
        self.v_out = (cf.ff_view(out, 0), cf.ff_view(out, 2), cf.ff_view(out, 4))
        self.v_mag_xy = None if mag is None else cf.ff_view(mag, 0)
        self.v_mag_z = None if mag is None else cf.f32_view(mag, 2)
        self.v_slow = [cf.f32_view(self.slow_val, k) for k in range(len(SLOW_ORDER))]
        self.slow_pending = 0
        # the lossless frames' latitude, longitude [deg] (hi, lo each): a double and 0 on a host,
        # a two-float on a float32 board (``twofloat``), sent from their bytes
        self.pos = float_array(4)
        self.v_pos = (byte_view(self.pos, 0, 8), byte_view(self.pos, 8, 8)) if twofloat.FLOAT32 else None
        self.f64_pending = False
        self.ok = True
        self.errors = 0
        self.last_error = 0
        self.retry_ms = 0
        self.cycles = 0
        self.cycles_skipped = 0
        self.frames_sent = 0
        can.on_error(self.on_error)
        can.on_rx(self.on_rx)

    # ------------------------------------------------------------------ interrupt context
    def on_error(self, code):
        self.ok = False
        self.errors += 1
        self.last_error = code

    def on_rx(self, can_id, data, n):
        if not self.ok:
            self.can.reinit()
            self.ok = True

    # ------------------------------------------------------------------ main loop
    def retry(self, now_ms):
        """After an error, try again every ``RETRY_MS`` (the next error stops it again)."""
        if not self.ok and now_ms - self.retry_ms >= RETRY_MS:
            self.retry_ms = now_ms
            self.ok = True

    def slow(self, k, value):
        """Slow item ``SLOW_ORDER[k]`` is new: ``value`` goes out in a coming cycle."""
        self.slow_val[k] = value
        self.slow_pending |= 1 << k

    def slow_from(self, k, arr, j):
        """``slow(k, arr[j])`` for a float32 array (on a board without making a float object)."""
        if _copy is None:
            self.slow_val[k] = arr[j]
        else:
            _copy(self.slow_val, k, arr, j)
        self.slow_pending |= 1 << k

    def gps_fix(self, v):
        """A new GPS fix from the receiver's numbers ``v`` (``nmea.NmeaParser.v``): time
        (hhmmss.ss), latitude, longitude [deg] (+ what a float32 board could not hold of them),
        ellipsoidal height [m] (above mean sea level + the geoid's separation)."""
        sv = self.slow_val
        _copy_values(sv, v, _FIX_SLOW)
        if _add is None:
            sv[6] = v[nmea.V_ALT] + v[nmea.V_SEP]
        else:
            _add(sv, 6, v, nmea.V_ALT | (nmea.V_SEP << 8))
        _copy_values(self.pos, v, _FIX_POS)
        self.f64_pending = True
        self.slow_pending |= _S_FIX

    def gps_speed(self, v, course_ok):
        """A new speed over ground [m/s] from the receiver's numbers ``v`` and, when the receiver
        gave one (``course_ok``), the course [deg]."""
        if course_ok:
            _copy_values(self.slow_val, v, _SPEED_COURSE)
            self.slow_pending |= _S_SPEED | _S_COURSE
        else:
            _copy_values(self.slow_val, v, _SPEED)
            self.slow_pending |= _S_SPEED

    def _pack_pos(self, f, k):
        """Frame 0x152 (k 0) or 0x153 (k 1): ``pos``'s latitude or longitude as a float64."""
        if self.v_pos is None:
            cf.pack_f64(f, self.pos[2 * k], self.pos[2 * k + 1])
        elif _f64_bits is not None:
            _f64_bits(f, self.v_pos[k])
        else:
            twofloat.pack_f64_bits(f, 0, self.v_pos[k])

    def send_cycle(self, run_ms):
        """One cycle: the decimated sample (the ``out`` array), the slow item, the run time
        ``run_ms`` [ms since power-up], the magnetometer (``mag``), the lossless position.  A frame
        counts as sent when the controller took it and no error came; after an error nothing more
        is sent (``on_error``).  The sends are written out, not a method each: on a board a call
        costs ~2 k instructions, a cycle has up to 9 frames (issue 17's 1 ms budget)."""
        self.cycles += 1
        if not self.ok:
            self.cycles_skipped += 1
            return
        can = self.can
        v = self.v_out
        if not (can.send(cf.ID_ACC_XY, v[0], 8) and self.ok):
            return
        n = 1
        if can.send(cf.ID_ACC_Z_GYR_X, v[1], 8) and self.ok:
            n += 1
        if self.ok and can.send(cf.ID_GYR_YZ, v[2], 8) and self.ok:
            n += 1
        f = self.frame
        pend = self.slow_pending
        if self.imu_only:
            pend &= ~_S_GPS
        if pend:
            k = 0
            while not (pend >> k) & 1:
                k += 1
            cf.pack_slow_view(f, SLOW_ORDER[k], self.v_slow[k])
            if self.ok and can.send(cf.ID_SLOW, f, 8) and self.ok:
                n += 1
                self.slow_pending &= ~(1 << k)
        cf.pack_time(f, run_ms)
        if self.ok and can.send(cf.ID_TIME, f, 8) and self.ok:
            n += 1
        if not self.imu_only:
            if self.ok and can.send(cf.ID_MAG_XY, self.v_mag_xy, 8) and self.ok:
                n += 1
            f[0:4] = self.v_mag_z
            f[4:8] = self.v_mag_z           # the thesis' layout: z twice
            if self.ok and can.send(cf.ID_MAG_ZZ, f, 8) and self.ok:
                n += 1
        if self.f64_pending:
            self._pack_pos(f, 0)
            if self.ok and can.send(cf.ID_LAT_F64, f, 8) and self.ok:
                n += 1
            self._pack_pos(f, 1)
            if self.ok and can.send(cf.ID_LON_F64, f, 8) and self.ok:
                n += 1
                self.f64_pending = False
        self.frames_sent += n
