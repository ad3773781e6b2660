"""The EKF's process noise: what each error source adds to the covariance per step (docs/ekf.md).

``StepNoise`` puts one covariance step's noise into P (flat float32, ``nav.covariance`` layout)
from the filter's parameters (``nav.ekf.EkfParams``); ``TemperatureSteps`` counts the
accelerometers' measured temperature changes, which move their bias by the thermal residual's
slope (``nav.covariance.thermal_shear``).  Nothing here makes a list a step; on a board a step
makes no object at all but on the rotation window's steps and at a new step length.
"""
import math
from array import array

from mcu_twin.compat import float_array

from mcu_twin.nav.covariance import IE, IL, IM, IT, N, thermal_shear
from mcu_twin.nav.mechanisation import IA, IBA, IBG, IV

try:                                    # a Cortex-M4F board: the diagonal's sums on its FPU
    from mcu_twin.nav.covariance_thumb import add_scaled as _add_scaled
    from mcu_twin.dsp.scale_thumb import COMBINE_MUL, combine as _combine
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _add_scaled = _combine = None

TEMP_STEP_C = 0.05         # [K] the smallest temperature change that moves the bias
# [s] the window the body's net rotation is taken over (scale factor, misalignment): longer than a
# car body's ride and pitch modes (~1-2 Hz), short against a turn
ROT_WINDOW_S = 2.0
ROT_WINDOW_STEPS = 20      # that window in the EKF's covariance steps (10 IMU samples of 10 ms): counted, not summed in float32


class TemperatureSteps:
    """Per accelerometer: the temperature change [K, signed] since it was last taken, and the
    temperature now (``ref``).  A change below ``TEMP_STEP_C`` is held until it adds up, so the
    reading's noise does not move the bias."""

    def __init__(self):
        self.ref = [0.0, 0.0, 0.0]         # the temperature last counted [degC]
        self.seen = 0                      # bit i: accelerometer i has sent one
        self.moved = [0.0, 0.0, 0.0]       # [K]

    def temperature(self, i, t_c):
        bit = 1 << i
        if not self.seen & bit:
            self.seen |= bit
            self.ref[i] = t_c
            return
        d = t_c - self.ref[i]
        if d >= TEMP_STEP_C or d <= -TEMP_STEP_C:
            self.moved[i] += d
            self.ref[i] = t_c

    def take(self, i):
        """Accelerometer ``i``'s change since the last ``take`` [K]; zero from then."""
        d = self.moved[i]
        self.moved[i] = 0.0
        return d


# the walks' diagonal words, whose increment is a rate times the step: velocity, gyro bias,
# accelerometer bias, thermal slope (three each), latency, then the attitude (three; on the rotation
# window's step with the window's noise, in bytecode) -- each array its count first
WALKS = array("H", [16] + [(b + i) * (N + 1) for b in (IV, IBG, IBA, IT) for i in range(3)]
              + [IL * (N + 1)] + [(IA + i) * (N + 1) for i in range(3)])
WALKS_NO_ATT = array("H", [13] + list(WALKS[1:14]))
# the Gauss-Markov states' diagonal words (increments from their one-step decays): GPS error x 3,
# magnetometer -- its count first
MARKOV = array("H", [4] + [(IE + i) * (N + 1) for i in range(3)] + [IM * (N + 1)])


