"""Named scenarios: motion + sensor parameters + faults, every value overridable.

``get(name)`` returns a fresh ``Scenario``; ``Scenario.override("gps.outages",
[[200, 30]])`` (or ``tgins simulate --set gps.outages=[[200,30]]``) changes
any parameter by dotted name, checked against its type, shape and range
(``LIMITS``, ``SHAPES``) before anything runs: a bad value is a ``ValueError``
that says what the parameter takes.  Defaults are documented in ``sensors.py``
and in docs/simulation.md.
"""
import dataclasses
import datetime
import json
import math

from hil.world import sensors
from hil.world.trajectory import BodyMotion, Segment, Trajectory
from mcu_twin.drivers import neo6

INF = math.inf
# every number a user may set: (lowest, highest, lowest excluded); a test checks none is missing
LIMITS = {
    "lat0_deg": (-85.0, 85.0, False), "lon0_deg": (-180.0, 360.0, False), "h0_m": (-500.0, 10000.0, False),
    "yaw0_deg": (-360.0, 360.0, False),
    "gyro.arw_deg_sqrt_h": (0.0, 100.0, False), "gyro.bias_instability_deg_h": (0.0, 1000.0, False),
    "gyro.rrw_deg_h_sqrt_h": (0.0, 1000.0, False), "gyro.turn_on_bias_deg_h": (0.0, 10000.0, False),
    "gyro.rate_spread": (0.0, 0.1, False), "gyro.lsb_dps": (0.0, 1.0, True),
    "accel.vrw_mps_sqrt_h": (0.0, 100.0, False), "accel.bias_instability_g": (0.0, 0.1, False),
    "accel.rrw_g_sqrt_s": (0.0, 1.0, False), "accel.turn_on_bias_g": (0.0, 1.0, False),
    "accel.tau_ref_v": (0.0, 1.0, True), "accel.temp_noise_k": (0.0, 10.0, False),
    "thermal.t_start_c": (-60.0, 120.0, False), "thermal.t_steady_c": (-60.0, 120.0, False),
    "thermal.time_constant_s": (0.0, 1e7, True), "thermal.sweep_amplitude_c": (0.0, 100.0, False),
    "thermal.sweep_period_s": (0.0, 1e8, True),
    "mag.field_nT": (0.0, 200000.0, True), "mag.inclination_deg": (-90.0, 90.0, False),
    "mag.declination_deg": (-180.0, 180.0, False), "mag.noise_mgauss": (0.0, 100.0, False),
    "gps.sigma_h_fast_m": (0.0, 1000.0, False), "gps.sigma_h_slow_m": (0.0, 1000.0, False),
    "gps.sigma_v_fast_m": (0.0, 1000.0, False), "gps.sigma_v_slow_m": (0.0, 1000.0, False),
    "gps.tc_fast_s": (0.0, 1e6, True), "gps.tc_slow_s": (0.0, 1e6, True), "gps.sigma_vel_mps": (0.0, 100.0, False),
    "gps.latency_s": (0.0, 0.15, False), "gps.geoid_sep_m": (-120.0, 120.0, False), "gps.num_sats": (0, 32, False),
    "gps.hdop": (0.0, 99.99, False), "gps.nmea_error_rate": (0.0, 1.0, False),
    "gps.remembered_baud": (min(neo6.BAUD_RATES), max(neo6.BAUD_RATES), False),
    "gyro.unit_spread": (0.0, 0.9, False), "gyro.sf_residual_ppm": (0.0, 1e5, False),
    "gyro.misalign_residual_deg": (0.0, 5.0, False),
    "accel.unit_spread": (0.0, 0.9, False), "gps.unit_spread": (0.0, 0.9, False),
    "accel.sf_residual_ppm": (0.0, 1e5, False),
    "accel.misalign_residual_deg": (0.0, 5.0, False),
    "mag.anomaly_nT": (0.0, 5000.0, False), "mag.hard_iron_residual_mgauss": (0.0, 500.0, False),
    "mag.soft_iron_residual": (0.0, 0.2, False), "mag.misalign_deg": (0.0, 10.0, False),
    "mag.tempco_ppm_per_c": (-1e4, 1e4, False), "mag.tempco_spread_ppm_per_c": (0.0, 1e4, False),
    "mag.tempco_ref_c": (-60.0, 120.0, False), "mag.random_disturbances_per_min": (0.0, 60.0, False),
    "mag.urban_disturbances_per_min": (0.0, 60.0, False),
    "gps.sigma_h_total_m": (0.0, 1000.0, False), "gps.sigma_v_total_m": (0.0, 1000.0, False),
    "gps.latency_jitter_s": (0.0, 0.05, False), "gps.sats_variation": (0, 8, False), "gps.urban_sats": (4, 32, False),
    "gps.urban_noise_factor": (0.0, 100.0, False), "gps.multipath_per_min": (0.0, 60.0, False),
    "vehicle.roll_per_lat_acc_deg": (0.0, 5.0, False), "vehicle.slip_per_lat_acc_deg": (0.0, 5.0, False), "vehicle.rear_axle_m": (0.0, 5.0, False), "vehicle.pitch_per_lon_acc_deg": (0.0, 5.0, False),
    "vehicle.body_osc_speed_mps": (0.0, 100.0, True), "vehicle.imu_mount_sigma_deg": (0.0, 10.0, False),
    "faults.gyro_checksum_error_rate": (0.0, 1.0, False), "faults.dead_adc": (-1, 2, False),
    "faults.adc_stops_axis": (-1, 2, False), "faults.adc_stops_at_s": (0.0, INF, False),
}
CHOICES = {"gps.remembered_baud": neo6.BAUD_RATES}
# variable-length tuples: the shape of one element ("n": a number; (...): a nested tuple), its limits
SHAPES = {
    "gps.outages": (("n", "n"), "((start [s] >= 0, duration [s] > 0), ...)"),
    "mag.disturbances": (("n", "n", ("n", "n", "n")), "((start [s] >= 0, duration [s] > 0, (dN, dE, dD) [mGauss]), ...)"),
    "gps.urban": (("n", "n"), "((start [s] >= 0, duration [s] > 0), ...)"),
    "vehicle.vibration": (("n", ("n", "n", "n"), ("n", "n", "n")),
                          "((f [Hz] > 0, (rate x, y, z) [deg/s], (acc N, E, D) [m/s^2]), ...)"),
}
# ranges (lo, hi), 0 <= lo <= hi <= the limit; an empty one where the default is empty
RANGES = {"gps.sigma_h_slow_range_m": 1000.0, "gps.tc_slow_range_s": 1e6, "gps.latency_range_s": 0.15,
          "gps.multipath_m": 1000.0,
          "gps.multipath_s": 1e4, "mag.random_disturbance_mgauss": 2000.0, "mag.random_disturbance_s": 1e4}
