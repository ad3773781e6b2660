"""Static initial alignment over the JN's 60 s initialisation (SPEC.md 6).

Feed one decimated sample per 10 ms (``add``): specific force [g], rate
[deg/s], magnetic field [mGauss] (optional), all body FRD.  Sums are kept as
deviations from the first sample, so a float32 board loses nothing to
accumulation.  ``solve(lat, declination)`` then gives:

* roll, pitch from the mean specific force (at rest f_b = -C_bn g_n):
  roll = atan2(-f_y, -f_z), pitch = atan2(f_x, sqrt(f_y^2 + f_z^2));
* magnetic yaw from the tilt-compensated field, + declination (none when its horizontal part is
  below ``MIN_HORIZONTAL_MGAUSS``: a magnetometer that sends zeros):
  m_N' = m_x cos(p) + (m_y sin(r) + m_z cos(r)) sin(p), m_E' = m_y cos(r) - m_z sin(r),
  yaw_m = atan2(-m_E', m_N') + declination;
* gyrocompassing yaw from the levelled mean rate (Earth rate w_E cos(lat) points north):
  yaw_g = atan2(-w_E', w_N');
* the two yaws combined by their variances (circular weighted mean):
  sigma_m^2 = (noise / |m_h|)^2 / n + mag_model_sigma^2 (disturbance, hard iron not modelled),
  sigma_g^2 = (sigma_w^2 / n + gyro_bias_sigma^2) / (w_E cos lat)^2;
* gyro bias = mean rate - C_bn w_ie (with the combined attitude) [deg/s];
* standard deviations of roll, pitch, yaw [rad] for the filter's initial covariance.
Accelerometer bias is not observable at rest (it looks like tilt); it is left
to the filter.
"""
import math

from mcu_twin.nav import earth
from mcu_twin.nav.attitude import level

OMEGA_E_DPS = earth.OMEGA_E * 180.0 / math.pi     # [deg/s]
DEG = math.pi / 180.0
# [mGauss] a levelled field weaker than this gives no heading (the Earth's horizontal field is
# 100-400 mG away from the magnetic poles): a dead or silent magnetometer's zeros -- found in HIL,
# where a JSD whose HMR2300 had not come up sent 0 mG and the alignment divided by it
MIN_HORIZONTAL_MGAUSS = 10.0


