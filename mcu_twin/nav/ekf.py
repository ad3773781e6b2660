"""Error-state EKF of the navigation unit: equations in docs/ekf.md.

The nominal state is a ``Mechanisation`` (``nav``, double where SPEC 2 needs it); the error state
x = [dp, dv, phi, db_g, db_a, e_gps, e_mag, d_mount, d_latency, d_thermal, d_mis] (27, NED, SI) and its covariance live in preallocated
``array('f')`` float32 buffers, worked by the functions of ``nav.covariance``.  Inputs are
plain samples -- time, body rate [rad/s], specific force [m/s^2] -- so the filter is not welded
to CAN frames (ROADMAP).  Every noise figure comes from the unit configuration
(``mcu_twin.config``: datasheets, calibration, installation), never from the world.

The navigation-filter interface (``Ekf`` and ``cf.ComplementaryFilter``; the unit and the aiding
modules use only this): ``nav`` (the nominal state), ``init``, ``predict``, ``update_gps``,
``update_velocity``, ``update_zero_velocity``, ``update_mag``, ``update_nhc``, ``at_step``, ``in_slot``,
``temperature``, ``gps_latency`` (a GPS fix's age at the JN's receipt [s], the filter's estimate),
``covariance()`` (the N x N flat P,
or None for a filter without one), ``sigma(i)``, the counters ``gps_updates``,
``speed_updates``, ``heading_updates``, ``zupt_updates``, ``nhc_updates``, ``rejected`` and
``rejected_by`` (per source: gps, velocity, mag, zupt, nhc).
"""
import math
from array import array

from mcu_twin.compat import const, float_array
from mcu_twin.nav import covariance as cov, earth, measurements as meas, process_noise
from mcu_twin.nav.aiding.correlated import variance_factor
from mcu_twin.nav.attitude import quat_to_dcm
from mcu_twin.nav.covariance import IBM, IE, IL, IM, IMS, IT, N
from mcu_twin.nav.mechanisation import ET_N, IA, IP, IV, Mechanisation
from mcu_twin.nav.turn_misalignment import TurnMisalignment

try:                                    # a Cortex-M4F board: an update's slow states summed on its FPU
    from mcu_twin.dsp.scale_thumb import combine as _combine
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _combine = None

COV_STEPS = const(10)      # covariance propagation every 10 IMU samples
# the JN's aiding in the steps after a covariance step, each in a 10 ms cycle of its own (``in_slot``):
# a GPS fix, its velocity, the magnetometer, then standstill or the car's constraint -- so that no
# cycle carries the propagation and the updates together, nor a fix with its velocity (issue 17: on
# a board ~1.4 M and ~1.04 M instructions of the 1 M budget).  The velocity right after the fix: it
# is compared with the velocity history at the fix's epoch, which the corrections since do not reach
# (after the car's constraint it was refused 3-4x as often)
SLOT_GPS = const(1)
SLOT_GPS_VEL = const(2)
SLOT_MAG = const(3)
SLOT_CAR = const(4)
# the steps with no filter work but the strapdown, where the JN collects its garbage (issue 17: a
# collection is ~0.4 M instructions on a board, so not in a cycle that propagates or fuses; twice in
# the interval, as its 10 cycles allocate a good part of what a 128 KiB heap has free)
SLOT_IDLE_A = const(5)
SLOT_IDLE_B = const(9)
# the step after the aiding's cycles where the misalignment's compensation of the last covariance
# interval, if no update took it to the nominal attitude, is applied (``Ekf.propagate``)
SLOT_PENDING = const(6)
# an update within 4 steps (40 ms) of the covariance step takes that step's covariance (``flush``):
# over 40 ms the transition is ~I and the process noise ~1e-4 of a fix's variance, and every
# measurement is compared with the nominal state at its own epoch anyway
LAG_STEPS = const(4)
ACC_SPAN_S = 0.2           # [s] the span of the velocity history the acceleration at a GPS epoch is taken over

DEG = math.pi / 180.0
G0 = 9.80665
CEP_TO_SIGMA = 1.0 / 1.1774     # circular normal: CEP = 1.1774 sigma per axis
SRC_GPS = const(0)
SRC_VEL = const(1)
SRC_MAG = const(2)
SRC_ZUPT = const(3)
SRC_NHC = const(4)
E_MAG = IM - IE            # the magnetometer's and the latency's places in ``Ekf.est``
H_MAG = (IA, IA + 1, IA + 2, IM)    # the heading update's row: the attitude's errors, the magnetometer's
E_LAT = IL - IE