NOT_SETTABLE = ("name", "segments", "default_duration_s", "windows")


@dataclasses.dataclass
class VehicleParams:
    """What the car body adds to the path (``trajectory.BodyMotion``); zeros: a rigid ideal body."""
    roll_per_lat_acc_deg: float = 0.0       # suspension roll per lateral acceleration [deg / (m/s^2)]
    pitch_per_lon_acc_deg: float = 0.0      # squat / dive per longitudinal acceleration [deg / (m/s^2)]
    slip_per_lat_acc_deg: float = 0.0       # the rear tyres' slip angle per lateral acceleration [deg / (m/s^2)]
    rear_axle_m: float = 0.0                # the IMU this far ahead of the rear axle [m] (``trajectory.sideslip_yaw``)
    body_osc_deg: tuple = (0.0, 0.0)        # road-excited body roll and pitch amplitudes [deg] ...
    body_osc_hz: tuple = (1.6, 1.2)         # ... at these frequencies [Hz]
    body_osc_speed_mps: float = 8.0         # ... half of the amplitude at this speed
    vibration: tuple = ()                   # ((f [Hz], (rate x, y, z) [deg/s], (acc N, E, D) [m/s^2]), ...) amplitudes
    vibration_fm: tuple = (0.0, 40.0)       # (depth, period [s]): each line's frequency f (1 + depth sin(...)), ~period
    imu_mount_sigma_deg: float = 0.0        # IMU-to-vehicle misalignment, drawn per unit, per axis (1 sigma)


