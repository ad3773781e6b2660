"""JN, the navigation unit: CAN in, alignment + EKF, framed serial out (SPEC.md 6).

Ports: ``can`` (receive: ``on_rx``), ``uart`` and ``vcp`` (the same protocol on
both: write, ``on_rx`` for host requests), ``systick`` (a Timer, 100 Hz).
Interrupt-like callbacks copy CAN frames into the unit's data structure;
``service(now_us)`` is one pass of the main loop.

* Status "Waiting for data of sensors" until CAN data flows; then the info
  message and "Start init 60 second"; after ``init_s`` of static data the
  alignment (nav/align.py) initialises the filter: "EKF start" (or "CF start").
* Every SysTick (10 ms): the newest inertial sample advances the filter (its
  time: JSD run time - 25 ms FIR delay - 0.8 ms sensor age net of the whole-ms
  time stamp, ``IMU_DELAY_S``); a new GPS fix (lossless 0x152/0x153 + altitude)
  is applied at its epoch (receipt - ``gps_latency_s``) against the filter's
  position history, and the GPS speed over ground (TYPE 16) of that epoch
  against the velocity history (above 2 m/s); the magnetometer heading (tilt-compensated, +declination)
  at 10 Hz once the filter has reached its time (the sample is ~10 ms old on
  average; the 0-10 ms jitter of its age, times the yaw rate, is added to the
  heading noise); then the data message.
* No new CAN time frame for > 100 ms: "Sensor data lost - reset unit"; when
  data return the filter coasts over the gap and "EKF start" is sent again.
* Output fields: the RS-232 UART always carries the thesis layout (SPEC 6.1:
  91 bytes a message, 79 % of 115200 baud at 100 Hz); the USB VCP carries
  ``layout`` -- "thesis", or "extended": LAT/LON as float64 (type 10) and the
  filter's standard deviations, GPS course and magnetic heading appended
  (143 bytes a message: more than RS-232 can carry at 100 Hz, fine on USB).
  Position and attitude are extrapolated from the filter time (IMU time, 25 ms
  behind) to the output time with the velocity and the latest body rate.
* Host requests 001 (GET info) and 003 (GET status) are answered on the port
  they came from, GET info with that port's layout.
"""
import math

from mcu_twin.link import can_frames as cf, serial_frames as sf
from mcu_twin.nav import earth
from mcu_twin.nav.align import Align
from mcu_twin.nav.attitude import euler_from_dcm, qmul, qrot, quat_to_dcm
from mcu_twin.nav.ekf import Ekf, IA, IP, IV

DEG = math.pi / 180.0
G0 = 9.80665
FIR_DELAY_S = 0.025        # [s] the JSD's 51-tap FIR at 1 kHz: (51 - 1) / 2 ms
# [s] the gyro sample a JSD tick uses is the DSP-3100's mean over its 1 ms period (centre 0.5 ms before
# its sample instant), received 0.29 ms later (5 bytes + idle at 230400 baud) and then waiting 0-1 ms
# (mean 0.5) for the tick; the accelerations are 1.0 ms old (read on the previous tick's DRDY)
SENSOR_AGE_S = 0.0013
# [s] IMU time = JSD run time (whole ms, the tick is on average 0.5 ms later) - FIR delay - sensor age
IMU_DELAY_S = FIR_DELAY_S + SENSOR_AGE_S - 0.0005
MAG_AGE_JITTER_S = 0.0029   # [s] the magnetometer sample waits 0..10 ms for the next JSD cycle

EXTENDED_FIELDS = tuple((n, 10 if n in ("LAT[deg]", "LON[deg]") else t) for n, t in sf.THESIS_FIELDS) + (
    ("STD_N[m]", 5), ("STD_E[m]", 5), ("STD_D[m]", 5),
    ("STD_VN[m/s]", 5), ("STD_VE[m/s]", 5), ("STD_VD[m/s]", 5),
    ("STD_ROLL[deg]", 5), ("STD_PITCH[deg]", 5), ("STD_YAW[deg]", 5),
    ("GPS_COURSE[deg]", 5), ("MAG_HEADING[deg]", 5))

