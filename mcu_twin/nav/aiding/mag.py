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
from array import array

from mcu_twin.link.jsd_data import IMU_DELAY_S
from mcu_twin.nav import covariance
from mcu_twin.nav.attitude import heading_of
from mcu_twin.nav.ekf import SLOT_MAG
from mcu_twin.nav.output import EULER_K_WORDS

try:                                    # a Cortex-M4F board: the heading and its update's row on its FPU
    from mcu_twin.nav.angles_thumb import MODE_HEADING, MODE_ROW, W_AGE, W_DECL, W_HDG, W_LEN, W_SIG2, W_TN, W_TS
    from mcu_twin.nav.angles_thumb import angles as _angles
    from mcu_twin.dsp.scale_thumb import copy_pairs as _copy_pairs, table as _table
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _angles = None

DEG = math.pi / 180.0
AGE_JITTER_S = 0.0029       # [s] the magnetometer sample waits 0..10 ms for the next JSD cycle
EVERY = 10                  # samples per heading update (100 Hz -> 10 Hz)
PAIRS_M = bytes((3, 0, 0, 1, 1, 2, 2))     # the sample into the kernel's work array (``scale_thumb.copy_pairs``)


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
        self.w = self.tab = self.tab_of = self.tab_d = None     # a board's: the kernel's work array, its addresses and theirs
        if _angles is not None:
            self.w = array("f", [0.0] * W_LEN)
            self.w[W_DECL], self.w[W_SIG2], self.w[W_AGE] = self.declination, self.sigma * self.sigma, AGE_JITTER_S
            self.k = EULER_K_WORDS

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
            if self._board(nav, d):
                w = self.w
                w[W_TS] = self.t
                if isinstance(m, array):
                    _copy_pairs(w, m, PAIRS_M)
                else:
                    w[0], w[1], w[2] = m
            else:
                self.m = (m[0], m[1], m[2])
        e = None
        if self.pending and not self.shown and nav.nav.t >= self.t:
            self.shown = True                       # the output's heading at the sample's epoch
            if self.tab is not None:
                _angles(self.tab, self.w, self.k, MODE_HEADING)
                self.heading_deg = self.w[W_HDG]
            else:
                e = nav.nav.euler()
                self.heading_deg = (heading_of(self.m, e[0], e[1]) + self.declination) / DEG % 360.0
        if self.shown and nav.in_slot(SLOT_MAG):
            self.pending = self.shown = False
            if self.tab is not None:                # the same on the FPU, no float object
                nav.flush()
                self.w[W_TN] = nav.nav.t
                _angles(self.tab, self.w, self.k, MODE_ROW)
                nav.update_mag_staged()
                return
            r, p_, _ = e if e is not None else nav.nav.euler()     # once, when both fall in one step
            # the sample's age jitters by one JSD cycle: at a yaw rate that is heading noise of its own
            sr, cr = math.sin(r), math.cos(r)
            rate = (d.gyr[1] * sr + d.gyr[2] * cr) / math.cos(p_) * DEG
            jit = rate * AGE_JITTER_S
            # the heading then, brought to now by the yaw turned since the epoch
            nav.update_mag(self.m, self.declination + rate * (nav.nav.t - self.t),
                           math.sqrt(self.sigma * self.sigma + jit * jit))

    def _board(self, nav, d):
        """A board with an EKF (``Ekf.update_mag_staged``): the kernel's addresses of the filter's
        attitude and slow states, the covariance's staged row and the body rate, kept while they are
        these arrays (the JN makes its filter anew at an alignment)."""
        if self.w is None or covariance.staged_row() is None or not hasattr(nav, "update_mag_staged"):
            self.tab = None
        elif self.tab_of is not nav or self.tab_d is not d:
            self.tab = _table(nav.nav.q, covariance.staged_row(), d.gyr, nav.est)
            self.tab_of, self.tab_d = nav, d
        return self.tab is not None
