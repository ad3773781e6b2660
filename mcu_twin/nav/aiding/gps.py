"""GPS aiding: the receiver's position fix at its epoch, and its speed over ground (SPEC 6).

A fix (``link.jsd_data``: time, latitude, longitude and altitude of one epoch) is applied at its epoch -- receipt minus
the receiver's ``latency_s`` (position computed, NMEA sent at 115200 baud, parsed, forwarded) --
against the filter's position history; the speed over ground of the same epoch against the
velocity history (above 2 m/s, ``Ekf.update_speed``).  During the initialisation the fixes are
averaged for the starting position.
"""
import math

from mcu_twin.link.jsd_data import IMU_DELAY_S

DEG = math.pi / 180.0


class GpsAiding:
    def __init__(self, latency_s=0.072, speed_sigma=0.05):
        self.latency = latency_s          # [s]
        self.speed_sigma = speed_sigma    # [m/s]
        self.t_fix = None                 # epoch of the last fix applied [s]
        self.sum = [0.0, 0.0, 0.0]        # initialisation: sums of lat, lon [deg], h [m]
        self.n = 0

    def add_initial(self, d):
        """During the initialisation: a new fix of ``d`` (``link.jsd_data.JsdData``) into the mean."""
        if d.gps_new:
            d.gps_new = False
            self.sum[0] += d.gps_lat
            self.sum[1] += d.gps_lon
            self.sum[2] += d.gps_alt
            self.n += 1

    def initial_position(self):
        """(lat, lon [rad], h [m], sigma N/E/D [m]): the mean fix, or an unknown position without one."""
        if self.n:
            return (self.sum[0] / self.n * DEG, self.sum[1] / self.n * DEG, self.sum[2] / self.n,
                    (2.0, 2.0, 5.0))
        return 0.0, 0.0, 0.0, (1e4, 1e4, 1e3)

    def rebase(self, shift_s):
        if self.t_fix is not None:
            self.t_fix -= shift_s

    def fuse(self, nav, d, t):
        """A new fix and a new speed of ``d`` into the filter ``nav``, whose state is at time ``t``."""
        if d.gps_new:
            d.gps_new = False
            t_fix = t + IMU_DELAY_S - d.age_s(d.gps_rx_us) - self.latency
            self.t_fix = t_fix
            nav.update_gps(t_fix, d.gps_lat * DEG, d.gps_lon * DEG, d.gps_alt)
        if d.speed_new and self.t_fix is not None:
            d.speed_new = False                # the speed belongs to the epoch of the last fix
            nav.update_speed(self.t_fix, d.gps_speed, self.speed_sigma)
