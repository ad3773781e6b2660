"""Zero-velocity updates: the car stands at a light (docs/ekf.md).

The receiver says the car stands -- its latest speed, at most ``FRESH_S`` old, below
``zupt_gps_speed_mps`` -- and the IMU agrees: the body rates, smoothed over ~0.1 s, are within
``zupt_gyro_dps`` of the filter's bias, and the horizontal specific force, smoothed over ~0.1 s,
is within ``zupt_acc_g`` of its own ~2 s mean (pulling away changes it by the acceleration at
once; an engine's vibration, smoothed, does not).  After ``WINDOW`` such IMU samples (0.5 s at
100 Hz) the filter takes v = 0 in its slot for the car (``Ekf.in_slot(SLOT_CAR)``: 10 Hz), sigma
``zupt_sigma_mps`` inflated for an error correlated over ``zupt_corr_s`` (0: white, the default)
as the car's constraint is.  Thresholds: the unit configuration.
"""
import math
from array import array

from mcu_twin.compat import const, float_array
from mcu_twin.nav.aiding.correlated import variance_factor
from mcu_twin.nav.ekf import SLOT_CAR

try:                                    # a Cortex-M4F board: the smoothing on its FPU (zupt_thumb)
    from mcu_twin.nav.aiding.zupt_thumb import smooth as _smooth
    from mcu_twin.dsp.scale_thumb import table as _table
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _smooth = _table = None

WINDOW = const(50)
FRESH_S = 0.5              # [s]
K_FAST = 0.1               # smoothing per 100 Hz sample: ~0.1 s
K_SLOW = 0.005             # ~2 s
DEG = math.pi / 180.0
STEP_S = 0.1               # [s] the updates' cadence: the filter's slot for the car (10 Hz)


class ZuptAiding:
    def __init__(self, cfg):
        self.on = cfg.get("filter", "zupt") > 0
        # the car rocks at rest (suspension, engine) for seconds, not white: ``zupt_corr_s``
        self.sigma = cfg.get("filter", "zupt_sigma_mps") * math.sqrt(variance_factor(STEP_S, cfg.get("filter", "zupt_corr_s")))
        self.w_max = cfg.get("filter", "zupt_gyro_dps") * DEG       # [rad/s]
        self.f_max = cfg.get("filter", "zupt_acc_g")                # [g]
        self.v_max = cfg.get("filter", "zupt_gps_speed_mps")
        self.w = float_array(3)            # smoothed |body rate - bias| [rad/s]
        self.f_fast = float_array(2)       # smoothed body x, y specific force [g]
        self.f_slow = float_array(2)
        self.k = array("f", [K_FAST, K_SLOW, self.w_max, self.f_max])   # the kernel's constants
        self.tab = self.tab_of = self.tab_a = None  # its addresses, and the arrays they were taken of
        self.quiet = 0                     # consecutive quiet samples
        self.standing = False

    def fuse(self, nav, gps, d, t, w_b):
        """One IMU sample: ``w_b`` the body rate less the bias [rad/s], ``d.acc`` [g]."""
        if not self.on:
            return
        w, a = self.w, d.acc            # (pairs: a 4-name assignment builds a tuple on MicroPython)
        ff, fs = self.f_fast, self.f_slow
        if _smooth is not None and isinstance(w_b, array):     # a board: the same operations, no float object
            if self.tab_of is not w_b or self.tab_a is not a:
                self.tab, self.tab_of, self.tab_a = _table(w, ff, fs, w_b, a, self.k), w_b, a
            quiet = _smooth(self.tab) == 1
        else:
            quiet = True
            for i in range(3):
                w[i] += K_FAST * (abs(w_b[i]) - w[i])
                if w[i] > self.w_max:
                    quiet = False
            for i in range(2):
                ff[i] += K_FAST * (a[i] - ff[i])
                fs[i] += K_SLOW * (a[i] - fs[i])
                if abs(ff[i] - fs[i]) > self.f_max:
                    quiet = False
        self.quiet = self.quiet + 1 if quiet else 0
        self.standing = self.quiet >= WINDOW and gps.slow(d, t, self.v_max, FRESH_S)
        if self.standing and nav.in_slot(SLOT_CAR):
            nav.update_zero_velocity(self.sigma)
