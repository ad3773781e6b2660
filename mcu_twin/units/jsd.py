"""JSD, the measurement unit: sensors -> corrections -> FIR/decimation -> CAN (SPEC.md 3-5).

Ports (duck-typed, ``mcu_twin.hal``): ``gyro_uarts`` (3, receive only),
``mag_uart``, ``gps_uart``, ``spi`` + ``adc_reset`` (the ADS1282s; their DRDY
lines call ``adc.on_drdy(i)``), ``can``, ``tick_timer`` (TIM3).  Interrupt-like
callbacks only copy data and set flags; ``service(now_us)`` is one pass of
the main loop and does the work.

* Boot: wait ``boot_wait_us`` (thesis: > 20 s for the sensors to start), then
  start the drivers in the thesis order: magnetometer, GPS, ADCs, gyros, CAN.
* Synchronisation: the first gyro burst after the ADCs are running starts the
  1 kHz tick, so the tick is locked to that gyro (the others arrive within the
  same 1 ms period).
* Every tick: the ADC work (RDATA, temperature schedule, watchdog); the
  newest sample of each sensor is corrected -- accelerometer: count * LSB minus
  the temperature deviation dA(tau) [V] (tempcomp, SPEC 4.1), divided by
  Ra*Iz (= HSCA_Z per count), then the SEM; gyro: the SEM -- and pushed into
  the polyphase FIR.  The accelerometer words are those read on the previous
  tick's DRDY (1 ms + <= 125 us old).
* Every 10th tick: the decimated sample goes out as CAN frames 0x14B-0x151
  (SPEC 5.1), slow data on 0x14E one TYPE per cycle and only when new, and
  our lossless 0x152/0x153 latitude/longitude when a fix is new, our
  TYPE 32 GPS course over ground when the receiver gives one, and our
  TYPE 124 status (failed sensors, bit mask) once a second.  A failed ADC's
  axis is reported as 0 g and enters the SEM as its bias, so it does not
  leak into the other axes through the non-orthogonality terms.  The run
  time in 0x14F is the time of sending [ms since boot]; the FIR delays the
  data by 25 ms.
* IMU-only mode: no magnetometer, no GPS; frames 0x150/0x151 and GPS slow data
  are not sent.
* CAN errors stop transmission (``can_ok`` False, ``can_errors`` counted);
  every 100 ms one frame is tried again, and a frame received from the bus
  (e.g. the navigation unit's info request) re-initialises CAN at once.
"""
from array import array

from mcu_twin.drivers import ads1282, dsp3100, hmr2300, neo6
from mcu_twin.drivers.ads1282 import LSB_V, V_PER_G
from mcu_twin.dsp import fir, sem, tempcomp
from mcu_twin.link import can_frames as cf

SLOW_ORDER = (cf.SLOW_TEMP_X, cf.SLOW_TEMP_Y, cf.SLOW_TEMP_Z, cf.SLOW_GPS_TIME,
              cf.SLOW_LAT, cf.SLOW_LON, cf.SLOW_ALT, cf.SLOW_SPEED, cf.SLOW_STATUS, cf.SLOW_COURSE)
_S_GPS = 0b1011111000          # the GPS items of SLOW_ORDER
_S_STATUS = 0b0100000000
_S_COURSE = 0b1000000000
CAN_RETRY_MS = 100