@dataclasses.dataclass
class Faults:
    gyro_checksum_error_rate: float = 0.0   # fraction of frames with a broken checksum (all gyros)
    dead_adc: int = -1                      # axis of an ADC that never answers (-1: none)
    adc_stops_axis: int = -1                # axis of an ADC that stops answering ...
    adc_stops_at_s: float = 0.0             # ... from this time on


@dataclasses.dataclass
class Scenario:
    name: str
    segments: list
    lat0_deg: float = 50.0870
    lon0_deg: float = 14.4210
    h0_m: float = 300.0
    yaw0_deg: float = 130.5
    gyro: sensors.GyroParams = dataclasses.field(default_factory=sensors.GyroParams)
    accel: sensors.AccelParams = dataclasses.field(default_factory=sensors.AccelParams)
    thermal: sensors.ThermalParams = dataclasses.field(default_factory=sensors.ThermalParams)
    mag: sensors.MagParams = dataclasses.field(default_factory=sensors.MagParams)
    gps: sensors.GpsParams = dataclasses.field(default_factory=sensors.GpsParams)
    faults: Faults = dataclasses.field(default_factory=Faults)
    vehicle: VehicleParams = dataclasses.field(default_factory=VehicleParams)
    default_duration_s: float = 0.0
    windows: dict = dataclasses.field(default_factory=dict)     # named times of the route: {"tunnel": (t0, d)}

    def trajectory(self, seed=None):
        """The truth's motion; ``seed``: the unit whose mounting misalignment is drawn (None: none)."""
        v = self.vehicle
        body = None
        if v.roll_per_lat_acc_deg or v.pitch_per_lon_acc_deg or v.slip_per_lat_acc_deg or v.rear_axle_m or any(v.body_osc_deg) or v.vibration or \
                (v.imu_mount_sigma_deg and seed is not None):
            mount = (0.0, 0.0, 0.0)
            if v.imu_mount_sigma_deg and seed is not None:
                mount = tuple(sensors.rng_for(seed, "imu-mount").normal(0.0, math.radians(v.imu_mount_sigma_deg), 3))
            body = BodyMotion(v, mount)
        return Trajectory(self.segments, self.lat0_deg, self.lon0_deg, self.h0_m, self.yaw0_deg, body=body)

    def override(self, key, value):
        """Set a parameter by dotted name, e.g. ``gps.sigma_h_fast_m``, after checking the value."""
        obj, parts = self, key.split(".")
        for p in parts[:-1]:
            if not dataclasses.is_dataclass(obj) or p not in {f.name for f in dataclasses.fields(obj)}:
                raise KeyError(f"unknown parameter {key!r}")
            obj = getattr(obj, p)
        if (not dataclasses.is_dataclass(obj) or parts[-1] not in {f.name for f in dataclasses.fields(obj)}
                or key in NOT_SETTABLE or dataclasses.is_dataclass(getattr(obj, parts[-1]))):
            raise KeyError(f"unknown parameter {key!r}")
        setattr(obj, parts[-1], checked(key, getattr(obj, parts[-1]), value))
    def metadata(self):
        d = dataclasses.asdict(self)
        d["segments"] = [s.to_dict() for s in self.segments]
        return d

    def metadata_json(self):
        return json.dumps(self.metadata(), default=list)


def _tuplify(v):
    return tuple(_tuplify(x) for x in v) if isinstance(v, (list, tuple)) else v


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _like(template, v):
    """``v`` has the nested shape of ``template`` (a value, or "n" for a number)."""
    if isinstance(template, tuple):
        return isinstance(v, (list, tuple)) and len(v) == len(template) and all(_like(t, x) for t, x in zip(template, v))
    return _number(v)


