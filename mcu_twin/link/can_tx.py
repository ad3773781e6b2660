"""The measurement unit's CAN output (SPEC 5.1): one cycle of frames every 10 ms, slow data when new.

Every cycle: 0x14B-0x14D (the decimated IMU sample), one slow item on 0x14E (the first pending
of ``SLOW_ORDER``, each only when new), 0x14F (run time [ms] at sending), 0x150/0x151 (the
magnetometer), and our lossless 0x152/0x153 latitude/longitude when a fix is new.  CAN errors
stop transmission (``ok`` False, ``errors`` counted); every ``RETRY_MS`` one frame is tried
again (``retry``), and a frame received from the bus (e.g. the navigation unit's info request)
re-initialises CAN at once (``on_rx``).  IMU-only mode sends no GPS slow data.
"""
from array import array

from mcu_twin.compat import const
from mcu_twin.link import can_frames as cf

SLOW_ORDER = (cf.SLOW_TEMP_X, cf.SLOW_TEMP_Y, cf.SLOW_TEMP_Z, cf.SLOW_GPS_TIME,
              cf.SLOW_LAT, cf.SLOW_LON, cf.SLOW_ALT, cf.SLOW_SPEED, cf.SLOW_STATUS, cf.SLOW_COURSE)
K_STATUS = const(8)            # index of SLOW_STATUS in SLOW_ORDER
_S_GPS = 0b1011111000          # the GPS items of SLOW_ORDER
_S_FIX = 0b0001111000          # time, latitude, longitude, altitude
_S_SPEED = 0b0010000000
_S_COURSE = 0b1000000000
RETRY_MS = const(100)


class JsdCanTx:
    def __init__(self, can, imu_only=False):
        self.can = can
        self.imu_only = imu_only
        self.frame = bytearray(8)
        self.slow_val = array("f", [0.0] * len(SLOW_ORDER))
        self.slow_pending = 0
        self.lat = 0.0                 # [deg] double: the lossless frames
        self.lon = 0.0
        self.lat_lo = self.lon_lo = 0.0     # [deg] their two-float remainders on a float32 board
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

    def gps_fix(self, utc_hhmmss, lat_deg, lon_deg, h_m, lat_lo=0.0, lon_lo=0.0):
        """A new GPS fix: time (hhmmss.ss), latitude, longitude [deg] (+ what a float32 board could
        not hold of them, ``lat_lo``/``lon_lo``), ellipsoidal height [m]."""
        sv = self.slow_val
        sv[3] = utc_hhmmss
        sv[4] = lat_deg
        sv[5] = lon_deg
        sv[6] = h_m
        self.lat = lat_deg
        self.lon = lon_deg
        self.lat_lo = lat_lo
        self.lon_lo = lon_lo
        self.f64_pending = True
        self.slow_pending |= _S_FIX

    def gps_speed(self, speed_mps, course_deg=None):
        """A new speed over ground [m/s] and, when the receiver gives one, the course [deg]."""
        self.slow_val[7] = speed_mps
        self.slow_pending |= _S_SPEED
        if course_deg is not None:
            self.slow_val[9] = course_deg
            self.slow_pending |= _S_COURSE

    def _send(self, can_id):
        if not self.ok:
            return False
        if self.can.send(can_id, self.frame, 8) and self.ok:
            self.frames_sent += 1
            return True
        return False

    def send_cycle(self, out, run_ms, mag):
        """One cycle: the decimated sample ``out`` (acc x y z [g], rate x y z [deg/s]), the slow item,
        the run time ``run_ms`` [ms since power-up], the magnetometer ``mag`` [mGauss] (None:
        IMU-only), the lossless position."""
        self.cycles += 1
        if not self.ok:
            self.cycles_skipped += 1
            return
        f = self.frame
        cf.pack_ff(f, out[0], out[1])
        if not self._send(cf.ID_ACC_XY):
            return
        cf.pack_ff(f, out[2], out[3])
        self._send(cf.ID_ACC_Z_GYR_X)
        cf.pack_ff(f, out[4], out[5])
        self._send(cf.ID_GYR_YZ)
        pend = self.slow_pending
        if self.imu_only:
            pend &= ~_S_GPS
        if pend:
            k = 0
            while not (pend >> k) & 1:
                k += 1
            cf.pack_slow(f, SLOW_ORDER[k], self.slow_val[k])
            if self._send(cf.ID_SLOW):
                self.slow_pending &= ~(1 << k)
        cf.pack_time(f, run_ms)
        self._send(cf.ID_TIME)
        if mag is not None:
            cf.pack_ff(f, mag[0], mag[1])
            self._send(cf.ID_MAG_XY)
            cf.pack_ff(f, mag[2], mag[2])
            self._send(cf.ID_MAG_ZZ)
        if self.f64_pending:
            cf.pack_f64(f, self.lat, self.lat_lo)
            self._send(cf.ID_LAT_F64)
            cf.pack_f64(f, self.lon, self.lon_lo)
            if self._send(cf.ID_LON_F64):
                self.f64_pending = False
