"""What the navigation unit knows of the measurement unit: the newest of each quantity on CAN.

``JsdData.on_frame`` is the CAN receive callback (interrupt context: it only stores, and makes no
object -- issue 17): the inertial and magnetometer values' float32 bytes into their arrays, the
run time from its bytes, and every other frame (slow data, the float64 position) whole into a
queue; ``serve`` -- the main loop, before it reads anything here -- decodes the queue in the order
the frames came (``can_frames.FRAMES``).  The main loop reads the values and clears the flags it
serves.  Units are the wire units of SPEC 5.1: acceleration [g], rate [deg/s], field [mGauss], run
time [ms], GPS latitude/longitude [deg], altitude [m], speed [m/s].

The timing of the data (docs/ekf.md): the decimated IMU sample carries the JSD's run time of
sending in whole ms (0x14F); the sample itself is ``IMU_DELAY_S`` older -- the 51-tap FIR's
25 ms and the sensors' age -- so ``imu_time(epoch_ms)`` is its time on the unit's time axis,
in seconds after ``epoch_ms``.  Receipt times are ticks [us] (``compat.ticks_*``: they wrap).

A GPS fix is one epoch of several frames: its time (slow TYPE 1), latitude and longitude (our
lossless 0x152/0x153; the thesis' float32 slow TYPE 2/4 where a JSD does not send those), and
altitude (slow TYPE 8, a few cycles later).  ``gps_new`` is set when all four parts of one fix
have arrived, never with a part of the previous fix; a part that arrives twice before the fix is
complete starts the fix over (a frame of the old one was lost).  The fix's receipt time
``gps_rx_us`` is that of its longitude.
"""
from array import array

from mcu_twin.compat import const, ticks_diff
from mcu_twin.link import can_frames as cf

FIX_TIME = 1               # the parts of a GPS fix
FIX_LAT = 2
FIX_LON = 4
FIX_ALT = 8
FIX_ALL = 15

FIR_DELAY_S = 0.025        # [s] the JSD's 51-tap FIR at 1 kHz: (51 - 1) / 2 ms
# [s] the gyro sample a JSD tick uses is the DSP-3100's mean over its 1 ms period (centre 0.5 ms before
# its sample instant), received 0.29 ms later (5 bytes + idle at 230400 baud) and then waiting 0-1 ms
# (mean 0.5) for the tick; the accelerations are 1.0 ms old (read on the previous tick's DRDY)
SENSOR_AGE_S = 0.0013
# [s] IMU time = JSD run time (whole ms, the tick is on average 0.5 ms later) - FIR delay - sensor age
IMU_DELAY_S = FIR_DELAY_S + SENSOR_AGE_S - 0.0005
# [s] the time frame 0x14F arrives after the run time it carries: it ends the JSD's cycle, after the
# three inertial frames and a slow frame (SPEC 5.1), ~125 us each on the 1 Mbit/s bus with stuffing
TIME_FRAME_DELAY_S = 5 * 125e-6
# the frames ``serve`` decodes, queued: a 10 ms cycle brings one slow frame and, with a fix, the two
# float64 ones; the main loop serves the queue every pass (a pass late by 20 cycles loses frames:
# counted in ``frames_dropped``, and the fix they belonged to is started over)
QUEUE = const(64)