class Align:
    def __init__(self, gyro_bias_sigma_dps=2.0 / 3600.0, mag_model_sigma_rad=0.5 * DEG):
        self.gyro_bias_sigma = gyro_bias_sigma_dps
        self.mag_model_sigma = mag_model_sigma_rad
        self.n = 0
        self.nm = 0
        self.ref = [0.0] * 9               # first sample: acc, gyro, mag
        self.s = [0.0] * 9                 # sums of deviations
        self.s2 = [0.0] * 9                # sums of squared deviations
        self.roll = self.pitch = self.yaw = 0.0
        self.yaw_mag = self.yaw_gc = 0.0
        self.sigma_roll = self.sigma_pitch = self.sigma_yaw = 0.0
        self.sigma_yaw_mag = self.sigma_yaw_gc = 0.0
        self.gyro_bias = [0.0, 0.0, 0.0]
        self.ok = False

    def add(self, acc_g, gyr_dps, mag_mgauss=None):
        ref, s, s2 = self.ref, self.s, self.s2
        if self.n == 0:
            for i in range(3):
                ref[i] = acc_g[i]
                ref[3 + i] = gyr_dps[i]
        for i in range(3):
            d = acc_g[i] - ref[i]
            s[i] += d
            s2[i] += d * d
            d = gyr_dps[i] - ref[3 + i]
            s[3 + i] += d
            s2[3 + i] += d * d
        self.n += 1
        if mag_mgauss is not None:
            if self.nm == 0:
                for i in range(3):
                    ref[6 + i] = mag_mgauss[i]
            for i in range(3):
                d = mag_mgauss[i] - ref[6 + i]
                s[6 + i] += d
                s2[6 + i] += d * d
            self.nm += 1

    def _mean(self, k, n):
        return self.ref[k] + self.s[k] / n

    def _std(self, k, n):
        m = self.s[k] / n
        return math.sqrt(max(0.0, self.s2[k] / n - m * m))

    def mag_share(self):
        """The magnetometer's share of the yaw (its weight against gyrocompassing); 0 without one."""
        if self.nm < 2 or self.sigma_yaw_mag <= 0.0:
            return 0.0
        vm, vg = self.sigma_yaw_mag ** 2, self.sigma_yaw_gc ** 2
        return vg / (vm + vg)

    def measured_bias_sigma(self, lat_rad, arw, drift, yaw_sigma, t_s):
        """Per axis, how well the alignment measured the gyro bias [rad/s]: the rate noise ``arw``
        [rad/sqrt(s)] averaged over ``t_s`` [s], the bias's own wander ``drift`` [rad/s], and on the
        horizontal axes the Earth rate it subtracted through a yaw known to ``yaw_sigma`` [rad]."""
        white = arw / math.sqrt(max(t_s, 1.0))
        earth_h = earth.OMEGA_E * math.cos(lat_rad) * yaw_sigma
        h = math.sqrt(white * white + drift * drift + earth_h * earth_h)
        return (h, h, math.sqrt(white * white + drift * drift))

    def solve(self, lat_rad, declination_rad=0.0):
        """Attitude, yaw sources, gyro bias and their sigmas; False if there is no data."""
        n = self.n
        if n < 2:
            return False
        fx, fy, fz = (self._mean(i, n) for i in range(3))
        wx, wy, wz = (self._mean(3 + i, n) for i in range(3))
        r = math.atan2(-fy, -fz)
        p = math.atan2(fx, math.sqrt(fy * fy + fz * fz))
        g = math.sqrt(fx * fx + fy * fy + fz * fz)
        sf = max(self._std(0, n), self._std(1, n), self._std(2, n))
        self.sigma_roll = self.sigma_pitch = sf / g / math.sqrt(n)
        sr, cr, sp, cp = math.sin(r), math.cos(r), math.sin(p), math.cos(p)
        # gyrocompassing: level the mean rate
        wn, we = level((wx, wy, wz), sr, cr, sp, cp)
        self.yaw_gc = math.atan2(-we, wn)
        sw = max(self._std(3, n), self._std(4, n), self._std(5, n))
        h = OMEGA_E_DPS * math.cos(lat_rad)
        self.sigma_yaw_gc = math.sqrt(sw * sw / n + self.gyro_bias_sigma ** 2) / h
        hm = 0.0
        if self.nm >= 2:
            m = self.nm
            mx, my, mz = (self._mean(6 + i, m) for i in range(3))
            mn, me = level((mx, my, mz), sr, cr, sp, cp)
            hm = math.sqrt(mn * mn + me * me)
        self.sigma_yaw_mag = 0.0                # no magnetic yaw (mag_share 0) unless the field gives one
        if hm >= MIN_HORIZONTAL_MGAUSS:
            self.yaw_mag = math.atan2(-me, mn) + declination_rad
            sm = max(self._std(6, m), self._std(7, m), self._std(8, m))
            self.sigma_yaw_mag = math.sqrt((sm / hm) ** 2 / m + self.mag_model_sigma ** 2)
            vm, vg = self.sigma_yaw_mag ** 2, self.sigma_yaw_gc ** 2
            d = math.atan2(math.sin(self.yaw_gc - self.yaw_mag), math.cos(self.yaw_gc - self.yaw_mag))
            y = self.yaw_mag + vm / (vm + vg) * d
            self.sigma_yaw = math.sqrt(vm * vg / (vm + vg))
        else:
            y = self.yaw_gc
            self.sigma_yaw = self.sigma_yaw_gc
        self.roll, self.pitch, self.yaw = r, p, y % (2.0 * math.pi)
        # gyro bias: mean rate minus the Earth rate seen in the body
        cy, syw = math.cos(y), math.sin(y)
        wie_n = earth.earth_rate_n(lat_rad, OMEGA_E_DPS)
        # C_bn = C_nb^T for ZYX Euler angles, applied to wie_n
        c = ((cp * cy, cp * syw, -sp),
             (sr * sp * cy - cr * syw, sr * sp * syw + cr * cy, sr * cp),
             (cr * sp * cy + sr * syw, cr * sp * syw - sr * cy, cr * cp))
        for i in range(3):
            e = c[i][0] * wie_n[0] + c[i][1] * wie_n[1] + c[i][2] * wie_n[2]
            self.gyro_bias[i] = (wx, wy, wz)[i] - e
        self.ok = True
        return True
