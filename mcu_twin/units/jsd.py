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
  the temperature deviation dA(tau) [V] (tempcomp, SPEC 4.1; from each reading,
  carried on between readings at its rate since the one before), divided by
  Ra*Iz (= HSCA_Z per count), then the SEM; gyro: the SEM -- and pushed into
  the polyphase FIR.  The accelerometer words are those read on the previous
  tick's DRDY (1 ms + <= 125 us old).  While the ADCs read their temperature
  (~18 ms: two 8 ms settlings and the read) no accelerometer word comes and the
  last ones hold; the thesis reads it every second, this unit every 10 s: on a
  car the engine's vibration over the held milliseconds does not average out --
  a 12 Hz 0.3 m/s^2 line locked to a 1 s schedule put -332 ug into the
  vertical, the realistic world's wandering lines a bias wandering over
  minutes (docs/jsd.md) -- and the temperature moves over minutes.
* Work that is not every tick's is done where its data completes, not in the tick (issue 17:
  the 1 ms tick's worst case is then the CAN cycle's): a temperature word in its DRDY callback
  (``adc.on_temperature``), stamped with the tick that would have taken it.  The GPS receive
  callback only frames the NMEA sentences (``nmea``: the whole parse there was ~414 k
  instructions on a board); their parse runs a slice (<= ~30 k) in each tick that sends no CAN
  cycle, and the cycle after the fix's last slice sends it.
* Every 10th tick: the decimated sample goes out as CAN frames 0x14B-0x151
  (SPEC 5.1, ``link.can_tx``), slow data on 0x14E one TYPE per cycle and only when new, and
  our lossless 0x152/0x153 latitude/longitude when a fix is new, our
  TYPE 32 GPS course over ground when the receiver gives one, and our
  TYPE 124 status (failed sensors, bit mask) once a second.  A failed ADC's
  axis is reported as 0 g and enters the SEM as its bias, so it does not
  leak into the other axes through the non-orthogonality terms.  The run
  time in 0x14F is the time of sending [ms since boot]; the FIR delays the
  data by 25 ms.
* IMU-only mode: no magnetometer, no GPS; frames 0x150/0x151 and GPS slow data
  are not sent.