def checked(key, old, value):
    """``value`` for parameter ``key`` (default ``old``), converted to the parameter's type; a
    ``ValueError`` saying what it takes otherwise."""
    if isinstance(old, bool):
        if not isinstance(value, bool):
            raise ValueError(f"parameter {key!r} is true or false, not {value!r}")
        return value
    if isinstance(old, (int, float)):
        if not _number(value) or (isinstance(old, int) and value != int(value)):
            raise ValueError(f"parameter {key!r} needs {'an integer' if isinstance(old, int) else 'a number'}, "
                             f"not {value!r}")
        value = type(old)(value)
        lo, hi, open_lo = LIMITS[key]
        if not ((lo < value) if open_lo else (lo <= value)) or value > hi or (key in CHOICES and value not in CHOICES[key]):
            what = f"one of {', '.join(str(c) for c in CHOICES[key])}" if key in CHOICES else \
                f"in {'(' if open_lo else '['}{lo:g}, {hi:g}]"
            raise ValueError(f"parameter {key!r} must be {what}, not {value!r}")
        return value
    if isinstance(old, tuple):
        if key in SHAPES:
            elem, what = SHAPES[key]
            if not isinstance(value, (list, tuple)) or not all(_like(elem, x) for x in value) \
                    or any(x[0] < 0 or (x[1] <= 0 if _number(x[1]) else x[0] <= 0) for x in value):
                raise ValueError(f"parameter {key!r} takes {what}, not {value!r}")
        elif key in RANGES:
            if not (isinstance(value, (list, tuple)) and (len(value) == 0 or (
                    len(value) == 2 and all(_number(x) for x in value) and 0 <= value[0] <= value[1] <= RANGES[key]))):
                raise ValueError(f"parameter {key!r} takes a range [lo, hi] with 0 <= lo <= hi <= {RANGES[key]:g}, "
                                 f"not {value!r}")
        elif key == "vehicle.vibration_fm":
            if not (_like(old, value) and 0 <= value[0] < 1 and value[1] > 0):
                raise ValueError(f"parameter {key!r} takes (depth, period [s]) with 0 <= depth < 1 and period > 0, "
                                 f"not {value!r}")
        elif key == "gps.start_utc":
            try:
                ok = _like(old, value) and datetime.datetime(*[int(x) for x in value[:5]]) and 0 <= value[5] < 60
            except (ValueError, TypeError, OverflowError):
                ok = False
            if not ok:
                raise ValueError(f"parameter {key!r} takes a UTC time (year, month, day, hour, minute, second), not {value!r}")
        elif not _like(old, value):
            raise ValueError(f"parameter {key!r} takes a value shaped like its default {list(_listify(old))!r}")
        return _tuplify(value)
    raise ValueError(f"parameter {key!r} cannot be set")


def _listify(v):
    return [_listify(x) for x in v] if isinstance(v, (list, tuple)) else v


def _drive_segments():
    S = Segment
    return [S("static", 60.0),
            S("accelerate", 10.0, 14.0), S("cruise", 70.0),
            S("turn", 12.0, 90.0), S("cruise", 40.0),
            S("accelerate", 8.0, 6.0), S("cruise", 75.0),
            S("climb", 6.0, 2.0), S("cruise", 30.0), S("climb", 6.0, 0.0),
            S("turn", 18.0, -135.0), S("cruise", 45.0),
            S("turn", 25.0, 180.0), S("cruise", 60.0),
            S("accelerate", 8.0, -8.0), S("turn", 10.0, -60.0), S("cruise", 40.0),
            S("climb", 5.0, -1.5), S("cruise", 25.0), S("climb", 5.0, 0.0),
            S("turn", 12.0, 45.0), S("cruise", 60.0),
            S("accelerate", 10.0, -12.0), S("static", 20.0)]


def ideal():
    """The ideal world (the default drive until issue 12): 60 s static alignment, then a ~10 min
    car drive with straights, turns and hills; the sensors' errors are their noise processes only
    -- the world applies the firmware's own calibration inverted, the magnetometer is perfect, the
    GPS error mostly fast.  For exactness tests, not for accuracy claims."""
    return Scenario("ideal", _drive_segments())


