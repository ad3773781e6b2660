"""The EKF's process noise: what each error source adds to the covariance per step (docs/ekf.md).

``add`` puts one covariance step's noise into P (flat float32, ``nav.covariance`` layout) from the
filter's parameters (``nav.ekf.EkfParams``); ``TemperatureSteps`` counts the accelerometers'
measured temperature changes, which move their bias by the thermal residual's slope
(``nav.covariance.thermal_shear``).  Nothing here allocates.
"""
import math

from mcu_twin.nav.covariance import IE, IL, IM, IT, N, thermal_shear
from mcu_twin.nav.mechanisation import IA, IBA, IBG, IV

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


def add(P, p, T, rot, thermal, phi_e, phi_m):
    """One covariance step of ``T`` [s]: the white noises and walks, the Gauss-Markov states'
    driving noise (``phi_e``, ``phi_m``: their one-step decays), and the gyros' scale-factor and
    misalignment residuals -- an attitude error that grows with the net angle turned (``rot``: the
    body's signed rotation per axis [rad] and [3] the steps it spans, taken and reset at
    ``ROT_WINDOW_STEPS``: ``rotation_noise``), scale factor on the axis turned about,
    misalignment on the others (a car's yaw turn leaks into roll and pitch: the misalignment
    states' part, not noise here): for the level car,
    body x, y ~ the horizontal errors, body z ~ the down one.  The accelerometers' bias walks by
    its instability; with no temperatures from the JSD (``thermal``: none seen) by the thermal
    residual too, over the warm-up time (with them, the slope states carry it: the caller's
    ``thermal_shear``)."""
    rot[3] += 1
    if rot[3] >= ROT_WINDOW_STEPS:
        q_h, q_v = rotation_noise(p, rot, True)
    else:
        q_h = q_v = 0.0
    for i in range(3):
        P[(IV + i) * N + IV + i] += p.q_a * T
        P[(IA + i) * N + IA + i] += p.q_g * T + (q_v if i == 2 else q_h)
        P[(IBG + i) * N + IBG + i] += p.q_bg * T
        if thermal.seen & (1 << i):
            P[(IBA + i) * N + IBA + i] += p.q_ba_bi * T
        else:
            P[(IBA + i) * N + IBA + i] += p.q_ba[i] * T
        s = p.gps_sig_slow[i]
        P[(IE + i) * N + IE + i] += s * s * (1.0 - phi_e * phi_e)
        s = p.sig_slope[i]
        P[(IT + i) * N + IT + i] += s * s * p.q_slope_rel * T
    P[IM * N + IM] += p.mag_sig_b * p.mag_sig_b * (1.0 - phi_m * phi_m)
    P[IL * N + IL] += p.q_lat * T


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
