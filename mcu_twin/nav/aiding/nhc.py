"""The car's non-holonomic constraint: its wheels do not move it sideways or up (docs/ekf.md).

In the filter's slot for the car (``Ekf.in_slot(SLOT_CAR)``: 10 Hz), while the car moves (filter speed above
``nhc_min_speed_mps``) and does not turn hard
(|yaw rate| below ``nhc_max_yaw_rate_dps``: in a hard turn the tyres slip and the IMU, ahead of
the rear axle, moves sideways), the velocity across and up in the vehicle frame is zero with
noise ``nhc_lateral_mps`` / ``nhc_vertical_mps`` (road, suspension, slip).  That noise is no
white noise: the suspension pitches the body for as long as the car brakes, it slips for as long
as it turns -- ``nhc_corr_s``; taken at 10 Hz, each constraint's variance is inflated by
``correlated.variance_factor`` (as the GPS fix's fast error, ``Ekf.update_gps_deg``), so a braking
does not make the filter sure of its vertical velocity.  The IMU-to-vehicle mounting is
estimated by the filter (``Ekf.update_nhc``).  Thresholds: the unit configuration.
"""
import math

from mcu_twin.nav.aiding.correlated import variance_factor
from mcu_twin.nav.ekf import SLOT_CAR

DEG = math.pi / 180.0
STEP_S = 0.1               # [s] the constraint's cadence: the filter's slot for the car (10 Hz)


class NhcAiding:
    def __init__(self, cfg):
        f = lambda k: cfg.get("filter", k)      # noqa: E731
        self.on = f("nhc") > 0
        k = math.sqrt(variance_factor(STEP_S, f("nhc_corr_s")))
        self.sig_lat, self.sig_vert = f("nhc_lateral_mps") * k, f("nhc_vertical_mps") * k
        self.v_min = f("nhc_min_speed_mps")
        self.w_max = f("nhc_max_yaw_rate_dps") * DEG

    def fuse(self, nav, w_b):
        """One IMU sample; ``w_b`` the body rate less the bias [rad/s]."""
        if not self.on or not nav.in_slot(SLOT_CAR):
            return
        v = nav.nav.v
        if v[0] * v[0] + v[1] * v[1] > self.v_min * self.v_min and abs(w_b[2]) < self.w_max:
            nav.update_nhc(self.sig_lat, self.sig_vert)
