"""Named scenarios: motion + sensor parameters + faults, every value overridable.

``get(name)`` returns a fresh ``Scenario``; ``Scenario.override("gps.outages",
[[200, 30]])`` (or ``tgins simulate --set gps.outages=[[200,30]]``) changes
any parameter by dotted name.  Defaults are documented in ``sensors.py`` and
in docs/simulation.md.
"""
import dataclasses
import json

from hil.world import sensors
from hil.world.trajectory import Segment, Trajectory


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
        """Set a parameter by dotted name, e.g. ``gps.sigma_h_fast_m``."""
        obj, parts = self, key.split(".")
        for p in parts[:-1]:
            if not hasattr(obj, p):
                raise KeyError(f"unknown parameter {key!r}")
            obj = getattr(obj, p)
        if not hasattr(obj, parts[-1]) or parts[-1] == "segments":
            raise KeyError(f"unknown parameter {key!r}")
        old = getattr(obj, parts[-1])
        if isinstance(old, bool):
            value = bool(value)
        elif isinstance(old, (int, float)) and not isinstance(value, (int, float)):
            raise ValueError(f"parameter {key!r} needs a number")
        elif isinstance(old, float):
            value = float(value)
        elif isinstance(old, tuple):
            value = _tuplify(value)
        setattr(obj, parts[-1], value)

    def metadata(self):
        d = dataclasses.asdict(self)
        d["segments"] = [s.to_dict() for s in self.segments]
        return d

    def metadata_json(self):
        return json.dumps(self.metadata(), default=list)


def _tuplify(v):
    return tuple(_tuplify(x) for x in v) if isinstance(v, (list, tuple)) else v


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