class Jsd:
    def __init__(self, ports, sem_acc=sem.THESIS_ACC, sem_gyro=sem.THESIS_GYRO,
                 temp_poly=tempcomp.THESIS_POLY, tau_ref=tempcomp.TAU_REF_DEFAULT,
                 fir_design="thesis", imu_only=False, boot_wait_us=20000000):
        self.p = ports
        self.sem_acc, self.sem_gyro = sem_acc, sem_gyro
        self.tau_ref = tau_ref
        self.temp_d = tuple(tempcomp.reexpand(poly, tau_ref) for poly in temp_poly)
        self.imu_only = imu_only
        self.boot_wait_us = boot_wait_us
        self.gyro = [dsp3100.GyroParser() for _ in range(3)]
        self.mag = None if imu_only else hmr2300.Hmr2300Driver(ports.mag_uart)
        self.gps = None if imu_only else neo6.Neo6Driver(ports.gps_uart)
        self.adc = ads1282.Ads1282Bank(ports.spi, ports.adc_reset)
        self.dec = fir.Decimator(fir.design(fir_design), fir.DECIMATION, 6)
        self.x = array("f", [0.0] * 6)
        self.y3 = array("f", [0.0] * 3)
        self.u3 = array("f", [0.0] * 3)
        self.tau = array("f", [0.0] * 3)
        self.d_acc = [0.0, 0.0, 0.0]      # dA(tau) per axis [V], double as computed (SPEC 4.1)
        self.temp_c = array("f", [0.0] * 3)
        self.slow_val = array("f", [0.0] * len(SLOW_ORDER))
        self.lat = 0.0                 # double: the lossless frames
        self.lon = 0.0
        self.frame = bytearray(8)
        self.booted = False
        self.boot_us = -1
        self.synced = False
        self.tick_pending = 0
        self.ticks = 0
        self.temp_have = 0
        self.slow_pending = 0
        self.f64_pending = False
        self.can_ok = True
        self.can_errors = 0
        self.can_last_error = 0
        self.can_retry_ms = 0
        self.cycles = 0
        self.cycles_skipped = 0
        self.frames_sent = 0
        self.now_us = 0
        self.quiet = False
        for i in range(3):
            ports.gyro_uarts[i].on_rx(self._gyro_rx_handler(i))
        if not imu_only:
            ports.mag_uart.on_rx(self._mag_rx)
            ports.gps_uart.on_rx(self._gps_rx)
        ports.can.on_error(self._can_error)
        ports.can.on_rx(self._can_rx)

    # ------------------------------------------------------------------ interrupt context
    def _gyro_rx_handler(self, i):
        parser = self.gyro[i]

        def handler(buf, n):
            parser.on_burst(buf, n)
            if not self.synced and self.booted and self.adc.state == ads1282.S_RUN:
                self.synced = True
                self.p.tick_timer.start(1000, self._tick)
        return handler

    def _mag_rx(self, buf, n):
        if self.booted:
            self.mag.on_burst(buf, n)

    def _gps_rx(self, buf, n):
        if self.booted:
            self.gps.on_burst(buf, n)

    def _tick(self, timer):
        self.tick_pending += 1

    def _can_error(self, code):
        self.can_ok = False
        self.can_errors += 1
        self.can_last_error = code

    def _can_rx(self, can_id, data, n):
        if not self.can_ok:
            self.p.can.reinit()
            self.can_ok = True

    # ------------------------------------------------------------------ main loop
    def service(self, now_us):
        """One pass of the main loop at unit time ``now_us`` [us since power-up]."""
        self.now_us = now_us
        if not self.booted:
            if self.boot_us < 0:
                self.boot_us = now_us
            if now_us - self.boot_us >= self.boot_wait_us:
                self.booted = True
            return
        now_ms = now_us // 1000
        if self.mag is not None and self.mag.state == hmr2300.ST_CONFIG:
            self.mag.poll(now_ms)
        if self.gps is not None and self.gps.state < neo6.G_RUNNING:
            self.gps.poll(now_ms)
        if not self.synced and self.adc.state != ads1282.S_RUN:
            self.adc.poll(now_us)
        while self.tick_pending:
            self.tick_pending -= 1
            self._on_tick(now_us)
        if not self.can_ok and now_ms - self.can_retry_ms >= CAN_RETRY_MS:
            self.can_retry_ms = now_ms
            self.can_ok = True          # try again; the next error stops it again
        # nothing for the main loop to do until the next tick or a driver/CAN callback: a gyro
        # burst or DRDY edge alone changes no state the main loop serves (hosts may skip that pass)
        self.quiet = (self.synced and self.can_ok and (self.mag is None or self.mag.state != hmr2300.ST_CONFIG)
                      and (self.gps is None or self.gps.state >= neo6.G_RUNNING))

    def _on_tick(self, now_us):
        self.ticks += 1
        adc = self.adc
        adc.tick(now_us)
        if adc.temp_new:
            for i in range(3):
                if (adc.temp_new >> i) & 1:
                    self.tau[i] = adc.temp_count[i] * ads1282.LSB_V
                    # dA(tau) [V] changes only with the temperature (1 Hz): once per reading, not per tick
                    self.d_acc[i] = tempcomp.delta_a(self.temp_d[i], self.tau[i] - self.tau_ref)
                    self.temp_c[i] = adc.temp_count[i] * ads1282.HSCA_T - ads1282.KELVIN_OFFSET
                    self.slow_val[i] = self.temp_c[i]
                    self.slow_pending |= 1 << i
            self.slow_val[8] = self.status()
            self.slow_pending |= _S_STATUS
            self.temp_have |= adc.temp_new
            adc.temp_new = 0
        if self.gps is not None and self.gps.nmea.new:
            self._gps_update()
        working = 0b111 & ~adc.failed
        g = self.gyro
        if (adc.state != ads1282.S_RUN or (self.temp_have & working) != working
                or g[0].good == 0 or g[1].good == 0 or g[2].good == 0):
            return
        x = self.x
        y3 = self.y3
        d_acc = self.d_acc
        count = adc.acc_count
        y3[0] = (count[0] * LSB_V - d_acc[0]) / V_PER_G
        y3[1] = (count[1] * LSB_V - d_acc[1]) / V_PER_G
        y3[2] = (count[2] * LSB_V - d_acc[2]) / V_PER_G
        if working == 0b111:                # the usual case: the SEM straight into the FIR input
            sem.apply(self.sem_acc, y3, x)
        else:
            bias = self.sem_acc[1]
            for i in range(3):
                if not (working >> i) & 1:
                    y3[i] = bias[i]          # a failed axis adds nothing to the others through the SEM
            u3 = self.u3
            sem.apply(self.sem_acc, y3, u3)
            for i in range(3):
                x[i] = u3[i] if (working >> i) & 1 else 0.0     # ... and is reported as 0 (status: TYPE 124)
        y3[0] = g[0].rate_dps
        y3[1] = g[1].rate_dps
        y3[2] = g[2].rate_dps
        sem.apply(self.sem_gyro, y3, x, 3)
        if self.dec.push(x):
            self._send_cycle(now_us)

    def status(self):
        """Sensor failures as the bit mask of ``can_frames.STATUS_*``."""
        st = self.adc.failed
        if self.mag is not None and self.mag.state == hmr2300.ST_FAILED:
            st |= cf.STATUS_MAG
        if self.gps is not None and self.gps.state == neo6.G_FAILED:
            st |= cf.STATUS_GPS
        return st

    def _gps_update(self):
        nm = self.gps.nmea
        new = nm.new
        nm.new = 0
        sv = self.slow_val
        if new & neo6.NEW_GGA and nm.quality > 0:
            sv[3] = nm.utc_hhmmss
            sv[4] = nm.lat_deg
            sv[5] = nm.lon_deg
            sv[6] = nm.alt_msl_m + nm.geoid_sep_m        # ellipsoidal height [m]
            self.lat = nm.lat_deg
            self.lon = nm.lon_deg
            self.f64_pending = True
            self.slow_pending |= 0b01111000
        if new & neo6.NEW_RMC and nm.rmc_valid:
            sv[7] = nm.speed_mps
            self.slow_pending |= 0b10000000
            if nm.course_ok:
                sv[9] = nm.course_deg
                self.slow_pending |= _S_COURSE

    # ------------------------------------------------------------------ CAN
    def _send(self, can_id):
        if not self.can_ok:
            return False
        if self.p.can.send(can_id, self.frame, 8) and self.can_ok:
            self.frames_sent += 1
            return True
        return False

    def _send_cycle(self, now_us):
        self.cycles += 1
        if not self.can_ok:
            self.cycles_skipped += 1
            return
        out = self.dec.out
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
        cf.pack_time(f, now_us // 1000)
        self._send(cf.ID_TIME)
        if self.mag is not None:
            m = self.mag.mag_mgauss
            cf.pack_ff(f, m[0], m[1])
            self._send(cf.ID_MAG_XY)
            cf.pack_ff(f, m[2], m[2])
            self._send(cf.ID_MAG_ZZ)
        if self.f64_pending:
            cf.pack_f64(f, self.lat)
            self._send(cf.ID_LAT_F64)
            cf.pack_f64(f, self.lon)
            if self._send(cf.ID_LON_F64):
                self.f64_pending = False
