"""Strapdown inertial navigation on WGS-84 from angle/velocity increments.

An independent reference integrator (double precision, quaternion attitude)
used to check the truth generator and, later, as the "gyro integration"
heading source.  Per step k with increments dtheta, dvel over dt:

* attitude: q_nb <- q_n(k-1)n(k)^* . q_nb . q(dtheta + coning),
  coning = dtheta_prev x dtheta / 12; n-frame rotation zeta = (w_ie + w_en) dt
  at the mid-epoch;
* velocity: dv_sf = (I - [zeta x]/2) C_nb(k-1) (dvel + dtheta x dvel / 2 + sculling),
  sculling = (dtheta_prev x dvel + dvel_prev x dtheta) / 12;
  v <- v + dv_sf + (g_n - (2 w_ie + w_en) x v)_mid dt  (mid values extrapolated);
* position: trapezoid in (lat, lon, h).
"""
import math

from mcu_twin.nav import earth
from mcu_twin.nav.attitude import qmul, qnormalize, qrot, quat_from_euler, quat_to_dcm


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class Strapdown:
    """State: lat, lon [rad], h [m], vel_n [m/s], q_nb."""

    def __init__(self, lat, lon, h, vel_n, roll, pitch, yaw):
        self.lat, self.lon, self.h = lat, lon, h
        self.v = tuple(vel_n)
        self.q = quat_from_euler(roll, pitch, yaw)
        self._dth_prev = (0.0, 0.0, 0.0)
        self._dv_prev = (0.0, 0.0, 0.0)
        self._dv_nav_prev = None

    def _rates(self, lat, h, v):
        rm, rn = earth.radii(lat)
        return rm, rn, earth.earth_rate_n(lat), earth.transport_rate_n(lat, h, v[0], v[1])

    def step(self, dth, dv, dt):
        lat, h, v = self.lat, self.h, self.v
        # mid-epoch extrapolation of the navigation state
        dvp = self._dv_nav_prev or (0.0, 0.0, 0.0)
        v_mid = tuple(v[i] + 0.5 * dvp[i] for i in range(3))
        rm, rn = earth.radii(lat)
        lat_mid = lat + 0.5 * v_mid[0] / (rm + h) * dt
        h_mid = h - 0.5 * v_mid[2] * dt
        _, _, wie, wen = self._rates(lat_mid, h_mid, v_mid)
        zeta = tuple((wie[i] + wen[i]) * dt for i in range(3))
        # velocity
        rot = _cross(dth, dv)
        scul = _cross(self._dth_prev, dv)
        scul2 = _cross(self._dv_prev, dth)
        dvb = tuple(dv[i] + 0.5 * rot[i] + (scul[i] + scul2[i]) / 12.0 for i in range(3))
        c = quat_to_dcm(self.q)
        dvn = tuple(c[i][0] * dvb[0] + c[i][1] * dvb[1] + c[i][2] * dvb[2] for i in range(3))
        zx = _cross(zeta, dvn)
        dvn = tuple(dvn[i] - 0.5 * zx[i] for i in range(3))
        g = earth.gravity(lat_mid, h_mid)
        cor = _cross(tuple(2.0 * wie[i] + wen[i] for i in range(3)), v_mid)
        v_new = (v[0] + dvn[0] - cor[0] * dt, v[1] + dvn[1] - cor[1] * dt, v[2] + dvn[2] + (g - cor[2]) * dt)
        self._dv_nav_prev = tuple(v_new[i] - v[i] for i in range(3))
        # attitude
        con = _cross(self._dth_prev, dth)
        phi = tuple(dth[i] + con[i] / 12.0 for i in range(3))
        q = qmul(qrot(-zeta[0], -zeta[1], -zeta[2]), qmul(self.q, qrot(*phi)))
        self.q = qnormalize(q)
        # position (trapezoid)
        h_new = h - 0.5 * (v[2] + v_new[2]) * dt
        h_m = 0.5 * (h + h_new)
        lat_new = lat + 0.5 * (v[0] + v_new[0]) / (rm + h_m) * dt
        rm2, rn2 = earth.radii(0.5 * (lat + lat_new))
        lat_new = lat + 0.5 * (v[0] + v_new[0]) / (rm2 + h_m) * dt
        self.lon += 0.5 * (v[1] + v_new[1]) / ((rn2 + h_m) * math.cos(0.5 * (lat + lat_new))) * dt
        self.lat, self.h, self.v = lat_new, h_new, v_new
        self._dth_prev, self._dv_prev = dth, dv
