"""The unit's decoded records -> MAVLink 2 common messages: a pure mapping, no I/O.

The fields come by the names the info message announced (SPEC 6.1: ``ROLL[deg]``, ``LAT[deg]``,
...), so any layout maps as far as it has the quantities; a message whose fields the layout
lacks is not made.  Units and scalings as the common message set defines them:

* ``time_boot_ms`` / ``time_usec``: the unit's ``time[ms]`` (its time since power-up);
* ATTITUDE, ATTITUDE_QUATERNION: roll/pitch/yaw [rad] (yaw -pi..pi), the body rates [rad/s] from
  the gyros (bias not removed: the unit outputs the measured rates), quaternion w,x,y,z of the
  Z-Y-X Euler angles, NED to body (as ArduPilot and PX4 send both messages);
* GLOBAL_POSITION_INT: lat/lon [degE7], alt [mm] (the unit's ALT, from the GPS's mean-sea-level
  height), relative_alt [mm] above the stream's first position, velocity NED [cm/s], hdg [cdeg];
* LOCAL_POSITION_NED: [m] from the stream's first position (the local origin), velocity [m/s];
* GPS_RAW_INT: the receiver's values the unit forwards; TG-INS forwards only its course over
  ground (``GPS_COURSE``), so the position fields are 0 (``GPS_LAT/GPS_LON/GPS_ALT`` fields, were a
  layout to announce them, are used) and the unknowns are the spec's "unknown" values
  (eph/epv/vel UINT16_MAX, satellites 255); fix type 3D once a course has come;
* HIGHRES_IMU: acceleration [m/s^2] (g = 9.80665), rates [rad/s], field [gauss];
  ``fields_updated`` says which are set (no temperature field: bit 12 clear);
* VFR_HUD: ground speed (also as airspeed: a car has no air data), heading [deg], ALT, climb;
* SYS_STATUS: gyro, accelerometer, magnetometer, GPS and AHRS present and enabled, healthy by the
  unit's state (its status messages), the link's drop rate from the decoder's counters;
* STATUSTEXT: every status message (``Sensor data lost`` CRITICAL, the others INFO);
* ESTIMATOR_STATUS and GPS_RAW_INT's h_acc/v_acc: when the layout has standard deviations
  (``STD_N`` ...): horizontal accuracy sqrt(sN^2 + sE^2) [m] (as PX4's EKF2), vertical sD.
"""
import math

from pymavlink.dialects.v20 import common as mav

from mcu_twin.link import serial_frames as sf
from mcu_twin.nav import earth

G0 = 9.80665              # [m/s^2] standard gravity: the unit's [g]
DEG = math.pi / 180.0
UINT16_UNKNOWN = 65535

# MAV_TYPE / MAV_AUTOPILOT of the heartbeat: ground stations (QGroundControl, Mission Planner,
# MAVProxy / pymavlink's mavutil) skip heartbeats of MAV_TYPE_GCS and of MAV_AUTOPILOT_INVALID
# (components that are not vehicles: pymavlink #769, #794; MAVLink's HEARTBEAT docs), so the unit
# says it is a ground rover with a generic autopilot: shown as a vehicle, no flight-stack plug-in.
VEHICLE_TYPE = mav.MAV_TYPE_GROUND_ROVER
AUTOPILOT = mav.MAV_AUTOPILOT_GENERIC

SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
           | mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_AHRS)
# the health bits of what the unit has not got but a GCS asks after: healthy (not "failed"), as
# ArduPilot reports them; a geofence bit clear would read as a breach (MAVProxy says "fence breach")
ABSENT_HEALTHY = mav.MAV_SYS_STATUS_GEOFENCE
INERTIAL = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG

# the unit's state, as its status messages tell it -> (MAV_STATE, sensors healthy)
STATES = {
    sf.STATUS_WAITING: (mav.MAV_STATE_BOOT, 0),
    sf.STATUS_INIT: (mav.MAV_STATE_CALIBRATING, SENSORS & ~mav.MAV_SYS_STATUS_AHRS),
    sf.STATUS_EKF: (mav.MAV_STATE_ACTIVE, SENSORS),
    sf.STATUS_CF: (mav.MAV_STATE_ACTIVE, SENSORS),
    sf.STATUS_LOST: (mav.MAV_STATE_CRITICAL, SENSORS & ~INERTIAL & ~mav.MAV_SYS_STATUS_AHRS),
}
SEVERITY = {sf.STATUS_LOST: mav.MAV_SEVERITY_CRITICAL}


def base(name):
    """``ROLL[deg]`` -> ``ROLL``."""
    return name.split("[", 1)[0]


def _finite(*v):
    return all(x is not None and math.isfinite(x) for x in v)


def _i32(x):
    return int(max(-2147483648, min(2147483647, round(x))))


def _i16(x):
    return int(max(-32768, min(32767, round(x))))


