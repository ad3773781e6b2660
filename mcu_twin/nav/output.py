"""The navigation unit's output values at the output time, in the order of its output layouts.

The filter lives at IMU time (the FIR's delay behind); position and attitude are brought
forward to the output time with the velocity and the latest body rate
(``Mechanisation.extrapolate``) by the newest sample's age on the unit's own clock.  Values: the thesis fields (SPEC 6.1: time [ms], the sensors in
wire units, LAT/LON [deg], ALT [m], velocity NED [m/s], roll/pitch/yaw [deg], yaw 0..360), then
-- for the extended layout -- the filter's standard deviations (only where it has a covariance:
position NED [m], velocity [m/s], attitude [deg]), the GPS course [deg] and the magnetic
heading [deg] (``serial_frames.layout_fields``).
"""
import math

from mcu_twin.link.jsd_data import IMU_DELAY_S, TIME_FRAME_DELAY_S
from mcu_twin.nav.covariance import N
from mcu_twin.nav.mechanisation import IA, IP, IV
from mcu_twin.twofloat import FLOAT32

DEG = math.pi / 180.0
N1 = N + 1                      # the covariance's diagonal stride


class NavOutput:
    def __init__(self, sigmas):
        self.sigmas = sigmas
        self.vals = [0.0] * (30 if sigmas else 21)
        self.vals[0] = 0
        # the low parts of LAT/LON (fields 10, 11) on a float32 board, for the float64 fields of the
        # extended layout (``serial_frames.DataEncoder``); None where floats are double
        self.lo = [0.0] * len(self.vals) if FLOAT32 else None

    def fill(self, up, epoch_ms, filt, d, mag_heading_deg):
        """The values now -- the unit's run time ``up`` (``uptime.Uptime``), the filter's time being
        in seconds after ``epoch_ms`` -- from filter ``filt`` and the JSD data ``d``."""
        n = filt.nav
        v = self.vals
        g = d.gyr
        # how far the output time is ahead of the filter: any newer sample not yet filtered, plus the
        # newest sample's age on this unit's own clock (its receipt), its delay behind its JSD time
        # stamp and the time frame's transit -- never the two units' clocks against each other (they
        # start when each boots: a JN booted 5 s before its JSD extrapolated 5 s of motion, found
        # with ``tgins twin jn``)
        dt = d.imu_time(epoch_ms) - n.t + IMU_DELAY_S + TIME_FRAME_DELAY_S + d.age_s(d.last_rx_us)
        lat, lon, h, r, p_, y = n.extrapolate(dt, (g[0] * DEG, g[1] * DEG, g[2] * DEG))
        v[0] = up.ms
        v[1], v[2], v[3] = d.acc
        v[4], v[5], v[6] = g
        v[7], v[8], v[9] = d.mag
        if self.lo is None:
            v[10] = lat[0] + lat[1]
            v[11] = lon[0] + lon[1]
        else:
            v[10], self.lo[10] = lat[0], lat[1]
            v[11], self.lo[11] = lon[0], lon[1]
        v[12] = h
        v[13], v[14], v[15] = n.v
        v[16] = r / DEG
        v[17] = p_ / DEG
        v[18] = y / DEG % 360.0
        k = 19
        if self.sigmas:                 # the filter's ``sigma(i)`` without a call each (~2 k on a board)
            P = filt.covariance()
            sqrt = math.sqrt
            for i in range(3):
                v[19 + i] = sqrt(max(0.0, P[(IP + i) * N1]))
                v[22 + i] = sqrt(max(0.0, P[(IV + i) * N1]))
                v[25 + i] = sqrt(max(0.0, P[(IA + i) * N1])) / DEG
            k = 28
        v[k] = d.gps_course
        v[k + 1] = mag_heading_deg
        return v