ST_WAITING = 0
ST_INIT = 1
ST_RUN = 2
ST_LOST = 3


class Jn:
    def __init__(self, ports, declination_deg=3.8, gps_latency_s=0.072, mag_latency_s=0.010,
                 init_s=60.0, mode="ekf", layout="thesis", mag_sigma_deg=0.1, lost_ms=100,
                 gps_speed_sigma=0.05):
        self.p = ports
        self.declination = declination_deg * DEG
        self.gps_latency = gps_latency_s
        self.mag_latency = mag_latency_s
        self.init_s = init_s
        self.mode = mode
        # heading noise [rad]: the HMR-2300's 0.1 mGauss noise over the 197 mGauss horizontal field is
        # 0.03 deg; 0.1 deg leaves a factor 3 for the calibration residuals of a real installation
        self.mag_sigma = mag_sigma_deg * DEG
        self.gps_speed_sigma = gps_speed_sigma
        self.lost_ms = lost_ms
        vcp_fields = EXTENDED_FIELDS if layout == "extended" else sf.THESIS_FIELDS
        self.enc = (sf.DataEncoder(sf.Layout(sf.THESIS_FIELDS)), sf.DataEncoder(sf.Layout(vcp_fields)))
        self.info = (sf.info_message(sf.THESIS_FIELDS), sf.info_message(vcp_fields))
        self.vals = [0.0] * len(EXTENDED_FIELDS)
        self.vals[0] = 0
        # CAN data (newest of each)
        self.acc = [0.0, 0.0, 0.0]
        self.gyr = [0.0, 0.0, 0.0]
        self.mag = [0.0, 0.0, 0.0]
        self.jsd_ms = -1
        self.new_sample = False
        self.last_rx_us = -1
        self.gps_lat = self.gps_lon = None
        self.gps_alt = 0.0
        self.gps_speed = 0.0
        self.gps_new = False
        self.speed_new = False
        self.t_fix = None
        self.gps_rx_us = 0
        self.gps_course = float("nan")  # the receiver's course over ground (TYPE 32), for display; NaN: none yet
        self.have_mag = False
        self.mag_rx_us = 0
        self.mag_pending = False
        self.mag_t = 0.0
        self.mag_psi = 0.0
        self.mag_heading = 0.0
        self.mag_count = 0
        # navigation
        self.state = ST_WAITING
        self.status = sf.STATUS_WAITING
        self.align = Align()
        self.init_t0 = None
        self.gps_sum = [0.0, 0.0, 0.0]
        self.gps_n = 0
        self.ekf = Ekf()
        self.cf = None
        self.t_nav = 0.0
        self.now_us = 0
        self.messages_sent = 0
        self.frames_rx = 0
        self._tick = 0
        self.dec = [sf.Decoder(on_text=self._request_handler(k)) for k in range(2)]
        ports.can.on_rx(self._can_rx)
        ports.uart.on_rx(lambda b, n: self.dec[0].feed(b, n))
        ports.vcp.on_rx(lambda b, n: self.dec[1].feed(b, n))

    def start(self):
        """Power-up: the 100 Hz SysTick and the first status message."""
        self.p.systick.start(10000, self._systick)
        self._send_both(sf.status_message(self.status))

    # ------------------------------------------------------------------ interrupts
    def _can_rx(self, can_id, data, n):
        self.frames_rx += 1
        v = cf.unpack(can_id, data)
        if v is None:
            return
        if can_id == cf.ID_ACC_XY:
            self.acc[0], self.acc[1] = v
        elif can_id == cf.ID_ACC_Z_GYR_X:
            self.acc[2], self.gyr[0] = v
        elif can_id == cf.ID_GYR_YZ:
            self.gyr[1], self.gyr[2] = v
        elif can_id == cf.ID_TIME:
            self.jsd_ms = v[0]
            self.new_sample = True
            self.last_rx_us = self.now_us
        elif can_id == cf.ID_MAG_XY:
            self.mag[0], self.mag[1] = v
        elif can_id == cf.ID_MAG_ZZ:
            self.mag[2] = v[0]
            self.have_mag = True
            self.mag_rx_us = self.now_us
            self.mag_count += 1
        elif can_id == cf.ID_LAT_F64:
            self.gps_lat = v[0]
        elif can_id == cf.ID_LON_F64:
            self.gps_lon = v[0]
            self.gps_new = True
            self.gps_rx_us = self.now_us
        elif can_id == cf.ID_SLOW:
            if v[0] == cf.SLOW_ALT:
                self.gps_alt = v[1]
            elif v[0] == cf.SLOW_SPEED:
                self.gps_speed = v[1]
                self.speed_new = True
            elif v[0] == cf.SLOW_COURSE:
                self.gps_course = v[1]

    def _systick(self, timer):
        self._tick += 1

    def _request_handler(self, port):
        def handler(fields):
            if not fields:
                return
            if fields[0] == b"001":
                self._send(port, self.info[port])
            elif fields[0] == b"003":
                self._send(port, sf.status_message(self.status))
        return handler

    # ------------------------------------------------------------------ main loop
    def service(self, now_us):
        self.now_us = now_us
        while self._tick:
            self._tick -= 1
            self._step(now_us)

    def _set_status(self, text):
        self.status = text
        self._send_both(sf.status_message(text))

    def _send(self, port, msg):
        (self.p.uart if port == 0 else self.p.vcp).write(msg)

    def _send_both(self, msg):
        self.p.uart.write(msg)
        self.p.vcp.write(msg)

    def _step(self, now_us):
        st = self.state
        if st != ST_WAITING and self.last_rx_us >= 0 and now_us - self.last_rx_us > self.lost_ms * 1000:
            if st != ST_LOST:
                self._lost_from = st
                self.state = ST_LOST
                self._set_status(sf.STATUS_LOST)
            return
        if not self.new_sample:
            if st == ST_RUN:
                self._output(now_us)
            return
        self.new_sample = False
        t = self.jsd_ms / 1000.0 - IMU_DELAY_S
        w = (self.gyr[0] * DEG, self.gyr[1] * DEG, self.gyr[2] * DEG)
        f = (self.acc[0] * G0, self.acc[1] * G0, self.acc[2] * G0)
        if st == ST_WAITING:
            self.state = ST_INIT
            self.init_t0 = t
            self.p.uart.write(self.info[0])
            self.p.vcp.write(self.info[1])
            self._set_status(sf.STATUS_INIT)
            return
        if st == ST_LOST:
            self.state = self._lost_from
            if self.state == ST_RUN:
                self._set_status(sf.STATUS_CF if self.mode == "cf" else sf.STATUS_EKF)
            else:
                self._set_status(sf.STATUS_INIT)
            st = self.state
        if st == ST_INIT:
            self.align.add(self.acc, self.gyr, self.mag if self.have_mag else None)
            if self.gps_new:
                self.gps_new = False
                self.gps_sum[0] += self.gps_lat
                self.gps_sum[1] += self.gps_lon
                self.gps_sum[2] += self.gps_alt
                self.gps_n += 1
            if t - self.init_t0 >= self.init_s:
                self._start_filter(t)
            return
        self._navigate(t, w, f, now_us)
        self._output(now_us)

    # ------------------------------------------------------------------ navigation
    def _start_filter(self, t):
        if self.gps_n:
            lat = self.gps_sum[0] / self.gps_n * DEG
            lon = self.gps_sum[1] / self.gps_n * DEG
            h = self.gps_sum[2] / self.gps_n
            sig_pos = (2.0, 2.0, 5.0)
        else:
            lat, lon, h = 0.0, 0.0, 0.0
            sig_pos = (1e4, 1e4, 1e3)
        a = self.align
        a.solve(lat, self.declination)
        bg = [b * DEG for b in a.gyro_bias]
        self.ekf.init(t, lat, lon, h, a.roll, a.pitch, a.yaw, bg, sig_pos, 0.05,
                      (max(a.sigma_roll, 2e-4), max(a.sigma_pitch, 2e-4), a.sigma_yaw),
                      0.5 * DEG / 3600.0, 100e-6 * G0)     # accelerometer bias: the sensor spec (docs/simulation.md)
        if self.mode == "cf":
            from mcu_twin.nav.cf import ComplementaryFilter
            self.cf = ComplementaryFilter(self.ekf)
        self.state = ST_RUN
        self.t_nav = t
        self._set_status(sf.STATUS_CF if self.mode == "cf" else sf.STATUS_EKF)

    def _navigate(self, t, w, f, now_us):
        nav = self.cf if self.cf is not None else self.ekf
        nav.predict(t, w, f)
        self.t_nav = t
        e = self.ekf
        if self.gps_new:
            self.gps_new = False
            t_fix = t + IMU_DELAY_S - (now_us - self.gps_rx_us) / 1e6 - self.gps_latency
            self.t_fix = t_fix
            nav.update_gps(t_fix, self.gps_lat * DEG, self.gps_lon * DEG, self.gps_alt)
        if self.speed_new and self.t_fix is not None:
            self.speed_new = False                # the speed belongs to the epoch of the last fix
            nav.update_speed(self.t_fix, self.gps_speed, self.gps_speed_sigma)
        if self.have_mag and self.mag_count >= 10 and not self.mag_pending:
            self.mag_count = 0
            self.mag_pending = True
            self.mag_t = t + IMU_DELAY_S - (now_us - self.mag_rx_us) / 1e6 - self.mag_latency
            self.mag_m = (self.mag[0], self.mag[1], self.mag[2])
        if self.mag_pending and e.t >= self.mag_t:
            self.mag_pending = False
            r, p_, _ = e.euler()
            mx, my, mz = self.mag_m
            sr, cr, sp, cp = math.sin(r), math.cos(r), math.sin(p_), math.cos(p_)
            mn = mx * cp + (my * sr + mz * cr) * sp
            me = my * cr - mz * sr
            psi = math.atan2(-me, mn) + self.declination
            self.mag_heading = psi / DEG % 360.0
            # the sample's age jitters by one JSD cycle (uniform 0..10 ms, sigma 2.9 ms): at a yaw rate
            # that is heading noise of its own
            rate = (self.gyr[1] * sr + self.gyr[2] * cr) / cp * DEG
            jit = rate * MAG_AGE_JITTER_S
            sig = math.sqrt(self.mag_sigma * self.mag_sigma + jit * jit)
            if self.cf is not None:
                nav.update_heading(psi, sig)
            else:                             # the EKF models the tilt coupling of the heading itself
                e.update_mag(self.mag_m, self.declination, sig)

    def _output(self, now_us):
        e = self.ekf
        v = self.vals
        t_out = now_us / 1e6
        dt = t_out - e.t              # the filter lives at IMU time (FIR delay): bring the output forward
        rm, rn = earth.radii(e.lat)
        lat = e.lat + e.v[0] * dt / (rm + e.h)
        lon = e.lon + e.v[1] * dt / ((rn + e.h) * math.cos(e.lat))
        q = qmul(e.q, qrot((self.gyr[0] * DEG - e.bg[0]) * dt, (self.gyr[1] * DEG - e.bg[1]) * dt,
                           (self.gyr[2] * DEG - e.bg[2]) * dt))
        r, p_, y = euler_from_dcm(quat_to_dcm(q))
        v[0] = now_us // 1000
        v[1], v[2], v[3] = self.acc
        v[4], v[5], v[6] = self.gyr
        v[7], v[8], v[9] = self.mag
        v[10] = lat / DEG
        v[11] = lon / DEG
        v[12] = e.h - e.v[2] * dt
        v[13], v[14], v[15] = e.v
        v[16] = r / DEG
        v[17] = p_ / DEG
        v[18] = y / DEG % 360.0
        for i in range(3):
            v[19 + i] = e.sigma(IP + i)
            v[22 + i] = e.sigma(IV + i)
            v[25 + i] = e.sigma(IA + i) / DEG
        v[28] = self.gps_course
        v[29] = self.mag_heading
        self.p.uart.write(self.enc[0].encode(v[:19]))
        enc = self.enc[1]
        self.p.vcp.write(enc.encode(v if len(enc.layout.names) > 19 else v[:19]))
        self.messages_sent += 1