class EkfParams:
    """Noise and model constants, derived from the unit configuration ``cfg`` (docs/ekf.md)."""

    def __init__(self, cfg):
        g = lambda k: cfg.get("gyro", k)       # noqa: E731
        a = lambda k: cfg.get("accel", k)      # noqa: E731
        p = lambda k: cfg.get("gps", k)        # noqa: E731
        self.q_g = (g("arw_deg_sqrt_h") * DEG / 60.0) ** 2                  # gyro ARW^2 [rad^2/s]
        self.q_a = (a("vrw_mps_sqrt_h") / 60.0) ** 2                         # VRW^2 [(m/s)^2/s]
        # bias random walks: the bias instability B as the random walk of equal Allan deviation at
        # tau = 250 s (K = 0.664 B sqrt(3 / tau)), plus the rate random walk
        k_bi = 0.664 * g("bias_instability_deg_h") * math.sqrt(3.0 / 250.0)        # [deg/h/sqrt(s)]
        self.q_bg = ((k_bi * k_bi + (g("rrw_deg_h_sqrt_h") / 60.0) ** 2)) * (DEG / 3600.0) ** 2
        k_ba = 0.664 * a("bias_instability_ug") * 1e-6 * G0 * math.sqrt(3.0 / 250.0)
        # the temperature model's residual: Tab. 7 gives its std over the calibration's span; taken
        # as linear in temperature, zero at the compensation's reference temperature, it is
        # sqrt(3) x that at the span's ends -- a cold start -- and falls from there to zero as the
        # unit warms: a slope per kelvin, one constant per accelerometer (error states IT; the
        # unit measures its temperatures: ``temperature``), or, from a JSD that sends none, a walk
        # of that variance per warm-up time
        th = [math.sqrt(3.0) * x * 1e-6 * G0 for x in a("thermal_residual_ug")]
        self.q_ba = [k_ba * k_ba + th[i] ** 2 / a("warmup_s") for i in range(3)]       # [(m/s^2)^2/s]
        self.q_ba_bi = k_ba * k_ba                                                    # [(m/s^2)^2/s]
        self.sig_slope = [th[i] / a("thermal_span_c") for i in range(3)]             # [m/s^2/K]
        self.t_ref = a("thermal_ref_c")                                               # [degC]
        self.q_slope_rel = 1.0 / 36000.0     # [1/s]: the slopes are constants but for a walk of their sigma in 10 h
        self.sig_ba_on = a("turn_on_bias_ug") * 1e-6 * G0                             # [m/s^2]
        self.sig_ba0 = [math.sqrt(self.sig_ba_on ** 2 + th[i] ** 2) for i in range(3)]   # no temperatures
        self.sig_bg0 = g("turn_on_bias_deg_h") * DEG / 3600.0
        # scale-factor and axis-misalignment residuals: attitude error variance per radian turned
        self.sf2 = (g("scale_factor_ppm") * 1e-6) ** 2
        self.sig_mis = g("axis_misalignment_deg") * DEG     # the x, y gyros' towards z: states (IMS) [rad]
        self.mis2 = self.sig_mis ** 2
        sc, vf = p("corr_sigma_m"), p("vertical_factor")
        tot = p("cep_m") * CEP_TO_SIGMA
        fast = math.sqrt(max(tot * tot - sc * sc, 0.25 * tot * tot))
        self.gps_tc_slow = p("corr_tc_s")                # [s]
        self.gps_sig_slow = (sc, sc, sc * vf)            # [m] N, E, D
        self.gps_sig_fast = (fast, fast, fast * vf)      # [m]
        self.gps_tc_fast = p("fast_tc_s")                # [s]
        self.gps_lat_jitter = p("latency_jitter_s")      # [s] 1-sigma
        # the latency's constant part: the configuration's figure is the prior, motion observes the
        # rest (a fix late by d lies v d behind); a slow walk lets it follow a changed receiver load
        self.gps_lat0 = p("latency_s")                   # [s]
        self.sig_lat0 = p("latency_sigma_s")             # [s]
        self.q_lat = self.sig_lat0 * self.sig_lat0 / 36000.0     # [s^2/s]: its sigma's worth in 10 h
        self.vel_sigma = p("vel_sigma_mps")
        self.lever = cfg.get("install", "gps_antenna_m")  # [m] body
        self.mag_sig_b = cfg.get("mag", "bias_sigma_deg") * DEG
        self.mag_tc = cfg.get("mag", "bias_tc_s")
        self.gate_sigma = cfg.get("filter", "gate_sigma")
        self.gate2 = self.gate_sigma ** 2              # the gate's sigmas squared (an innovation's test)
        m = cfg.get("install", "imu_to_vehicle_deg")
        self.mount0 = (m[1] * DEG, m[2] * DEG)           # the installation's measured mounting: pitch, yaw
        self.sig_mount = cfg.get("install", "imu_to_vehicle_sigma_deg") * DEG


