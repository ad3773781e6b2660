"""The sensor data of a run as arrays: what the smoother (``estimator.smoother``) works on.

A ``SensorRecord`` holds the measurement unit's output on one time axis, the JSD's run time [s]:
* ``imu``: ``t`` [s] (the sample's own time: the JN's ``JsdData.imu_time``, the FIR's delay
  taken off), ``gyr`` (n x 3) [rad/s], ``acc`` (n x 3) specific force [m/s^2], body axes;
* ``gps``: ``t_rx`` [s] (receipt of its longitude, as the JN takes it: the fix's epoch is that
  minus the receiver's latency),
  ``lat``, ``lon`` [rad], ``h`` [m] (ellipsoidal), of the antenna;
* ``vel``: ``t_rx`` of the fix it belongs to, ``vn``, ``ve`` [m/s] (speed and course over ground;
  ``speed_min`` and up only: a slow receiver's course is noise), of the antenna;
* ``mag``: ``t_rx`` [s], ``m`` (n x 3) [mGauss] body axes;
* ``speed``: ``t_rx`` of its fix, ``s`` [m/s]: every speed over ground (standstill detection);
* ``temp``: ``t_rx`` [s], ``axis`` (0-2), ``c`` [degC]: the accelerometers' temperatures (their
  thermal residual walks with them, as in the EKF).

``from_can(frames)`` builds one from CAN frames ``(t_ns, id, bytes)`` -- a log
(``hil.rigs.can_replay.read_log``) or the frames a replay delivers (``CanTap`` as its tap) --
with the JN's own decoder (``mcu_twin.link.jsd_data``: the protocol defined once).  The receipt
stamps are mapped to the JSD's run time through its time frames (0x14F carries the run time in
ms): on a simulated log that is the identity, on a real logger's it removes the logger's clock.
"""
import math

import numpy as np

from mcu_twin.link import can_frames as cf
from mcu_twin.link.jsd_data import JsdData

DEG = math.pi / 180.0
G0 = 9.80665


class SensorRecord:
    def __init__(self, imu, gps, vel, mag, speed=None, temp=None, source=""):
        self.imu, self.gps, self.vel, self.mag = imu, gps, vel, mag
        e = np.zeros(0)
        self.speed = speed if speed is not None else {"t_rx": e, "s": e}
        self.temp = temp if temp is not None else {"t_rx": e, "axis": e, "c": e}
        self.source = source

    @property
    def duration_s(self):
        t = self.imu["t"]
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    def check(self):
        """Raise ValueError (one line) unless the record can be navigated on."""
        t = self.imu["t"]
        if len(t) < 100:
            raise ValueError("too few IMU samples (%d)" % len(t))
        if np.any(np.diff(t) <= 0):
            raise ValueError("IMU time is not increasing at t = %.3f s" % t[1:][np.diff(t) <= 0][0])
        if len(self.gps["t_rx"]) < 2:
            raise ValueError("no GPS fixes: the smoother needs at least two")
        return self


class CanTap:
    """Collects a ``SensorRecord`` from CAN frames fed one by one: ``tap(t_ns, can_id, data)``."""

    def __init__(self, speed_min=2.0):
        self.d = JsdData()
        self.speed_min = speed_min
        self.offset_s = 0.0                 # JSD run time - receipt stamp [s]
        self.imu = ([], [], [])
        self.gps = ([], [], [], [])
        self.vel = ([], [], [])
        self.mag = ([], [])
        self.speed = ([], [])
        self.temp = ([], [], [])
        self.t_fix = None

    def __call__(self, t_ns, can_id, data):
        d = self.d
        ts = t_ns / 1e9
        d.now_us = t_ns // 1000               # receipt stamps as the JN keeps them (a fix's: its longitude's)
        d.on_frame(can_id, data, len(data))
        d.serve()                             # as the JN's main loop does (the slow data, the fix)
        if can_id == cf.ID_TIME:
            self.offset_s = d.jsd_ms / 1000.0 - ts
            d.new_sample = False
            self.imu[0].append(d.imu_time(0))
            self.imu[1].append((d.gyr[0], d.gyr[1], d.gyr[2]))
            self.imu[2].append((d.acc[0], d.acc[1], d.acc[2]))
            return
        t = ts + self.offset_s
        if d.gps_new:
            d.gps_new = False
            self.t_fix = t = d.gps_rx_us / 1e6 + self.offset_s
            for lst, v in zip(self.gps, (t, d.gps_lat * DEG, d.gps_lon * DEG, d.gps_alt)):
                lst.append(v)
        if d.speed_new:
            d.speed_new = False
            if self.t_fix is not None:
                self.speed[0].append(self.t_fix)
                self.speed[1].append(d.gps_speed)
        if d.temp_new:
            for i in range(3):
                if d.temp_new & (1 << i):
                    for lst, v in zip(self.temp, (t, i, d.temp_c[i])):
                        lst.append(v)
            d.temp_new = 0
        if d.course_new:                      # speed and course belong to the epoch of the last fix
            d.course_new = False
            s, c = d.gps_speed, d.gps_course
            if self.t_fix is not None and s >= self.speed_min and c == c:
                for lst, v in zip(self.vel, (self.t_fix, s * math.cos(c * DEG), s * math.sin(c * DEG))):
                    lst.append(v)
        if can_id == cf.ID_MAG_ZZ:
            self.mag[0].append(t)
            self.mag[1].append((d.mag[0], d.mag[1], d.mag[2]))

    def record(self, source="CAN"):
        a = lambda x: np.asarray(x, dtype=float)            # noqa: E731
        imu = {"t": a(self.imu[0]), "gyr": a(self.imu[1]).reshape(-1, 3) * DEG,
               "acc": a(self.imu[2]).reshape(-1, 3) * G0}
        gps = dict(zip(("t_rx", "lat", "lon", "h"), (a(x) for x in self.gps)))
        vel = dict(zip(("t_rx", "vn", "ve"), (a(x) for x in self.vel)))
        mag = {"t_rx": a(self.mag[0]), "m": a(self.mag[1]).reshape(-1, 3)}
        speed = dict(zip(("t_rx", "s"), (a(x) for x in self.speed)))
        temp = dict(zip(("t_rx", "axis", "c"), (a(x) for x in self.temp)))
        return SensorRecord(imu, gps, vel, mag, speed, temp, source)


def from_can(frames, speed_min=2.0):
    tap = CanTap(speed_min)
    for t_ns, can_id, data in frames:
        tap(t_ns, can_id, data)
    return tap.record()
