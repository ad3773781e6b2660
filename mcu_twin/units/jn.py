"""JN, the navigation unit: CAN in, alignment + filter, framed serial out (SPEC.md 6) -- the wiring.

Ports: ``can`` (receive: ``on_rx``), ``uart`` and ``vcp`` (the same protocol on both: write,
``on_rx`` for host requests), ``systick`` (a Timer, 100 Hz).  The CAN callback stores each
frame (``link.jsd_data``: no object made); ``service(now_us)`` is one pass of the main loop, which
first decodes what the callback queued.

* Status "Waiting for data of sensors" until CAN data flows; then the info message and "Start
  init 60 second"; after ``init_s`` of static data the alignment (``nav.align``, the GPS fixes'
  mean for the position) starts the filter: "EKF start" (``mode="ekf"``, ``nav.ekf``) or
  "CF start" (``mode="cf"``, ``nav.cf``).
* Every SysTick (10 ms): the newest inertial sample advances the filter at its IMU time
  (``JsdData.imu_time``); the aiding sources (``nav.aiding``: GPS position and speed,
  magnetometer heading) fuse what is new at its epoch; then the data message
  (``nav.output``, ``link.host_link``).
* No new CAN time frame for > ``lost_ms``: "Sensor data lost - reset unit"; when data return the
  filter coasts over the gap and "EKF start" is sent again.
* Time: ``now_us`` is a tick (``compat.ticks_us``: it wraps); the output's time[ms] is the unit's
  run time since power-up (``uptime``).  The filter's time is in seconds after an epoch
  (``epoch_ms`` of JSD run time) that moves ``EPOCH_STEP_S`` ahead whenever the filter is
  ``EPOCH_MOVE_AT_S`` past it, so the times the filter keeps stay small (float32 keeps its
  resolution in hour-long runs; in double the move is exact).
* The VCP's ``layout``: "thesis", or "extended" (LAT/LON float64, the filter's standard
  deviations -- only a filter with a covariance has them, so "CF" announces a layout without
  them -- GPS course, magnetic heading); the RS-232 UART always carries the thesis layout.
"""
import math
from array import array

from mcu_twin.compat import collect_garbage, const, ticks_diff
from mcu_twin.link import serial_frames as sf
from mcu_twin.link.host_link import HostLink
from mcu_twin.link.jsd_data import JsdData
from mcu_twin.nav.aiding.gps import GpsAiding
from mcu_twin.nav.aiding.mag import MagAiding
from mcu_twin.nav.aiding.nhc import NhcAiding
from mcu_twin.nav.aiding.zupt import ZuptAiding
from mcu_twin.nav.align import Align
from mcu_twin.nav.cf import ComplementaryFilter
from mcu_twin.nav.ekf import SLOT_IDLE_A, SLOT_IDLE_B, Ekf, EkfParams
from mcu_twin.nav.mag_cal import MagCalibration
from mcu_twin.nav.output import NavOutput
from mcu_twin.uptime import Uptime

try:                                    # a Cortex-M4F board: the sample to SI on its FPU (scale_thumb)
    from mcu_twin.dsp import scale_thumb as _scale
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _scale = None

DEG = math.pi / 180.0
G0 = 9.80665

ST_WAITING = const(0)
ST_INIT = const(1)
ST_RUN = const(2)
ST_LOST = const(3)
INIT_COLLECT_STEPS = const(5)   # during the alignment a garbage collection every 5 samples (issue 17)
EPOCH_STEP_S = 100              # [s]: whole ms (an exact shift)
EPOCH_MOVE_AT_S = 150.0         # [s]: the shift is exact in double for times in [50, 200] s (Sterbenz)


