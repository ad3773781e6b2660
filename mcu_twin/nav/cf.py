"""Complementary-filter mode ("CF start", SPEC 6): the same strapdown, fixed-gain corrections.

Position/velocity: a second-order loop on the GPS position error (natural period ``tau_pos``,
damping 0.7): p += k1 e, v += k2 e per fix.  Heading: a first-order loop on the magnetometer
heading (``tau_yaw``).  Gyro bias on yaw is integrated from the heading error.  Roll and pitch are
kept level by the velocity loop (the strapdown's tilt errors show up as velocity errors the GPS
loop removes).  No covariance: ``covariance()`` is None and ``sigma`` NaN, and the unit announces
an output layout without standard deviations.  Implements the navigation-filter interface of
``nav.ekf``.
"""
import math
from array import array

from mcu_twin.nav import earth
from mcu_twin.nav.attitude import heading_of
from mcu_twin.nav.mechanisation import DEG, IA, IBG, IP, IV, N_NAV, Mechanisation


class ComplementaryFilter:
    def __init__(self, tau_pos=20.0, tau_yaw=10.0, dt_fix=0.2, dt_heading=0.1, gps_latency=0.0):
        self.nav = Mechanisation()
        self.gps_latency = gps_latency                # [s] the configuration's, not refined
        wn = 2.0 * math.pi / tau_pos
        self.k1 = 2.0 * 0.7 * wn * dt_fix
        self.k2 = wn * wn * dt_fix
        self.ky = dt_heading / tau_yaw
        self.kb = dt_heading / (tau_yaw * tau_yaw)    # [1/s]: bias correction per update = kb * error
        self.x = array("f", [0.0] * N_NAV)            # the correction of one update (mechanisation layout)
        self.gps_updates = 0
        self.heading_updates = 0
        self.speed_updates = 0
        self.zupt_updates = 0
        self.nhc_updates = 0
        self.rejected = 0
        self.rejected_by = [0, 0, 0, 0, 0]

    def init(self, t, lat, lon, h, roll, pitch, yaw, bg, sig_pos=None, sig_vel=None, sig_att=None, mag_share=1.0,
             sig_bg=None):
        """Start from the alignment (the sigmas are the EKF's; a fixed-gain filter has no use for them)."""
        self.nav.init(t, lat, lon, h, roll, pitch, yaw, bg)

    def predict(self, t, w_b, f_b):
        self.nav.step(t, w_b, f_b)

    def at_step(self):
        """Always: a fixed-gain filter has no covariance step to wait for."""
        return True

    def in_slot(self, k):
        """Always (``at_step``)."""
        return True

    def temperature(self, i, t_c):
        """An accelerometer temperature (no use without a covariance)."""

    def _correct(self):
        x = self.x
        self.nav.correct(x)
        for i in range(N_NAV):
            x[i] = 0.0

    def update_gps(self, t_fix, lat, lon, h, dt_fix=0.2):
        """A fix in radians (a host's convenience): ``update_gps_deg``."""
        return self.update_gps_deg(t_fix, lat / DEG, 0.0, lon / DEG, 0.0, h, dt_fix)

    def update_gps_deg(self, t_fix, lat_hi, lat_lo, lon_hi, lon_lo, h, dt_fix=0.2):
        """A fix (lat/lon [deg] two-floats, h [m]) into the position loop."""
        n = self.nav
        la, lo, hh = n.position_at(t_fix)
        dla, dlo = n.offset_at(t_fix, lat_hi, lat_lo, lon_hi, lon_lo)
        rm, rn = earth.radii(la)
        e = (dla * DEG * (rm + hh), dlo * DEG * (rn + hh) * math.cos(la), -(h - hh))
        x = self.x
        for i in range(3):
            x[IP + i] = self.k1 * e[i]
            x[IV + i] = self.k2 * e[i]
        self._correct()
        self.gps_updates += 1
        return 3

    def update_velocity(self, t_fix, vn, ve, w_b):
        return False                          # the position loop already damps velocity

    def update_zero_velocity(self, sigma):
        return 0

    def update_nhc(self, sigma_lat, sigma_vert):
        return 0

    def update_mag(self, m_b, declination, sigma):
        """The magnetometer's tilt-compensated heading (+ declination) into the heading loop."""
        r, p_, y = self.nav.euler()
        psi = heading_of(m_b, r, p_) + declination
        d = math.atan2(math.sin(psi - y), math.cos(psi - y))
        x = self.x
        x[IA + 2] = self.ky * d
        x[IBG + 2] = -self.kb * d
        self._correct()
        self.heading_updates += 1
        return True

    def covariance(self):
        return None

    def sigma(self, i):
        return float("nan")