def _road():
    """The realistic route: segments, and the windows of its tunnel and urban segment (docs/simulation.md)."""
    S = Segment
    segs, marks, t = [], {}, 0.0

    def add(*items):
        nonlocal t
        for it in items:
            segs.append(it)
            t += it.T

    def mark(name):
        marks[name] = t

    add(S("static", 60.0),                                                      # alignment, engine running
        S("accelerate", 10.0, 12.0), S("cruise", 35.0), S("turn", 10.0, 90.0),   # out of the car park, right
        S("cruise", 30.0), S("climb", 6.0, 3.0), S("cruise", 45.0), S("climb", 6.0, 0.0),   # a hill
        S("turn", 12.0, -90.0), S("accelerate", 8.0, 6.0), S("cruise", 60.0),   # left, onto the main road
        S("accelerate", 10.0, -18.0), S("static", 25.0),                        # lights
        S("accelerate", 12.0, 15.0), S("cruise", 50.0), S("turn", 15.0, 120.0), S("cruise", 40.0),
        S("climb", 5.0, -2.5), S("cruise", 40.0), S("climb", 5.0, 0.0), S("cruise", 20.0))
    mark("tunnel_start")
    add(S("cruise", 90.0))                                                      # the tunnel: GPS lost 60 s
    mark("tunnel_end")
    add(S("turn", 10.0, -45.0), S("accelerate", 8.0, -7.0), S("cruise", 20.0))
    mark("urban_start")                                                         # the town: canyons, stops
    add(S("turn", 8.0, 90.0), S("cruise", 30.0), S("accelerate", 6.0, -8.0), S("static", 20.0),
        S("accelerate", 6.0, 8.0), S("turn", 8.0, -90.0), S("cruise", 35.0), S("turn", 8.0, -90.0),
        S("cruise", 25.0), S("accelerate", 5.0, -8.0), S("static", 30.0), S("accelerate", 6.0, 9.0),
        S("turn", 9.0, 90.0), S("cruise", 40.0), S("turn", 9.0, 45.0), S("cruise", 30.0))
    mark("urban_end")
    add(S("accelerate", 12.0, 10.0), S("cruise", 80.0), S("turn", 20.0, -150.0), S("cruise", 60.0),
        S("climb", 6.0, 2.0), S("cruise", 40.0), S("climb", 6.0, 0.0), S("turn", 14.0, 75.0),
        S("cruise", 70.0), S("accelerate", 10.0, -19.0), S("static", 25.0),     # lights
        S("accelerate", 12.0, 14.0), S("turn", 12.0, -100.0), S("cruise", 60.0), S("turn", 15.0, 140.0),
        S("cruise", 50.0), S("accelerate", 10.0, 8.0), S("cruise", 120.0),     # the highway, 22 m/s
        S("turn", 20.0, -60.0), S("cruise", 60.0), S("accelerate", 10.0, -8.0), S("turn", 10.0, 30.0),
        S("cruise", 40.0), S("accelerate", 8.0, -6.0), S("turn", 10.0, -85.0), S("cruise", 50.0),
        S("accelerate", 12.0, -8.0), S("static", 30.0))                         # parked
    tunnel = (marks["tunnel_start"] + 15.0, 60.0)
    urban = (marks["urban_start"], marks["urban_end"] - marks["urban_start"])
    return segs, {"tunnel": tunnel, "urban": urban}


def drive():
    """The default: a ~30 min test drive in a realistic world -- each seed another unit on another
    day, its true errors drawn from the datasheets' spread (docs/simulation.md, 'realistic
    defaults'): stops at lights, hills, turns both ways, a tunnel (60 s without GPS), a town with
    multipath and magnetic disturbances; suspension, body oscillation, engine and road vibration."""
    segs, win = _road()
    s = Scenario("drive", segs, windows=win)
    realistic(s)
    return s