def _u32(x):
    return int(max(0, min(4294967295, round(x))))


def _ms(rec, i):
    """``time_boot_ms``: the unit's ms, wrapping at 2^32 as the field does (49.7 days)."""
    return int(rec[i]) & 0xFFFFFFFF


def _cdeg(deg):
    return int(round(deg * 100.0)) % 36000


class Mapping:
    """Records of one layout (``names``) -> MAVLink messages; keeps the local origin (the first
    position) and the unit's state (from its status messages)."""

    def __init__(self, names):
        self.names = tuple(names)
        self.index = {base(n): i for i, n in enumerate(self.names)}
        self.origin = None              # (lat [rad], lon [rad], alt [m]) of the first position
        self.state = None               # the last status text

    def set_layout(self, names):
        if tuple(names) != self.names:
            self.names = tuple(names)
            self.index = {base(n): i for i, n in enumerate(self.names)}

    def has(self, *keys):
        return all(k in self.index for k in keys)

    def _v(self, rec, key, default=None):
        i = self.index.get(key)
        return default if i is None else float(rec[i])

    # ------------------------------------------------------------------ messages
    def heartbeat(self):
        state = STATES.get(self.state, (mav.MAV_STATE_UNINIT, 0))[0]
        return mav.MAVLink_heartbeat_message(VEHICLE_TYPE, AUTOPILOT, 0, 0, state, 3)

    def sys_status(self, counters=None):
        healthy = STATES.get(self.state, (0, 0))[1]
        drop = 0
        c = counters or {}
        total = c.get("data_messages", 0) + c.get("bad_frames", 0) + c.get("crc_errors", 0)
        if total:
            drop = int(round(10000.0 * (c.get("bad_frames", 0) + c.get("crc_errors", 0)) / total))
        return mav.MAVLink_sys_status_message(SENSORS, SENSORS, healthy | ABSENT_HEALTHY, 0, UINT16_UNKNOWN, -1, -1,
                                             min(drop, 10000),
                                             min(int(c.get("bad_frames", 0)), 65535), 0, 0, 0, 0, 0, 0, 0)

    def statustext(self, text):
        """A status message of the unit (id 004): it also sets the state the heartbeat reports."""
        self.state = text
        sev = SEVERITY.get(text, mav.MAV_SEVERITY_INFO)
        return mav.MAVLink_statustext_message(sev, text.encode()[:50], 0, 0)

    def attitude(self, rec):
        if not self.has("time", "ROLL", "PITCH", "YAW"):
            return None
        r, p, y = (self._v(rec, k) * DEG for k in ("ROLL", "PITCH", "YAW"))
        y = math.atan2(math.sin(y), math.cos(y))
        w = [self._v(rec, k, 0.0) * DEG for k in ("GYRx", "GYRy", "GYRz")]
        return mav.MAVLink_attitude_message(_ms(rec, self.index["time"]), r, p, y, *w)

    def attitude_quaternion(self, rec):
        if not self.has("time", "ROLL", "PITCH", "YAW"):
            return None
        r, p, y = (self._v(rec, k) * DEG / 2.0 for k in ("ROLL", "PITCH", "YAW"))
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        q = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
             cr * cp * sy - sr * sp * cy)
        w = [self._v(rec, k, 0.0) * DEG for k in ("GYRx", "GYRy", "GYRz")]
        return mav.MAVLink_attitude_quaternion_message(_ms(rec, self.index["time"]), *q, *w, [0.0] * 4)

    def _position(self, rec):
        if not self.has("time", "LAT", "LON", "ALT"):
            return None
        lat, lon, alt = self._v(rec, "LAT"), self._v(rec, "LON"), self._v(rec, "ALT")
        if not _finite(lat, lon, alt) or (lat == 0.0 and lon == 0.0):
            return None
        if self.origin is None:
            self.origin = (lat * DEG, lon * DEG, alt)
        return lat, lon, alt

    def _velocity(self, rec):
        return [self._v(rec, k, 0.0) for k in ("SPEEDx", "SPEEDy", "SPEEDz")]

    def global_position_int(self, rec):
        pos = self._position(rec)
        if pos is None:
            return None
        lat, lon, alt = pos
        v = self._velocity(rec)
        yaw = self._v(rec, "YAW")
        hdg = _cdeg(yaw) if _finite(yaw) else UINT16_UNKNOWN
        return mav.MAVLink_global_position_int_message(
            _ms(rec, self.index["time"]), _i32(lat * 1e7), _i32(lon * 1e7), _i32(alt * 1000.0),
            _i32((alt - self.origin[2]) * 1000.0), _i16(v[0] * 100.0), _i16(v[1] * 100.0), _i16(v[2] * 100.0), hdg)

    def local_position_ned(self, rec):
        pos = self._position(rec)
        if pos is None:
            return None
        lat, lon, alt = pos
        lat0, lon0, alt0 = self.origin
        rm, rn = earth.radii(lat0)
        x = (lat * DEG - lat0) * (rm + alt0)
        y = (lon * DEG - lon0) * (rn + alt0) * math.cos(lat0)
        return mav.MAVLink_local_position_ned_message(_ms(rec, self.index["time"]), x, y, alt0 - alt,
                                                      *self._velocity(rec))

    def gps_raw_int(self, rec):
        if not self.has("time") or not (self.has("GPS_COURSE") or self.has("GPS_LAT", "GPS_LON")):
            return None
        cog = self._v(rec, "GPS_COURSE")
        lat, lon, alt = self._v(rec, "GPS_LAT", 0.0), self._v(rec, "GPS_LON", 0.0), self._v(rec, "GPS_ALT", 0.0)
        have = _finite(cog) or (_finite(lat, lon) and (lat, lon) != (0.0, 0.0))
        h_acc = v_acc = 0
        if self.has("STD_N", "STD_E", "STD_D"):
            sn, se, sd = (self._v(rec, k) for k in ("STD_N", "STD_E", "STD_D"))
            if _finite(sn, se, sd):
                h_acc, v_acc = _u32(math.hypot(sn, se) * 1000.0), _u32(abs(sd) * 1000.0)
        return mav.MAVLink_gps_raw_int_message(
            int(rec[self.index["time"]]) * 1000, mav.GPS_FIX_TYPE_3D_FIX if have else mav.GPS_FIX_TYPE_NO_FIX,
            _i32(lat * 1e7) if _finite(lat) else 0, _i32(lon * 1e7) if _finite(lon) else 0,
            _i32(alt * 1000.0) if _finite(alt) else 0, UINT16_UNKNOWN, UINT16_UNKNOWN, UINT16_UNKNOWN,
            _cdeg(cog) if _finite(cog) else UINT16_UNKNOWN, 255, 0, h_acc, v_acc, 0, 0, 0)

    def highres_imu(self, rec):
        if not self.has("time", "ACCx", "GYRx"):
            return None
        a = [self._v(rec, k, 0.0) * G0 for k in ("ACCx", "ACCy", "ACCz")]
        w = [self._v(rec, k, 0.0) * DEG for k in ("GYRx", "GYRy", "GYRz")]
        updated = 0x3F
        m = [0.0, 0.0, 0.0]
        if self.has("MAGx", "MAGy", "MAGz"):
            m = [self._v(rec, k) / 1000.0 for k in ("MAGx", "MAGy", "MAGz")]
            updated |= 0x1C0
        return mav.MAVLink_highres_imu_message(int(rec[self.index["time"]]) * 1000, *a, *w, *m, 0.0, 0.0, 0.0, 0.0,
                                               updated, 0)

    def vfr_hud(self, rec):
        if not self.has("SPEEDx", "SPEEDy", "SPEEDz", "YAW", "ALT"):
            return None
        v = self._velocity(rec)
        gs = math.hypot(v[0], v[1])
        yaw = self._v(rec, "YAW")
        return mav.MAVLink_vfr_hud_message(gs, gs, int(yaw) % 360 if _finite(yaw) else 0, 0, self._v(rec, "ALT"), -v[2])

    def estimator_status(self, rec):
        if not self.has("time", "STD_N", "STD_E", "STD_D"):
            return None
        sn, se, sd = (self._v(rec, k) for k in ("STD_N", "STD_E", "STD_D"))
        if not _finite(sn, se, sd):
            return None
        flags = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_VELOCITY_VERT
                 | mav.ESTIMATOR_POS_HORIZ_REL | mav.ESTIMATOR_POS_HORIZ_ABS | mav.ESTIMATOR_POS_VERT_ABS)
        if self.state not in (sf.STATUS_EKF, sf.STATUS_CF):
            flags = 0
        return mav.MAVLink_estimator_status_message(int(rec[self.index["time"]]) * 1000, flags, 0.0, 0.0, 0.0, 0.0,
                                                    0.0, 0.0, math.hypot(sn, se), sd)


# the data messages made from records, by name -> the Mapping method; default rates [Hz]
RECORD_MESSAGES = {
    "ATTITUDE": ("attitude", 50.0),
    "ATTITUDE_QUATERNION": ("attitude_quaternion", 10.0),
    "GLOBAL_POSITION_INT": ("global_position_int", 10.0),
    "LOCAL_POSITION_NED": ("local_position_ned", 10.0),
    "GPS_RAW_INT": ("gps_raw_int", 5.0),
    "HIGHRES_IMU": ("highres_imu", 50.0),
    "VFR_HUD": ("vfr_hud", 4.0),
    "ESTIMATOR_STATUS": ("estimator_status", 2.0),
}
LINK_MESSAGES = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0}
DEFAULT_RATES = dict({k: r for k, (_, r) in RECORD_MESSAGES.items()}, **LINK_MESSAGES)