class JsdData:
    def __init__(self):
        self.now_us = 0                 # the unit's time [us], set by its main loop (receipt times)
        self.frames_rx = 0
        self.acc = array("f", [0.0, 0.0, 0.0])      # [g]
        self.gyr = array("f", [0.0, 0.0, 0.0])      # [deg/s]
        self.mag = array("f", [0.0, 0.0, 0.0])      # [mGauss]
        self.q = bytearray(8 * QUEUE)   # the queued frames' bytes, their ids and receipt ticks [us]
        self.q_id = [0] * QUEUE
        self.q_us = [0] * QUEUE
        self.q_head = self.q_n = 0
        self.frames_dropped = 0         # frames the full queue had no room for
        self.jsd_ms = -1                # JSD run time of the newest IMU sample [ms]
        self.new_sample = False
        self.last_rx_us = -1            # receipt of the newest time frame [us] (-1: none yet)
        self.have_mag = False
        self.mag_rx_us = 0
        self.mag_count = 0              # magnetometer samples since the aiding last took one
        self.gps_lat = self.gps_lon = None     # [deg] of the last complete fix
        self.gps_lat_lo = self.gps_lon_lo = 0.0   # [deg] their two-float remainders (a float32 board)
        self.gps_alt = 0.0              # [m] ellipsoidal
        self.gps_time = 0.0             # hhmmss.ss
        self.gps_new = False            # a complete fix not yet served
        self.gps_rx_us = 0
        self.fix = [0.0, 0.0, 0.0, 0.0]         # the fix being assembled: time, lat, lon, alt
        self.fix_lo = [0.0, 0.0, 0.0, 0.0]      # ... the two-float remainders of its lossless lat/lon
        self.fix_parts = 0
        self.fix_lossless = False       # its latitude/longitude came as float64
        self.fix_rx_us = 0
        self.fixes_dropped = 0          # incomplete fixes (a part lost)
        self.gps_speed = 0.0            # [m/s] over ground, slow TYPE 16
        self.speed_new = False
        self.gps_course = float("nan")  # [deg] the receiver's course over ground (TYPE 32), for display; NaN: none yet
        self.course_new = False         # a course (with the speed just before it) not yet served
        self.temp_c = [0.0, 0.0, 0.0]   # [degC] the accelerometers' internal temperatures, slow TYPE 121-123, 1 Hz
        self.temp_new = 0               # bit i: temp_c[i] not yet served

    def on_frame(self, can_id, data, n):
        """CAN receive callback: one frame into the store (no object made: ``can_frames.take_*``)."""
        self.frames_rx += 1
        if cf.LAYOUT.get(can_id) is None or n < 8:
            return
        if can_id == cf.ID_ACC_XY:
            cf.take_f(data, 0, self.acc, 0)
            cf.take_f(data, 1, self.acc, 1)
        elif can_id == cf.ID_ACC_Z_GYR_X:
            cf.take_f(data, 0, self.acc, 2)
            cf.take_f(data, 1, self.gyr, 0)
        elif can_id == cf.ID_GYR_YZ:
            cf.take_f(data, 0, self.gyr, 1)
            cf.take_f(data, 1, self.gyr, 2)
        elif can_id == cf.ID_TIME:
            self.jsd_ms = cf.take_time(data)
            self.new_sample = True
            self.last_rx_us = self.now_us
        elif can_id == cf.ID_MAG_XY:
            cf.take_f(data, 0, self.mag, 0)
            cf.take_f(data, 1, self.mag, 1)
        elif can_id == cf.ID_MAG_ZZ:
            cf.take_f(data, 0, self.mag, 2)
            self.have_mag = True
            self.mag_rx_us = self.now_us
            self.mag_count += 1
        elif self.q_n >= QUEUE:
            self.frames_dropped += 1
        else:
            k = self.q_head + self.q_n
            if k >= QUEUE:
                k -= QUEUE
            cf.take_frame(data, self.q, k)
            self.q_id[k] = can_id
            self.q_us[k] = self.now_us
            self.q_n += 1

    def serve(self):
        """The main loop's part of receiving: the queued frames decoded, in the order they came."""
        while self.q_n:
            k = self.q_head
            self._decode(self.q_id[k], cf.unpack(self.q_id[k], self.q, 8 * k), self.q_us[k])
            self.q_head = k + 1 if k + 1 < QUEUE else 0
            self.q_n -= 1

    def _decode(self, can_id, v, rx_us):
        if can_id == cf.ID_LAT_F64:
            self._fix_part(FIX_LAT, 1, v[0], True, v[1], rx_us)
        elif can_id == cf.ID_LON_F64:
            self._fix_part(FIX_LON, 2, v[0], True, v[1], rx_us)
        elif can_id == cf.ID_SLOW:
            t = v[0]
            if t == cf.SLOW_GPS_TIME:
                self._fix_part(FIX_TIME, 0, v[1], False, 0.0, rx_us)
            elif t == cf.SLOW_LAT and not self.fix_lossless:    # the thesis' float32 position, where
                self._fix_part(FIX_LAT, 1, v[1], False, 0.0, rx_us)   # no 0x152/0x153 came with this fix
            elif t == cf.SLOW_LON and not self.fix_lossless:
                self._fix_part(FIX_LON, 2, v[1], False, 0.0, rx_us)
            elif t == cf.SLOW_ALT:
                self._fix_part(FIX_ALT, 3, v[1], False, 0.0, rx_us)
            elif t == cf.SLOW_SPEED:
                self.gps_speed = v[1]
                self.speed_new = True
            elif t == cf.SLOW_COURSE:
                self.gps_course = v[1]
                self.course_new = True
            elif cf.SLOW_TEMP_X <= t <= cf.SLOW_TEMP_Z:
                i = int(t) - cf.SLOW_TEMP_X
                self.temp_c[i] = v[1]
                self.temp_new |= 1 << i

    def _fix_part(self, bit, k, value, lossless, lo, rx_us):
        if self.fix_parts & bit:                   # this fix already has it: a new fix began
            self.fixes_dropped += 1
            self.fix_parts = 0
            self.fix_lossless = False
        self.fix[k] = value
        self.fix_lo[k] = lo
        self.fix_parts |= bit
        if lossless:
            self.fix_lossless = True
        if bit == FIX_LON:
            self.fix_rx_us = rx_us
        if self.fix_parts == FIX_ALL:
            f = self.fix
            self.gps_time, self.gps_lat, self.gps_lon, self.gps_alt = f[0], f[1], f[2], f[3]
            self.gps_lat_lo, self.gps_lon_lo = self.fix_lo[1], self.fix_lo[2]
            self.gps_rx_us = self.fix_rx_us
            self.gps_new = True
            self.fix_parts = 0
            self.fix_lossless = False

    def imu_time(self, epoch_ms=0):
        """Time of the newest IMU sample on the unit's time axis [s after ``epoch_ms``]."""
        return (self.jsd_ms - epoch_ms) / 1000.0 - IMU_DELAY_S

    def age_s(self, rx_us):
        """How long before the unit's present [s] something received at tick ``rx_us`` [us] arrived."""
        return ticks_diff(self.now_us, rx_us) / 1e6