def realistic(s):
    """Set the realistic defaults on scenario ``s`` (its ``windows`` name the tunnel and the town).
    Magnitudes and their sources: docs/simulation.md."""
    g, a, m, p, v = s.gyro, s.accel, s.mag, s.gps, s.vehicle
    g.bias_instability_deg_h, g.rrw_deg_h_sqrt_h, g.unit_spread = 0.62, 0.03, 0.45
    g.sf_residual_ppm, g.misalign_residual_deg = 300.0, 0.03
    a.bias_instability_g, a.unit_spread = 18e-6, 0.7
    a.sf_residual_ppm, a.misalign_residual_deg = 200.0, 0.01
    v_per_g = 0.228                                     # Ra Iz [V/g]: Tab. 7's residual std [V] -> [g]
    a.thermal_residual_g = tuple(math.sqrt(3.0) * r / v_per_g for r in (5.4e-5, 1.46e-4, 5.98e-4))
    m.igrf, m.anomaly_nT = True, 60.0
    m.hard_iron_residual_mgauss, m.soft_iron_residual, m.misalign_deg = 1.5, 0.005, 0.3
    m.tempco_ppm_per_c, m.tempco_spread_ppm_per_c = -600.0, 50.0
    m.random_disturbances_per_min, m.urban_disturbances_per_min = 1.0, 4.0
    p.sigma_h_total_m, p.sigma_v_total_m = 2.12, 4.0
    p.sigma_h_slow_m, p.sigma_v_slow_m = 1.5, 2.5
    p.sigma_h_slow_range_m, p.tc_slow_range_s = (1.0, 2.0), (60.0, 300.0)
    p.sigma_vel_mps = 0.1
    p.latency_s, p.latency_jitter_s, p.latency_range_s = 0.05, 0.04, (0.03, 0.12)
    p.unit_spread = 0.2
    p.antenna_lever_arm_m = (0.52, -0.08, -1.02)
    p.num_sats, p.sats_variation, p.hdop = 10, 3, 0.9
    p.urban_sats, p.urban_noise_factor, p.multipath_per_min = 6, 1.8, 2.0
    p.multipath_m, p.multipath_s = (3.0, 15.0), (2.0, 8.0)
    if "tunnel" in s.windows:
        p.outages = (s.windows["tunnel"],)
    if "urban" in s.windows:
        p.urban = (s.windows["urban"],)
    v.roll_per_lat_acc_deg, v.pitch_per_lon_acc_deg = 0.5, 0.15
    v.slip_per_lat_acc_deg, v.rear_axle_m = 0.4, 1.3
    v.body_osc_deg = (0.05, 0.08)
    v.vibration = ((12.0, (0.05, 0.05, 0.03), (0.10, 0.10, 0.30)), (28.0, (0.08, 0.06, 0.04), (0.15, 0.15, 0.40)),
                   (45.0, (0.05, 0.05, 0.03), (0.10, 0.10, 0.30)), (70.0, (0.03, 0.03, 0.02), (0.10, 0.10, 0.20)))
    v.vibration_fm = (0.15, 40.0)
    v.imu_mount_sigma_deg = 0.3


# the realistic world's error sources, each a group of parameters (the error budget turns one on at a time)
ERROR_SOURCES = {
    "gps": ("gps.sigma_h_total_m", "gps.sigma_v_total_m", "gps.sigma_h_slow_m", "gps.sigma_v_slow_m",
            "gps.sigma_h_slow_range_m", "gps.tc_slow_range_s", "gps.sigma_vel_mps", "gps.latency_s",
            "gps.latency_jitter_s", "gps.latency_range_s", "gps.unit_spread", "gps.num_sats", "gps.sats_variation",
            "gps.urban", "gps.urban_sats",
            "gps.urban_noise_factor", "gps.multipath_per_min", "gps.multipath_m", "gps.multipath_s"),
    "tunnel": ("gps.outages",),
    "mag": ("mag.igrf", "mag.anomaly_nT", "mag.hard_iron_residual_mgauss", "mag.soft_iron_residual", "mag.misalign_deg",
            "mag.tempco_ppm_per_c", "mag.tempco_spread_ppm_per_c", "mag.random_disturbances_per_min",
            "mag.urban_disturbances_per_min", "gps.urban"),
    "gyro": ("gyro.bias_instability_deg_h", "gyro.rrw_deg_h_sqrt_h", "gyro.unit_spread", "gyro.sf_residual_ppm",
             "gyro.misalign_residual_deg"),
    "accel": ("accel.bias_instability_g", "accel.unit_spread", "accel.sf_residual_ppm", "accel.misalign_residual_deg",
              "accel.thermal_residual_g"),
    "vehicle": ("vehicle.roll_per_lat_acc_deg", "vehicle.pitch_per_lon_acc_deg", "vehicle.slip_per_lat_acc_deg",
                "vehicle.rear_axle_m",
                "vehicle.body_osc_deg",
                "vehicle.vibration", "vehicle.vibration_fm", "vehicle.imu_mount_sigma_deg"),
}


