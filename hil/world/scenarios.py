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
from hil.world.trajectory import Segment, Trajectory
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
    "faults.gyro_checksum_error_rate": (0.0, 1.0, False), "faults.dead_adc": (-1, 2, False),
    "faults.adc_stops_axis": (-1, 2, False), "faults.adc_stops_at_s": (0.0, INF, False),
}
CHOICES = {"gps.remembered_baud": neo6.BAUD_RATES}
# variable-length tuples: the shape of one element ("n": a number; (...): a nested tuple), its limits
SHAPES = {
    "gps.outages": (("n", "n"), "((start [s] >= 0, duration [s] > 0), ...)"),
    "mag.disturbances": (("n", "n", ("n", "n", "n")), "((start [s] >= 0, duration [s] > 0, (dN, dE, dD) [mGauss]), ...)"),
}
NOT_SETTABLE = ("name", "segments", "default_duration_s")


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
    default_duration_s: float = 0.0

    def trajectory(self):
        return Trajectory(self.segments, self.lat0_deg, self.lon0_deg, self.h0_m, self.yaw0_deg)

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
                    or any(x[0] < 0 or x[1] <= 0 for x in value):
                raise ValueError(f"parameter {key!r} takes {what}, not {value!r}")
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


def drive():
    """60 s static alignment, then a ~10 min car drive with straights, turns and hills."""
    return Scenario("drive", _drive_segments())


def outage():
    """The drive with a 30 s GPS outage on a straight (t = 400..430 s)."""
    s = Scenario("outage", _drive_segments())
    s.gps.outages = ((400.0, 30.0),)
    return s


def faults():
    """The drive with gyro checksum errors, an ADC that stops at 120 s, NMEA noise,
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
    """Multi-position calibration: 60 static orientations of 30 s (30 gravity directions x 2 headings, |pitch| <= 70 deg)."""
    segs = [Segment("static", 30.0)]
    for yaw in (0.0, 120.0):
        for pitch in (-70.0, -35.0, 0.0, 35.0, 70.0):
            for roll in (0.0, 60.0, 120.0, 180.0, 240.0, 300.0):
                r = roll if roll <= 180.0 else roll - 360.0
                segs += [Segment("rotate", 5.0, roll=r, pitch=pitch, yaw=yaw), Segment("static", 30.0)]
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


SCENARIOS = {"drive": drive, "static": static, "tumble": tumble, "thermal": thermal,
             "outage": outage, "faults": faults}


def get(name):
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r} (choose from {', '.join(SCENARIOS)})")
    s = SCENARIOS[name]()
    if not s.default_duration_s:
        s.default_duration_s = sum(x.T for x in s.segments)
    return s