* CAN errors stop transmission (``tx.ok`` False, ``tx.errors`` counted);
  every 100 ms one frame is tried again, and a frame received from the bus
  (e.g. the navigation unit's info request) re-initialises CAN at once.
"""
from array import array

from mcu_twin.drivers import ads1282, dsp3100, hmr2300, neo6, nmea
from mcu_twin.drivers.ads1282 import LSB_V, V_PER_G
from mcu_twin.dsp import fir, sem, tempcomp
from mcu_twin.link import can_frames as cf
from mcu_twin.compat import const, float_array, ticks_diff
from mcu_twin.link.can_tx import K_STATUS, JsdCanTx
from mcu_twin.uptime import Uptime

try:                                    # a Cortex-M4F board: the words to units on its FPU (scale_thumb)
    from mcu_twin.dsp import scale_thumb as _scale
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _scale = None

BASE_MS = const(9500)      # [ms] the temperature correction's rate over at least this (the readings: 10 s)


class Jsd:
    def __init__(self, ports, sem_acc=sem.THESIS_ACC, sem_gyro=sem.THESIS_GYRO,
                 temp_d=tempcomp.THESIS_D, tau_ref=tempcomp.TAU_REF_DEFAULT,
                 fir_design="thesis", imu_only=False, boot_wait_us=20000000, power_up_us=0):
        """``temp_d``: the temperature model re-expanded around ``tau_ref`` (``tempcomp.reexpand``,
        done on a host: a board's float32 would lose ~1e-5 V to the expansion's cancellation)."""
        self.p = ports
        self.up = Uptime(power_up_us)
        self.sem_acc, self.sem_gyro = sem_acc, sem_gyro
        self.sem_acc_p, self.sem_gyro_p = sem.prepare(sem_acc), sem.prepare(sem_gyro)   # for apply_prepared
        self.tau_ref = tau_ref
        self.temp_d = tuple(tuple(float(c) for c in d) for d in temp_d)
        self.imu_only = imu_only
        self.boot_wait_us = boot_wait_us
        self.gyro = [dsp3100.GyroParser() for _ in range(3)]
        self.mag = None if imu_only else hmr2300.Hmr2300Driver(ports.mag_uart)
        self.gps = None if imu_only else neo6.Neo6Driver(ports.gps_uart)
        self.adc = ads1282.Ads1282Bank(ports.spi, ports.adc_reset)
        self.dec = fir.Decimator(fir.design(fir_design), fir.DECIMATION, 6)
        self.x = array("f", [0.0] * 6)
        self.y3 = array("f", [0.0] * 3)
        self.tau = array("f", [0.0] * 3)
        # the interpreter's floats, no object per value (compat.float_array: double on CPython, as computed)
        self.d_acc = float_array(3)       # dA(tau) per axis [V] (SPEC 4.1)
        self.d_rate = float_array(3)      # its rate since the base reading [V/ms]
        self.d_at = array("i", [0] * 3)   # the tick of the last reading [ms]
        self.d_base = float_array(3)      # the base reading's dA [V], at least ~10 s before (or the first)
        self.d_base_at = [0, 0, 0]        # [ms]
        self.d_ext = float_array(3)       # dA now [V]: the last reading's, extrapolated
        self.d_new = float_array(3)       # dA [V] of the newest reading
        self.g_count = array("i", [0] * 3)    # the gyros' counts [LSB] of this tick
        self.temp_c = array("f", [0.0] * 3)
        self.tx = JsdCanTx(ports.can, self.dec.out, None if self.mag is None else self.mag.mag_mgauss)
        self.adc.on_temperature = self._temperature_word
        if _scale is not None:
            self.k_acc = array("f", [LSB_V, V_PER_G])
            self.k_gyro = array("f", [dsp3100.LSB_DPS])
            self.acc_table = _scale.table(self.d_acc, self.d_rate, self.d_ext, self.d_at, self.adc.acc_count,
                                          self.y3, self.k_acc)
            m = max(len(d) for d in self.temp_d)       # leading zeros change no Horner sum
            self.temp_m = m
            self.temp_coeffs = array("f", [c for d in self.temp_d for c in (0.0,) * (m - len(d)) + d])
            self.k_temp = array("f", [ads1282.LSB_V, tau_ref, ads1282.HSCA_T, ads1282.KELVIN_OFFSET])
            self.temp_table = _scale.table(self.tau, self.adc.temp_count, self.temp_coeffs, self.k_temp,
                                           self.d_new, self.temp_c, self.d_rate, self.d_base, self.d_acc)
        self.booted = False
        self.boot_us = -1
        self.synced = False
        self.gyros_seen = False
        self.tick_pending = 0
        self.ticks = 0
        self.temp_have = 0
        self.now_us = 0
        self.quiet = False
        for i in range(3):
            ports.gyro_uarts[i].on_rx(self._gyro_rx_handler(i))
        if not imu_only:
            ports.mag_uart.on_rx(self._mag_rx)
            ports.gps_uart.on_rx(self._gps_rx)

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
            self.gps.on_burst(buf, n)           # framed and queued; parsed by the ticks (``_on_tick``)

    def _tick(self, timer):
        self.tick_pending += 1

    # ------------------------------------------------------------------ main loop
    def service(self, now_us):
        """One pass of the main loop at tick ``now_us`` [us] (``compat.ticks_us``: it wraps)."""
        self.now_us = now_us
        now_ms = self.up.update(now_us)         # run time since power-up [ms]: the CAN time stamp
        if not self.quiet:                      # (quiet: booted, synced, the drivers running -- states
            if not self.booted:                 # that only move forward, so these would do nothing)
                if self.boot_us < 0:
                    self.boot_us = now_us
                if ticks_diff(now_us, self.boot_us) >= self.boot_wait_us:
                    self.booted = True
                return
            if self.mag is not None and self.mag.state == hmr2300.ST_CONFIG:
                self.mag.poll(now_ms)
            if self.gps is not None and self.gps.state < neo6.G_RUNNING:
                self.gps.poll(now_ms)
            if not self.synced and self.adc.state != ads1282.S_RUN:
                self.adc.poll(now_us)
            if not self.synced and self.gps is not None:
                self.gps.nmea.work()            # no ticks yet: a slice a pass
        while self.tick_pending:
            self.tick_pending -= 1
            self._on_tick(now_us)
        tx = self.tx
        if not tx.ok:
            tx.retry(now_ms)
        # nothing for the main loop to do until the next tick or a driver/CAN callback: a gyro
        # burst or DRDY edge alone changes no state the main loop serves (hosts may skip that pass)
        if self.quiet:                          # of its conditions only CAN's can change back
            self.quiet = tx.ok
        else:
            self.quiet = (self.synced and tx.ok and (self.mag is None or self.mag.state != hmr2300.ST_CONFIG)
                          and (self.gps is None or self.gps.state >= neo6.G_RUNNING))

    def _on_tick(self, now_us):
        """One tick: its work, then -- in a tick that sent no CAN cycle (the cycle's is the worst,
        issue 17) -- a new fix's CAN items (``_gps_update``), or else a slice of the GPS sentences'
        parse (``nmea.NmeaParser.work``)."""
        if self._tick_work(now_us) or self.gps is None:
            return
        if self.gps.nmea.new:
            self._gps_update()
        else:
            self.gps.nmea.work()

    def _tick_work(self, now_us):
        """The tick's sensors, FIR and CAN; True when it sent the 10 ms cycle."""
        self.ticks += 1
        adc = self.adc
        adc.tick(now_us)
        if self.ticks % 1000 == 1:              # the status once a second (the temperatures: every 10 s)
            self.tx.slow(K_STATUS, self.status())
        working = 0b111 & ~adc.failed
        if adc.state != ads1282.S_RUN or (self.temp_have & working) != working:
            return False
        g = self.gyro
        if not self.gyros_seen:             # each gyro's first good frame (``good`` only counts up)
            if g[0].good == 0 or g[1].good == 0 or g[2].good == 0:
                return False
            self.gyros_seen = True
        x = self.x
        y3 = self.y3
        if _scale is None:
            d_acc = self.d_ext
            for i in range(3):
                d_acc[i] = self.d_acc[i] + self.d_rate[i] * (self.ticks - self.d_at[i])
            count = adc.acc_count
            y3[0] = (count[0] * LSB_V - d_acc[0]) / V_PER_G
            y3[1] = (count[1] * LSB_V - d_acc[1]) / V_PER_G
            y3[2] = (count[2] * LSB_V - d_acc[2]) / V_PER_G
        else:                               # the same on the FPU, no float objects
            _scale.acc3(self.acc_table, self.ticks)
        if working != 0b111:
            bias = self.sem_acc[1]
            for i in range(3):
                if not (working >> i) & 1:
                    y3[i] = bias[i]          # a failed axis adds nothing to the others through the SEM
        sem.apply_prepared(self.sem_acc_p, y3, x, 0)
        if working != 0b111:
            for i in range(3):
                if not (working >> i) & 1:
                    x[i] = 0.0               # ... and is reported as 0 (status: TYPE 124)
        gc = self.g_count
        gc[0] = g[0].count
        gc[1] = g[1].count
        gc[2] = g[2].count
        if _scale is None:
            y3[0] = gc[0] * dsp3100.LSB_DPS            # [deg/s]
            y3[1] = gc[1] * dsp3100.LSB_DPS
            y3[2] = gc[2] * dsp3100.LSB_DPS
        else:
            _scale.scale3(gc, y3, self.k_gyro)
        sem.apply_prepared(self.sem_gyro_p, y3, x, 3)
        if self.dec.push(x):
            self.tx.send_cycle(self.up.ms)
            return True
        return False

    def _temperature_word(self, i):
        """ADC i's temperature word (its DRDY, ``adc.on_temperature``): the reading taken at once,
        stamped with the tick that would have taken it (the next), so the 1 ms tick carries none
        of it -- the same numbers as taking it in that tick (issue 17)."""
        adc = self.adc
        self._temperature(i, adc, self.ticks + 1)
        self.tx.slow_from(i, self.temp_c, i)
        self.temp_have |= 1 << i
        adc.temp_new &= ~(1 << i)

    def _temperature(self, i, adc, now_ms):
        """Axis i's temperature reading at tick ``now_ms`` [ms]: tau [V], dA(tau) [V] (SPEC 4.1,
        ``tempcomp``) and its rate since a reading ~10 s before (the first readings: since the
        first) -- between readings dA goes on at that rate (the temperature moves over minutes; a
        1 s base would make the reading's noise a rate) -- and the temperature [degC] (``temp_c``)."""
        rate = self.temp_have & (1 << i)  # a reading before this one
        dt_ms = 1
        base = True
        if rate:
            dt_ms = now_ms - self.d_base_at[i]
            base = dt_ms >= BASE_MS
        if _scale is None:
            self.tau[i] = adc.temp_count[i] * ads1282.LSB_V
            self.d_new[i] = tempcomp.delta_a(self.temp_d[i], self.tau[i] - self.tau_ref)
            self.temp_c[i] = adc.temp_count[i] * ads1282.HSCA_T - ads1282.KELVIN_OFFSET
            if rate:
                self.d_rate[i] = (self.d_new[i] - self.d_base[i]) / dt_ms
            if base:
                self.d_base[i] = self.d_new[i]
            self.d_acc[i] = self.d_new[i]
        else:                               # the same on the FPU in one call, no float objects
            _scale.reading(self.temp_table, i, self.temp_m | (1 if rate else 0) << 8 | (2 if base else 0) << 8,
                           dt_ms)
        if base:
            self.d_base_at[i] = now_ms
        self.d_at[i] = now_ms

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
        if new & nmea.NEW_GGA and nm.quality > 0:
            self.tx.gps_fix(nm.v)
        if new & nmea.NEW_RMC and nm.rmc_valid:
            self.tx.gps_speed(nm.v, nm.course_ok)