def lever_ned(q, l, out):
    """The antenna lever arm ``l`` (body [m]) in NED with attitude ``q`` (C_nb l) into ``out``; returns C_nb."""
    c = quat_to_dcm(q)
    for i in range(3):
        out[i] = c[i][0] * l[0] + c[i][1] * l[1] + c[i][2] * l[2]
    return c


class Ekf:
    def __init__(self, params):
        self.p = params
        self.nav = Mechanisation()
        self.P, self.F, self.A2, self.M = (array("f", [0.0] * (N * N)) for _ in range(4))
        self.x, self.ph, self.k = (array("f", [0.0] * N) for _ in range(3))
        self.nzr = cov.transition_pattern()
        # x[IE:]'s estimates -- GPS position [m], magnetometer heading [rad], mounting [rad], GPS latency
        # [s], thermal slope [m/s^2/K], misalignment -- one array, an update adding them in one sum (issue 17):
        self.est = float_array(N - IE)
        v = memoryview(self.est)
        self.e_gps, self.mount, self.slope = v[0:3], v[IBM - IE:IBM - IE + 2], v[IT - IE:IT - IE + 3]
        self.est[E_LAT] = params.gps_lat0
        self.acc_n = 0                  # the covariance interval's steps so far, and the sums over it
        self.acc = float_array(13)      # of C_nb dt (9), f_n dt (3) [m/s] and dt (the interval [s])
        self.gps_updates = self.heading_updates = self.speed_updates = 0
        self.zupt_updates = self.nhc_updates = self.rejected = 0
        self.rejected_by = [0, 0, 0, 0, 0]      # gps, velocity, mag, zupt, nhc
        self.rot = float_array(4)               # body rotation per axis (signed) [rad] over the window (process_noise.StepNoise counts its steps)
        self.lever_n = [0.0, 0.0, 0.0]          # the antenna lever arm in NED now [m]
        self.sig_ba = [0.0, 0.0, 0.0]           # the accelerometer bias sigmas at the start [m/s^2]
        self.thermal = process_noise.TemperatureSteps()
        self.noise = process_noise.StepNoise()
        self.im = cov.interval_array(params.gps_tc_slow, params.mag_tc)
        self.mis = TurnMisalignment(v[IMS - IE:], self.x, self.rot, self.im)   # the gyros' misalignment to z (IMS)
        self.en = float_array(ET_N)           # the Earth's terms at a covariance step (``Mechanisation.earth_terms``)
        self.nhc_rows = meas.nhc_rows(self)     # a board's car-constraint rows on its FPU, or None
        n = self.nav                            # a board: the sums on its FPU (covariance_thumb.accumulate)
        self.acc_table = None if n.kt is None else cov.thumb_table(self.acc, n.c, n.fn, self.rot, n.w_in, n.st)

    # ------------------------------------------------------------------ start
    def init(self, t, lat, lon, h, roll, pitch, yaw, bg, sig_pos, sig_vel, sig_att, mag_share=1.0, sig_bg=None):
        """Start at time ``t`` [s] from the alignment with its sigmas (per axis, or one for all three) of
        position [m], velocity [m/s], attitude [rad], gyro bias [rad/s] (None: the configuration's
        turn-on bias); the accelerometer bias's from the configuration.  The levelling took the
        accelerometer bias for tilt, and the yaw (``mag_share`` of it from the magnetometer) carries
        the magnetometer's error: both correlations start in P (``covariance.alignment_correlations``)."""
        self.nav.init(t, lat, lon, h, roll, pitch, yaw, bg)
        P = self.P
        p = self.p
        for i in range(N * N):
            P[i] = 0.0
        for i in range(N - IE):
            self.est[i] = 0.0
        sb = self.sig_ba
        process_noise.thermal_prior(P, p, self.thermal, sb, self.slope)
        cov.block_variances(P, (sig_pos, sig_vel, sig_att, p.sig_bg0 if sig_bg is None else sig_bg, sb, p.gps_sig_slow))
        cov.alignment_correlations(P, quat_to_dcm(self.nav.q), sb, G0, mag_share, p.mag_sig_b)
        self.mount[0], self.mount[1] = p.mount0
        P[IBM * N + IBM] = P[(IBM + 1) * N + IBM + 1] = p.sig_mount * p.sig_mount
        self.mis.start(P, self.x, p.sig_mis, self.rot[2])
        self.est[E_LAT] = p.gps_lat0
        P[IL * N + IL] = p.sig_lat0 * p.sig_lat0
        self.acc[12] = 0.0
        self.acc_n = 0

    # ------------------------------------------------------------------ prediction
    def predict(self, t, w_b, f_b):
        """Advance to time ``t`` [s] with body rate ``w_b`` [rad/s] and specific force ``f_b`` [m/s^2]."""
        nav = self.nav
        dt = nav.step(t, w_b, f_b)
        if dt <= 0.0:
            return
        # accumulate the quantities of F over the covariance interval
        cov.accumulate(self.acc, nav.c, nav.fn, self.rot, w_b, dt, self.acc_table)
        self.acc_n += 1
        if self.acc_n >= COV_STEPS:
            self.propagate()
        elif self.mis.pending and self.acc_n == SLOT_PENDING:
            self._inject()

    def temperature(self, i, t_c):
        """Accelerometer ``i``'s internal temperature [degC] (the JSD's readings, every 10 s): its bias moves with it by the thermal slope."""
        self.thermal.temperature(i, t_c)

    def propagate(self):
        """The covariance over the interval (its mean C_nb, f_n); the misalignment's compensation into x."""
        T = self.acc[12]
        if T <= 0.0:
            return
        if self.mis.pending:            # x must be zero for the transition
            self._inject()
        m = self.im                     # the interval's means, rates and the model's constants
        cov.interval_means(self.acc, m)
        self.acc_n = 0
        nav = self.nav
        nav.earth_terms(self.en)        # the Earth's terms now: its rate and the transport rate
        cov.interval_rates(m, self.en)
        p = self.p
        rot = self.rot
        self.mis.turn()                 # the turn about body z over the interval, its rate into m
        cov.error_dynamics(self.F, m)
        P = self.P
        cov.propagate(P, self.F, self.A2, self.M, self.nzr, T)
        noise = self.noise.add(P, p, T, rot, self.thermal)
        self.mis.compensate()
        process_noise.thermal_steps(P, self.thermal, nav.ba, self.slope)
        noise.decay(self.est)

    def at_step(self):
        """The covariance was just propagated to now: the aiding fuses here (10 Hz) with no
        propagation of its own (fused whenever they came, ~27 Hz of them took most of the JN's time)."""
        return self.acc_n == 0

    def in_slot(self, k):
        """This is the ``k``-th step after a covariance step (``SLOT_*``: the JN's aiding's cycles)."""
        return self.acc_n == k

    def flush(self):
        """Propagate the covariance to the present before a measurement (unless <= LAG_STEPS old)."""
        if self.acc_n > LAG_STEPS:
            self.propagate()

    # ------------------------------------------------------------------ updates
    def _scalar(self, z, hidx, hval, r, src):
        """One scalar update z = H x + noise; False (counted, per source ``src``) if gated out.  On a
        board ``hval`` None: the row staged by a kernel (``covariance.staged_row``)."""
        if cov.scalar_update(self.P, self.x, self.ph, self.k, z, hidx, hval, r, self.p.gate2):
            return True
        self.rejected += 1
        self.rejected_by[src] += 1
        return False

    def update_gps(self, t_fix, lat, lon, h, dt_fix=0.2):
        """GPS position fix of time ``t_fix`` (lat/lon [rad], h ellipsoidal [m]): ``update_gps_deg``
        (a host's convenience: radians in double)."""
        return self.update_gps_deg(t_fix, lat / DEG, 0.0, lon / DEG, 0.0, h, dt_fix)

    def update_gps_deg(self, t_fix, lat_hi, lat_lo, lon_hi, lon_lo, h, dt_fix=0.2):
        """GPS position fix of time ``t_fix`` (lat/lon [deg] as two-floats, ``mcu_twin.twofloat``;
        h ellipsoidal [m]) of the antenna (the lever arm from the configuration), ``t_fix`` with
        the latency estimate ``gps_latency``: its error moves the fix along the velocity (H = -v);
        returns the number of axes accepted."""
        self.flush()
        la, lo, hh = self.nav.position_at(t_fix)
        dla, dlo = self.nav.offset_at(t_fix, lat_hi, lat_lo, lon_hi, lon_lo)
        rm, rn = earth.radii(la)
        lever_ned(self.nav.q, self.p.lever, self.lever_n)
        ln = self.lever_n
        z = (dla * DEG * (rm + hh) - ln[0] - self.e_gps[0],
             dlo * DEG * (rn + hh) * math.cos(la) - ln[1] - self.e_gps[1],
             -(h - hh) - ln[2] - self.e_gps[2])
        p = self.p
        infl = variance_factor(dt_fix, p.gps_tc_fast)       # the fast error, correlated over fixes
        v = self.nav.v
        ok = 0
        for i in range(3):
            s = p.gps_sig_fast[i]
            r = s * s * infl
            if i < 2:                          # the latency's jitter smears the fix along the track
                r += (v[i] * p.gps_lat_jitter) ** 2
            if self._scalar(z[i], (IP + i, IE + i, IL), (1.0, 1.0, -v[i]), r, SRC_GPS):
                ok += 1
        self._inject()
        if ok:
            self.gps_updates += 1
        return ok

    def update_velocity(self, t_fix, vn, ve, w_b):
        """GPS horizontal velocity [m/s] (speed and course over ground) of time ``t_fix``, of the
        antenna: v + C_nb (w x l), ``w_b`` the body rate [rad/s] less the bias; the latency's error
        enters as -a (the acceleration at the epoch)."""
        self.flush()
        nvn, nve = self.nav.velocity_at(t_fix)
        acn, ace = self.nav.acceleration_at(t_fix, ACC_SPAN_S)   # the latency's error: H = -a then
        an, ae = meas.lever_velocity(lever_ned(self.nav.q, self.p.lever, self.lever_n), self.p.lever, w_b)
        s2 = self.p.vel_sigma ** 2
        ok = self._scalar(vn - nvn - an, (IV, IL), (1.0, -acn), s2, SRC_VEL)
        ok = self._scalar(ve - nve - ae, (IV + 1, IL), (1.0, -ace), s2, SRC_VEL) and ok
        self._inject()
        if ok:
            self.speed_updates += 1
        return ok

    def update_zero_velocity(self, sigma):
        """The vehicle stands: velocity 0 in all three axes, noise ``sigma`` [m/s]."""
        self.flush()
        v = self.nav.v
        ok = 0
        for i in range(3):
            if self._scalar(-v[i], (IV + i,), (1.0,), sigma * sigma, SRC_ZUPT):
                ok += 1
        self._inject()
        if ok == 3:
            self.zupt_updates += 1
        return ok

    def update_mag(self, m_b, declination, sigma):
        """Magnetometer field ``m_b`` (body): the heading it gives through the *estimated* tilt
        (``measurements.mag_heading``), its error state included."""
        self.flush()
        z0, h = meas.mag_heading(self.nav, m_b, declination)
        return self._heading(self._scalar(z0 - self.est[E_MAG], H_MAG, (h[0], h[1], h[2], 1.0), sigma * sigma, SRC_MAG))

    def update_mag_staged(self):
        """``update_mag`` on a board: z, r, H in ``covariance.staged_row()`` (``aiding.mag``'s kernel, after ``flush``)."""
        return self._heading(self._scalar(None, H_MAG, None, None, SRC_MAG))

    def _heading(self, ok):
        self._inject()
        if ok:
            self.heading_updates += 1
        return ok

    def update_nhc(self, sigma_lat, sigma_vert):
        """The car's constraint: no velocity across or up in the vehicle frame, the mounting estimated (``measurements.nhc``)."""
        self.flush()
        ok = 0
        for k in (1, 2):
            if self.nhc_rows is not None:       # a board: the row staged on its FPU (the same words)
                self.nhc_rows.stage(k, sigma_lat, sigma_vert)
                ok += self._scalar(None, meas.NHC_H, None, None, SRC_NHC)
            else:
                z, hidx, hval = meas.nhc(self.nav, self.mount, k)
                sig = sigma_lat if k == 1 else sigma_vert
                ok += self._scalar(z, hidx, hval, sig * sig, SRC_NHC)
        self._inject()
        if ok:
            self.nhc_updates += 1
        return ok

    def _inject(self):
        """The error-state estimate into the nominal state; x back to zero."""
        x = self.x
        self.nav.correct(x)
        est = self.est
        if _combine is not None:        # a board: the bytecode's float32 sums, no float object
            _combine(est, x, IE, N - IE)
        else:
            for i in range(N - IE):
                est[i] += x[IE + i]
        self.mis.pending = False
        for i in range(N):
            x[i] = 0.0

    # ------------------------------------------------------------------ outputs
    @property
    def gps_latency(self):
        """The GPS latency estimate [s]: a fix's age at the JN's receipt."""
        return self.est[E_LAT]

    def covariance(self):
        """The error-state covariance (N x N flat float32, docs/ekf.md order)."""
        return self.P

    def sigma(self, i):
        """Standard deviation of error state ``i``."""
        return math.sqrt(max(0.0, self.P[i * N + i]))