INSTALLATION = ("gps.antenna_lever_arm_m",)     # the car's geometry: in every budget run (the configuration has it)


def drive_with(sources):
    """The default route and installation with only the error ``sources`` (names of
    ``ERROR_SOURCES``) at their realistic values, the rest as in the ideal world: the error
    budget's runs."""
    segs, win = _road()
    s = Scenario("drive", segs, windows=win)
    real = drive()
    for key in INSTALLATION:
        a, b = key.split(".")
        setattr(getattr(s, a), b, getattr(getattr(real, a), b))
    for src in sources:
        for key in ERROR_SOURCES[src]:
            a, b = key.split(".")
            setattr(getattr(s, a), b, getattr(getattr(real, a), b))
    s.default_duration_s = sum(x.T for x in segs)
    s.name = "drive[" + "+".join(sources) + "]" if sources else "drive[ideal sensors]"
    return s


def outage():
    """The ideal drive with a 30 s GPS outage on a straight (t = 400..430 s)."""
    s = Scenario("outage", _drive_segments())
    s.gps.outages = ((400.0, 30.0),)
    return s


def faults():
    """The ideal drive with gyro checksum errors, an ADC that stops at 120 s, NMEA noise,
    a magnetometer disturbance and a GPS outage."""
    s = Scenario("faults", _drive_segments())
    s.faults.gyro_checksum_error_rate = 0.001
    s.faults.adc_stops_axis, s.faults.adc_stops_at_s = 1, 120.0
    s.gps.nmea_error_rate = 0.02
    s.gps.outages = ((300.0, 20.0),)
    s.mag.disturbances = ((200.0, 10.0, (40.0, -30.0, 20.0)),)
    return s


def static():
    """The unit at rest, level, for Allan variance (default 3 h)."""
    return Scenario("static", [Segment("static", 10800.0)], default_duration_s=10800.0)


def tumble():
    """Multi-position calibration, the thesis' 160 positions (SPEC 4.2): static orientations of 30 s
    joined by 5 s rotations.  The first 60 (30 gravity directions x 2 headings, |pitch| <= 70 deg)
    already determine the SEM -- a shorter ``--duration`` keeps a prefix of them; the other 100
    (4 more headings, other pitches and rolls) fill in the sphere, for the gravity and the
    magnetic field directions alike (``tgins calibrate mag``)."""
    segs = [Segment("static", 30.0)]

    def add(yaws, pitches, rolls):
        for yaw in yaws:
            for pitch in pitches:
                for roll in rolls:
                    r = roll if roll <= 180.0 else roll - 360.0
                    segs.extend([Segment("rotate", 5.0, roll=r, pitch=pitch, yaw=yaw), Segment("static", 30.0)])
    add((0.0, 120.0), (-70.0, -35.0, 0.0, 35.0, 70.0), (0.0, 60.0, 120.0, 180.0, 240.0, 300.0))
    add((60.0, 180.0, 300.0, 240.0), (-60.0, -25.0, 10.0, 45.0, 65.0), (36.0, 108.0, 180.0, 252.0, 324.0))
    s = Scenario("tumble", segs)
    s.default_duration_s = sum(x.T for x in segs)
    return s


def thermal():
    """18 h static with a +-15 degC sweep (4 h period) around the steady temperature."""
    s = Scenario("thermal", [Segment("static", 64800.0)], default_duration_s=64800.0)
    s.thermal.t_start_c = s.thermal.t_steady_c
    s.thermal.sweep_amplitude_c = 15.0
    s.thermal.sweep_period_s = 14400.0
    return s


SCENARIOS = {"drive": drive, "ideal": ideal, "static": static, "tumble": tumble, "thermal": thermal,
             "outage": outage, "faults": faults}


def get(name):
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r} (choose from {', '.join(SCENARIOS)})")
    s = SCENARIOS[name]()
    if not s.default_duration_s:
        s.default_duration_s = sum(x.T for x in s.segments)
    return s
