"""The EKF's process noise: what each error source adds to the covariance per step (docs/ekf.md).

``add`` puts one covariance step's noise into P (flat float32, ``nav.covariance`` layout) from the
filter's parameters (``nav.ekf.EkfParams``); ``ThermalWalk`` counts the accelerometers' measured
temperature changes, which drive their thermal residual's walk.  Nothing here allocates.
"""
from mcu_twin.nav.covariance import IE, IL, IM, N
from mcu_twin.nav.mechanisation import IA, IBA, IBG, IV

TEMP_STEP_C = 0.05         # [K] the smallest temperature change the thermal walk counts


class ThermalWalk:
    """Per accelerometer: the |temperature change| [K] since it was last taken.  A change below
    ``TEMP_STEP_C`` is held until it adds up, so the reading's noise does not walk the bias."""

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
        d = abs(t_c - self.ref[i])
        if d >= TEMP_STEP_C:
            self.moved[i] += d
            self.ref[i] = t_c


def add(P, p, T, rot, thermal, phi_e, phi_m):
    """One covariance step of ``T`` [s]: the white noises and walks, the Gauss-Markov states'
    driving noise (``phi_e``, ``phi_m``: their one-step decays), and the gyros' scale-factor and
    misalignment residuals -- an attitude error that grows with the angle turned (``rot``: |body
    rotation| per axis over the step [rad], reset here), scale factor on the axis turned about,
    misalignment on the others (a car's yaw turn leaks into roll and pitch): for the level car,
    body x, y ~ the horizontal errors, body z ~ the down one.  The accelerometers' thermal residual
    walks with ``thermal``'s temperature changes (reset here), or with time from a JSD that sends
    no temperatures."""
    rh = rot[0] + rot[1]
    q_h = p.sf2 * rh + p.mis2 * (rot[2] + rh)
    q_v = p.sf2 * rot[2] + p.mis2 * rh
    rot[0] = rot[1] = rot[2] = 0.0
    for i in range(3):
        P[(IV + i) * N + IV + i] += p.q_a * T
        P[(IA + i) * N + IA + i] += p.q_g * T + (q_v if i == 2 else q_h)
        P[(IBG + i) * N + IBG + i] += p.q_bg * T
        if thermal.seen & (1 << i):
            P[(IBA + i) * N + IBA + i] += p.q_ba_bi * T + p.q_ba_temp[i] * thermal.moved[i]
            thermal.moved[i] = 0.0
        else:
            P[(IBA + i) * N + IBA + i] += p.q_ba[i] * T
        s = p.gps_sig_slow[i]
        P[(IE + i) * N + IE + i] += s * s * (1.0 - phi_e * phi_e)
    P[IM * N + IM] += p.mag_sig_b * p.mag_sig_b * (1.0 - phi_m * phi_m)
    P[IL * N + IL] += p.q_lat * T
