"""GPS aiding: the receiver's position fix at its epoch, and its velocity over ground (SPEC 6).

A fix (``link.jsd_data``: time, latitude, longitude and altitude of one epoch) is applied at its epoch -- receipt minus
the receiver's latency (position computed, NMEA sent at 115200 baud, parsed, forwarded: the
filter's ``gps_latency``, the unit configuration's figure refined in motion) -- against the
filter's position history; the speed and course over ground of
the same epoch, as the horizontal velocity, against the velocity history once the speed is above
``min_speed_mps`` (the standstill test's speed: the north/east velocity is as good slow as fast --
the course is derived from it -- and a receiver sends no course when it stands; until 2026-12-18
2 m/s, which left out the pull-aways from rest, where the accelerations show the heading best:
docs/ekf.md).  Both are of the antenna: the filter
takes the lever arm from the configuration.  During the initialisation the fixes are averaged for
the starting position.
"""
import math

from mcu_twin import twofloat
from mcu_twin.link.jsd_data import IMU_DELAY_S
from mcu_twin.nav.ekf import SLOT_GPS, SLOT_GPS_VEL

DEG = math.pi / 180.0


class GpsAiding:
    def __init__(self, cfg):
        self.min_speed = cfg.get("gps", "min_speed_mps")      # [m/s]
        self.t_fix = None                 # epoch of the last fix applied [s]
        self.t_speed = None               # epoch of the last speed [s] (standstill detection)
        self.sum = [0.0, 0.0, 0.0]        # initialisation: sums of lat, lon [deg] from the first fix, h [m]
        self.first = [0.0, 0.0, 0.0, 0.0] # the first fix: lat, lon [deg] as two-floats (hi, lo, hi, lo)
        self.mean = [0.0, 0.0, 0.0, 0.0]  # the mean fix, the same way (``initial_position``)
        self.n = 0

    def add_initial(self, d):
        """During the initialisation: a new fix of ``d`` (``link.jsd_data.JsdData``) into the mean."""
        if d.gps_new:
            d.gps_new = False
            f = self.first
            if not self.n:
                f[0], f[1], f[2], f[3] = d.gps_lat, d.gps_lat_lo, d.gps_lon, d.gps_lon_lo
            # sums of the differences from the first fix: a float32 sum of latitudes would lose metres
            self.sum[0] += (d.gps_lat - f[0]) + (d.gps_lat_lo - f[1])
            self.sum[1] += (d.gps_lon - f[2]) + (d.gps_lon_lo - f[3])
            self.sum[2] += d.gps_alt
            self.n += 1

    def initial_position(self, cep_m):
        """(lat, lon [rad], h [m], sigma N/E/D [m]): the mean fix, or an unknown position without one;
        the mean as two-floats [deg] in ``mean`` (lat hi, lo, lon hi, lo)."""
        if self.n:
            s = cep_m / 1.1774
            f, m = self.first, self.mean
            p = [f[0], f[1]]
            twofloat.add(p, self.sum[0] / self.n)
            m[0], m[1] = p[0], p[1]
            p = [f[2], f[3]]
            twofloat.add(p, self.sum[1] / self.n)
            m[2], m[3] = p[0], p[1]
            return ((m[0] + m[1]) * DEG, (m[2] + m[3]) * DEG, self.sum[2] / self.n, (s, s, 2.0 * s))
        return 0.0, 0.0, 0.0, (1e4, 1e4, 1e3)

    def rebase(self, shift_s):
        if self.t_fix is not None:
            self.t_fix -= shift_s
        if self.t_speed is not None:
            self.t_speed -= shift_s

    def fuse(self, nav, d, t, w_b):
        """A new fix and a new velocity of ``d`` into the filter ``nav``, whose state is at time ``t``;
        ``w_b``: the body rate less the bias [rad/s] (the antenna's lever-arm velocity).  In the
        filter's GPS slots only (``in_slot``: the fix ``SLOT_GPS``, the step after a covariance step,
        its velocity ``SLOT_GPS_VEL``, 10 Hz): a fix waits up to 0.1 s, compared with the filter's
        history at its epoch all the same."""
        if nav.in_slot(SLOT_GPS):
            if d.gps_new:
                d.gps_new = False
                t_fix = t + IMU_DELAY_S - d.age_s(d.gps_rx_us) - nav.gps_latency
                self.t_fix = t_fix
                nav.update_gps_deg(t_fix, d.gps_lat, d.gps_lat_lo, d.gps_lon, d.gps_lon_lo, d.gps_alt)
            if d.speed_new and self.t_fix is not None:
                d.speed_new = False
                self.t_speed = self.t_fix
        if not nav.in_slot(SLOT_GPS_VEL):
            return
        if d.course_new and self.t_fix is not None:
            d.course_new = False               # the speed and course belong to the epoch of the last fix
            s = d.gps_speed
            if s >= self.min_speed and d.gps_course == d.gps_course:
                c = d.gps_course * DEG
                nav.update_velocity(self.t_fix, s * math.cos(c), s * math.sin(c), w_b)

    def slow(self, d, t, limit, fresh_s):
        """The receiver's latest speed is below ``limit`` [m/s] and at most ``fresh_s`` old (filter time ``t``)."""
        return self.t_speed is not None and t - self.t_speed < fresh_s and d.gps_speed < limit