class StepNoise:
    """One covariance step's process noise into P (``add``) without recomputing what does not
    change (a board's bytecode made ~85 float objects a step of it, 1.35 KB): the walks' rates
    once per thermal state, the Gauss-Markov states' increments once per step length (the step's
    float32 length changes in its last bits) -- the same floats, so the same sums as computing all
    at every step (on a board ``covariance_thumb.add_scaled``, elsewhere the loops).
    ``phis``: the Gauss-Markov states' one-step decays exp(-T / tau) for the step last added, per
    state (the GPS error's three, the magnetometer's: ``decay``)."""

    def __init__(self):
        self.T = -1.0
        self.seen = -1
        self.p = None
        self.steps = 0                     # the covariance steps since the rotation window was taken
        self.phis = float_array(4)
        self.rate = float_array(16)        # the walks' variance rates [unit^2/s], ``WALKS``' order
        self.markov = float_array(4)       # the Gauss-Markov states' increments, ``MARKOV``'s order
        self.tv = float_array(1)           # the step [s], for the kernel
        self.one = float_array(1)          # the Gauss-Markov increments' factor, for the kernel
        self.one[0] = 1.0

    def _rates(self, p, seen):
        self.p, self.seen, self.T = p, seen, -1.0
        r = self.rate
        for i in range(3):
            r[i] = p.q_a
            r[3 + i] = p.q_bg
            r[6 + i] = p.q_ba_bi if seen & (1 << i) else p.q_ba[i]
            s = p.sig_slope[i]
            r[9 + i] = s * s * p.q_slope_rel
            r[13 + i] = p.q_g
        r[12] = p.q_lat

    def _decays(self, p, T):
        self.T = T
        phi_e = math.exp(-T / p.gps_tc_slow)
        phi_m = math.exp(-T / p.mag_tc)
        ph = self.phis
        ph[0] = ph[1] = ph[2] = phi_e
        ph[3] = phi_m
        g = self.markov
        for i in range(3):
            s = p.gps_sig_slow[i]
            g[i] = s * s * (1.0 - phi_e * phi_e)
        g[3] = p.mag_sig_b * p.mag_sig_b * (1.0 - phi_m * phi_m)

    def decay(self, est):
        """The Gauss-Markov states' estimates (``est``: the filter's from state IE on, ``Ekf.est``)
        decayed over the step last added -- on a board by ``scale_thumb.combine``, no float object."""
        if _combine is not None:
            _combine(est, self.phis, 0, (IM - IE + 1) | COMBINE_MUL)
        else:
            ph = self.phis
            for i in range(IM - IE + 1):
                est[i] *= ph[i]

    def add(self, P, p, T, rot, thermal):
        """One covariance step of ``T`` [s]: the white noises and walks, the Gauss-Markov states'
        driving noise (their decays ``phis``), and the gyros' scale-factor and
        misalignment residuals -- an attitude error that grows with the net angle turned (``rot``:
        the body's signed rotation per axis [rad], taken and reset every ``ROT_WINDOW_STEPS``
        steps: ``rotation_noise``), scale factor on the axis turned about,
        misalignment on the others (a car's yaw turn leaks into roll and pitch: the misalignment
        states' part, not noise here): for the level car, body x, y ~ the horizontal errors, body
        z ~ the down one.  The accelerometers' bias walks by its instability; with no temperatures
        from the JSD (``thermal``: none seen) by the thermal residual too, over the warm-up time
        (with them, the slope states carry it: the caller's ``thermal_shear``).  Returns self."""
        if thermal.seen != self.seen or p is not self.p:
            self._rates(p, thermal.seen)
        if T != self.T:
            self._decays(p, T)
        self.steps += 1
        window = self.steps >= ROT_WINDOW_STEPS
        walks = WALKS_NO_ATT if window else WALKS
        rate, markov = self.rate, self.markov
        if _add_scaled is not None:         # a board: the same sums on its FPU (x 1 is exact)
            tv = self.tv
            tv[0] = T
            _add_scaled(P, walks, rate, tv)
            _add_scaled(P, MARKOV, markov, self.one)
        else:
            for k in range(walks[0]):
                P[walks[1 + k]] += rate[k] * T
            for k in range(4):
                P[MARKOV[1 + k]] += markov[k]
        if window:                          # the attitude's walk and the window's noise, one sum each
            self.steps = 0
            q_h, q_v = rotation_noise(p, rot, True)
            for i in range(3):
                P[(IA + i) * N + IA + i] += p.q_g * T + (q_v if i == 2 else q_h)
        return self


def rotation_noise(p, rot, mis_states=False):
    """The attitude error variance [rad^2] the gyros' scale-factor and misalignment residuals add
    over a window in which the body turned by ``rot`` (signed, per body axis [rad]; [3] the
    window's span): horizontal (``q_h``), down (``q_v``); the window is taken -- ``rot`` reset to
    zero.  ``mis_states``: the x and y gyros' misalignment to z is estimated (the EKF's error
    states ``IMS``), so the yaw turn's leak into the horizontal is not noise (the smoother, without
    them, takes it as noise).  The error follows the *net* angle turned -- a turn adds it, the
    body's oscillation on its suspension and the engine's vibration, back and forth within the
    window, do not (summing |rate| dt made 13 rad of roll/pitch "turning" of a 30 min drive, a
    0.18 deg yaw sigma from a 0.05 deg misalignment that moves the yaw by ~0.0001 deg)."""
    r0, r1, r2 = abs(rot[0]), abs(rot[1]), abs(rot[2])
    rot[0] = rot[1] = rot[2] = 0.0
    rot[3] = 0
    rh = r0 + r1
    q_h = (p.sf2 + p.mis2) * rh
    if not mis_states:
        q_h += p.mis2 * r2
    return q_h, p.sf2 * r2 + p.mis2 * rh


def thermal_prior(P, p, thermal, sig_ba, slope):
    """The accelerometer biases' start (``Ekf.init``): turn-on + the thermal slope times the
    distance from the reference temperature -- ``sig_ba`` per axis [m/s^2], and its covariance
    with the slope into P; without a temperature yet, the cold-start sigma.  ``slope``: the
    estimates, reset."""
    for i in range(3):
        slope[i] = 0.0
        ss = p.sig_slope[i]
        P[(IT + i) * N + IT + i] = ss * ss
        thermal.take(i)                        # the alignment's bias is that of the temperature now
        if thermal.seen & (1 << i):
            u = thermal.ref[i] - p.t_ref
            sig_ba[i] = math.sqrt(p.sig_ba_on * p.sig_ba_on + ss * ss * u * u)
            P[(IBA + i) * N + IT + i] = P[(IT + i) * N + IBA + i] = ss * ss * u
        else:
            sig_ba[i] = p.sig_ba0[i]


def thermal_steps(P, thermal, ba, slope):
    """The temperature changes since the last step: each accelerometer's bias (``ba``, the
    nominal [m/s^2]) and its error follow by the slope (``nav.covariance.thermal_shear``)."""
    for i in range(3):
        d = thermal.take(i)                    # (no change counts before an axis's first reading)
        if d != 0.0:
            thermal_shear(P, i, d)
            ba[i] += slope[i] * d
