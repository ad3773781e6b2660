"""Magnetometer heading aiding (SPEC 6): the field at 10 Hz, fused once the filter has reached its time.

Every 10th sample is taken with its epoch -- receipt minus the HMR-2300's latency, the
sample being ~10 ms old on average -- and fused in the filter's first magnetometer slot
(``Ekf.in_slot(SLOT_MAG)``, 30 ms after a covariance step, 10 Hz) past that epoch, the yaw turned
since then added to its heading.
Its noise: the configuration's ``mag.heading_sigma_deg``, correlated over ``heading_corr_s`` (so
each 10 Hz sample counts as sigma sqrt(corr x 10 Hz)), and the 0-10 ms jitter of the
sample's age (it waits for the next JSD cycle: sigma 2.9 ms) times the yaw rate; its correlated
error (residual iron, mounting, the declination model) is a state of the filter.  The declination
is the configuration's (a magnetic model at the site).  ``heading_deg`` keeps the last
tilt-compensated magnetic heading (+ declination) for the output message.
"""
import math

from mcu_twin.link.jsd_data import IMU_DELAY_S
from mcu_twin.nav.attitude import heading_of
from mcu_twin.nav.ekf import SLOT_MAG

DEG = math.pi / 180.0
AGE_JITTER_S = 0.0029       # [s] the magnetometer sample waits 0..10 ms for the next JSD cycle
EVERY = 10                  # samples per heading update (100 Hz -> 10 Hz)


class MagAiding:
    def __init__(self, cfg):
        self.declination = cfg.get("site", "declination_deg") * DEG    # [rad]
        self.latency = cfg.get("mag", "latency_s")                       # [s]
        # the heading error is correlated over ~heading_corr_s (it changes with the heading, in
        # turns): taken at 10 Hz as if white, its weight is that of sigma sqrt(corr x 10 Hz)
        self.sigma = cfg.get("mag", "heading_sigma_deg") * DEG * math.sqrt(cfg.get("mag", "heading_corr_s") * 10.0)
        self.pending = False
        self.shown = False                          # the pending sample's heading is in heading_deg
        self.t = 0.0                                # epoch of the pending sample [s]
        self.m = (0.0, 0.0, 0.0)                    # the pending sample [mGauss]
        self.heading_deg = 0.0

    def rebase(self, shift_s):
        self.t -= shift_s

    def fuse(self, nav, d, t, cal):
        """Take a sample of ``d`` (``link.jsd_data.JsdData``), corrected by ``cal``
        (``nav.mag_cal.MagCalibration``), and fuse it once ``nav``'s time (now ``t``) has reached
        its epoch."""
        if d.have_mag and d.mag_count >= EVERY and not self.pending:
            d.mag_count = 0
            self.pending = True
            self.t = t + IMU_DELAY_S - d.age_s(d.mag_rx_us) - self.latency
            m = cal.correct(d.mag)
            self.m = (m[0], m[1], m[2])
        e = None
        if self.pending and not self.shown and nav.nav.t >= self.t:
            self.shown = True                       # the output's heading at the sample's epoch
            e = nav.nav.euler()
            self.heading_deg = (heading_of(self.m, e[0], e[1]) + self.declination) / DEG % 360.0
        if self.shown and nav.in_slot(SLOT_MAG):
            self.pending = self.shown = False
            r, p_, _ = e if e is not None else nav.nav.euler()     # once, when both fall in one step
            # the sample's age jitters by one JSD cycle: at a yaw rate that is heading noise of its own
            sr, cr = math.sin(r), math.cos(r)
            rate = (d.gyr[1] * sr + d.gyr[2] * cr) / math.cos(p_) * DEG
            jit = rate * AGE_JITTER_S
            # the heading then, brought to now by the yaw turned since the epoch
            nav.update_mag(self.m, self.declination + rate * (nav.nav.t - self.t),
                           math.sqrt(self.sigma * self.sigma + jit * jit))