class Jn:
    def __init__(self, ports, config, init_s=60.0, mode="ekf", layout="thesis", lost_ms=100, power_up_us=0):
        """``config``: the unit configuration (``mcu_twin.config``) -- all the unit knows of itself."""
        self.p = ports
        self.cfg = config
        self.up = Uptime(power_up_us)
        self.epoch_ms = 0
        self.init_s = init_s
        self.init_ms_needed = int(init_s * 1000.0 + 0.5)   # [ms]
        self.init_ms = 0                # JSD run time of the first sample [ms]
        self.lost_ms = lost_ms
        if mode == "ekf":
            self.filter = Ekf(EkfParams(config))
        elif mode == "cf":
            self.filter = ComplementaryFilter(gps_latency=config.get("gps", "latency_s"))
        else:
            raise ValueError("unknown navigation mode %r" % mode)
        self.start_status = sf.STATUS_CF if mode == "cf" else sf.STATUS_EKF
        sigmas = self.filter.covariance() is not None
        self.data = JsdData()
        self.gps = GpsAiding(config)
        self.mag = MagAiding(config)
        self.mag_cal = MagCalibration(config)
        self.zupt = ZuptAiding(config)
        self.nhc = NhcAiding(config)
        self.align = Align(config.get("gyro", "turn_on_bias_deg_h") / 3600.0, 0.0)
        self.host = HostLink(ports.uart, ports.vcp, sf.layout_fields(layout, sigmas))
        self.out = NavOutput(sigmas)
        self.state = ST_WAITING
        self.lost_from = ST_WAITING
        self.init_t0 = None
        self.now_us = 0
        self.ticks = 0
        self.k_deg = array("f", [DEG])  # the kernels' factors, and the body rate less the bias [rad/s]
        self.k_g0 = array("f", [G0])
        self.w = array("f", [0.0, 0.0, 0.0])
        self.zero3 = array("f", [0.0, 0.0, 0.0])
        ports.can.on_rx(self.data.on_frame)

    def start(self):
        """Power-up: the 100 Hz SysTick and the first status message."""
        self.p.systick.start(10000, self._systick)
        self.host.send_status(self.host.status)

    def _systick(self, timer):
        self.ticks += 1

    # ------------------------------------------------------------------ main loop
    def service(self, now_us):
        """One pass of the main loop at tick ``now_us`` [us]."""
        self.now_us = now_us
        self.data.now_us = now_us
        if self.data.q_n:               # the frames the CAN callback queued (slow data, the fix)
            self.data.serve()
        self.up.update(now_us)
        while self.ticks:
            self.ticks -= 1
            self._step(now_us)

    def _step(self, now_us):
        st = self.state
        d = self.data
        if st != ST_WAITING and d.last_rx_us >= 0 and ticks_diff(now_us, d.last_rx_us) > self.lost_ms * 1000:
            if st != ST_LOST:
                self.lost_from = st
                self.state = ST_LOST
                self.host.send_status(sf.STATUS_LOST)
            return
        if not d.new_sample:
            if st == ST_RUN:
                self._output()
            return
        d.new_sample = False
        t = d.imu_time(self.epoch_ms)
        if st == ST_RUN and t >= EPOCH_MOVE_AT_S:
            self._move_epoch()
            t = d.imu_time(self.epoch_ms)
        if st == ST_WAITING:
            self.state = ST_INIT
            self.init_t0 = t
            self.init_ms = d.jsd_ms
            self.host.send_info()
            self.host.send_status(sf.STATUS_INIT)
            return
        if st == ST_LOST:
            self.state = self.lost_from
            self.host.send_status(self.start_status if self.state == ST_RUN else sf.STATUS_INIT)
            st = self.state
        f = self.filter
        if d.temp_new:                   # from the start: the alignment's bias is that of its temperature
            for i in range(3):
                if d.temp_new & (1 << i):
                    f.temperature(i, d.temp_c[i])
            d.temp_new = 0
        if st == ST_INIT:
            self.align.add(d.acc, d.gyr, self.mag_cal.correct(d.mag) if d.have_mag else None)
            self.gps.add_initial(d)
            # in the JSD's integer milliseconds: a float32 difference of two times on the 10 ms grid
            # falls either side of init_s (the board started a tick after CPython, issue 18)
            if d.jsd_ms - self.init_ms >= self.init_ms_needed:
                self._start_filter(t)
            elif self.align.n % INIT_COLLECT_STEPS == 0:     # the start's pass then finds the heap free
                collect_garbage()
            return
        g, a = d.gyr, d.acc
        if _scale is not None and f.nav.kt is not None:     # a board: the same operations, no float object
            n = f.nav
            _scale.mul_sub3(n.w_in, g, self.k_deg, self.zero3)
            _scale.mul_sub3(n.f_in, a, self.k_g0, self.zero3)
            f.predict(t, n.w_in, n.f_in)
            w = self.w
            _scale.mul_sub3(w, g, self.k_deg, n.bg)
        else:
            f.predict(t, (g[0] * DEG, g[1] * DEG, g[2] * DEG), (a[0] * G0, a[1] * G0, a[2] * G0))
            bg = f.nav.bg
            w = (g[0] * DEG - bg[0], g[1] * DEG - bg[1], g[2] * DEG - bg[2])
        self.gps.fuse(f, d, t, w)
        self.mag.fuse(f, d, t, self.mag_cal)
        self.zupt.fuse(f, self.gps, d, t, w)
        if not self.zupt.standing:
            self.nhc.fuse(f, w)
        self._output()
        if f.in_slot(SLOT_IDLE_A) or f.in_slot(SLOT_IDLE_B):    # the garbage, in the cycles that have the time
            collect_garbage()

    def _start_filter(self, t):
        lat, lon, h, sig_pos = self.gps.initial_position(self.cfg.get("gps", "cep_m"))
        a = self.align
        a.solve(lat, self.mag.declination)
        bg = [b * DEG for b in a.gyro_bias]
        # the alignment's own sigmas (noise); the filter adds the biases' share from the configuration
        c = self.cfg
        share = a.mag_share()
        sig_bg = a.measured_bias_sigma(lat, c.get("gyro", "arw_deg_sqrt_h") * DEG / 60.0,
                                   0.664 * c.get("gyro", "bias_instability_deg_h") * DEG / 3600.0,
                                   share * c.get("mag", "bias_sigma_deg") * DEG, t - self.init_t0)
        self.filter.init(t, lat, lon, h, a.roll, a.pitch, a.yaw, bg, sig_pos, 0.05,
                         (max(a.sigma_roll, 2e-5), max(a.sigma_pitch, 2e-5), a.sigma_yaw), share, sig_bg)
        if self.gps.n:
            m = self.gps.mean                          # the mean fix to the last bit a float can carry
            self.filter.nav.set_position_deg(m[0], m[1], m[2], m[3])
        self.state = ST_RUN
        self.host.send_status(self.start_status)

    def _move_epoch(self):
        """The filter's time origin ``EPOCH_STEP_S`` later: every time the filter keeps moves back."""
        self.epoch_ms += EPOCH_STEP_S * 1000
        self.filter.nav.rebase(EPOCH_STEP_S)
        self.gps.rebase(EPOCH_STEP_S)
        self.mag.rebase(EPOCH_STEP_S)

    def _output(self):
        self.host.send_data(self.out.fill(self.up, self.epoch_ms, self.filter, self.data, self.mag.heading_deg))
