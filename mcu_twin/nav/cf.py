"""Complementary-filter mode ("CF start", SPEC 6): the same strapdown, fixed-gain corrections.

Position/velocity: a second-order loop on the GPS position error (natural
period ``tau_pos``, damping 0.7): p += k1 e, v += k2 e per fix.  Heading: a
first-order loop on the magnetometer heading (``tau_yaw``).  Gyro bias on yaw
is integrated from the heading error.  Roll and pitch are kept level by the
velocity loop (the strapdown's tilt errors show up as velocity errors the GPS
loop removes).  No covariance: the standard deviations it reports are those of
the last EKF state and must not be used.
"""
import math

from mcu_twin.nav import earth
from mcu_twin.nav.attitude import qmul, qnormalize, qrot


class ComplementaryFilter:
    def __init__(self, nav, tau_pos=20.0, tau_yaw=10.0, dt_fix=0.2, dt_heading=0.1):
        self.nav = nav                       # an Ekf used for its nominal state and mechanisation
        wn = 2.0 * math.pi / tau_pos
        self.k1 = 2.0 * 0.7 * wn * dt_fix
        self.k2 = wn * wn * dt_fix
        self.ky = dt_heading / tau_yaw
        self.kb = dt_heading / (tau_yaw * tau_yaw)    # [1/s]: bias correction per update = kb * error
        self.gps_updates = 0
        self.heading_updates = 0

    def predict(self, t, w_b, f_b):
        n = self.nav
        n._acc_n = 0                          # no covariance work in this mode
        n._acc_T = 0.0
        n.predict(t, w_b, f_b)

    def update_gps(self, t_fix, lat, lon, h, sig=None, dt_fix=0.2):
        n = self.nav
        la, lo, hh = n.position_at(t_fix)
        rm, rn = earth.radii(la)
        e = ((lat - la) * (rm + hh), (lon - lo) * (rn + hh) * math.cos(la), -(h - hh))
        n.lat += self.k1 * e[0] / (rm + n.h)
        n.lon += self.k1 * e[1] / ((rn + n.h) * math.cos(n.lat))
        n.h -= self.k1 * e[2]
        for i in range(3):
            n.v[i] += self.k2 * e[i]
        self.gps_updates += 1
        return 3

    def update_speed(self, t_fix, speed, sigma):
        return False                          # the position loop already damps velocity

    def update_heading(self, psi_meas, sigma):
        n = self.nav
        _, _, y = n.euler()
        d = math.atan2(math.sin(psi_meas - y), math.cos(psi_meas - y))
        n.q = qnormalize(qmul(qrot(0.0, 0.0, self.ky * d), n.q))
        n.bg[2] -= self.kb * d
        self.heading_updates += 1
        return True
