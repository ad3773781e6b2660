"""What the live views show, in one place: the newest values of the announced fields, the status
log, the rates and counters, and the track in local metres.

A recording (``from_recorder``: the bytes of a port, decoded) and a replay (``show_record``: a
row of a ``.mat`` log) fill the same state, so both faces look the same whatever feeds them.
Everything a view reads comes from ``snapshot()`` (a plain dict, also the browser's JSON), taken
under a lock: the web server answers from its own threads.
"""
import math
import threading
import time

from mcu_twin.nav import earth
from tools.matlog import var_name

TRACK_STEP_S = 0.2          # [s] of the unit's time between track points
TRACK_MAX = 50_000          # points kept (the oldest go first): ~2.8 h at 0.2 s
STATUS_MAX = 200


class LiveState:
    def __init__(self, source="", mode="record"):
        self.lock = threading.Lock()
        self.source = source            # the port or the log shown
        self.mode = mode                # "record" or "replay"
        self.names = ()
        self.values = None
        self.info = ""
        self.status = []                # [(unit time [s] or None, text)]
        self.counters = {}
        self.track = []                 # [(unit time [s], north [m], east [m])]
        self.track_epoch = 0            # changes when the track is not the old one with points added
        self.origin = None              # (lat, lon) [rad] of the first fix: the track's 0
        self.t_unit = None              # [s] the newest record's time
        self.rate_hz = 0.0
        self.paused = False
        self.speed = 1.0
        self.span = None                # replay: (first, last) unit time [s]
        self.note = ""                  # one line the program wants shown (a handshake, an error)
        self.done = False
        self._texts_seen = 0
        self._rate = (time.monotonic(), 0)

    # ------------------------------------------------------------------ feeding
    def set_layout(self, names):
        with self.lock:
            if tuple(names) != self.names:
                self.names = tuple(names)

    def add_status(self, t_s, text):
        with self.lock:
            self.status.append((t_s, text))
            del self.status[:-STATUS_MAX]

    def show_record(self, values, t_s=None):
        """The newest record (values in ``names`` order) and its unit time [s]."""
        with self.lock:
            self.values = tuple(values)
            self.t_unit = t_s
            self._track_point(values, t_s)

    def _track_point(self, values, t_s):
        d = dict(zip(self.names, values))
        lat, lon = d.get("LAT[deg]"), d.get("LON[deg]")
        if lat is None or lon is None or not (math.isfinite(lat) and math.isfinite(lon)) or (lat == 0 and lon == 0):
            return
        if t_s is not None and self.track and t_s - self.track[-1][0] < TRACK_STEP_S and t_s >= self.track[-1][0]:
            return
        n, e = self.local_metres(lat, lon)
        self.track.append((t_s if t_s is not None else 0.0, n, e))
        if len(self.track) > TRACK_MAX:             # the older half goes: a view fetches the track anew
            del self.track[:TRACK_MAX // 2]
            self.track_epoch += 1

    def local_metres(self, lat_deg, lon_deg):
        """(north, east) [m] of a position from the track's origin (the first fix shown)."""
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        if self.origin is None:
            self.origin = (lat, lon)
        rm, rn = earth.radii(self.origin[0])
        return (lat - self.origin[0]) * rm, (lon - self.origin[1]) * rn * math.cos(self.origin[0])

    def from_recorder(self, rec):
        """Take what a ``tools.recorder.Recorder`` decoded since the last call."""
        if rec.layout is not None:
            self.set_layout(rec.layout.names)
        for _, f in rec.texts[self._texts_seen:]:
            if f and f[0] == "002":
                with self.lock:
                    self.info = ";".join(f) + ";"
            elif len(f) > 1 and f[0] == "004":
                self.add_status(self.t_unit, f[1])
        self._texts_seen = len(rec.texts)
        now = time.monotonic()
        t0, n0 = self._rate
        if now - t0 >= 1.0:
            self.rate_hz = (rec.n_records - n0) / (now - t0)
            self._rate = (now, rec.n_records)
        with self.lock:
            self.counters = rec.counters()
        v = rec.last_record()
        if v is not None:
            d = dict(zip(self.names, v))
            t = next((d[n] for n in self.names if n.startswith("time")), None)
            self.show_record(v, t / 1000.0 if t is not None else None)

    def reset_track(self, points):
        with self.lock:
            self.track = list(points)
            self.track_epoch += 1

    # ------------------------------------------------------------------ reading
    def snapshot(self, track_from=0):
        """A plain dict of everything shown; ``track`` from point ``track_from`` on (the browser asks
        for what it has not got; when ``track_epoch`` is not the one it has, it starts again)."""
        with self.lock:
            fields = []
            if self.values is not None:
                for n, v in zip(self.names, self.values):
                    base, unit = var_name(n)
                    fields.append({"name": base, "unit": unit, "value": _finite(v)})
            return {"source": self.source, "mode": self.mode, "info": self.info, "fields": fields,
                    "t_unit": self.t_unit, "rate_hz": self.rate_hz, "counters": dict(self.counters),
                    "status": [{"t": t, "text": s} for t, s in self.status], "paused": self.paused,
                    "speed": self.speed if math.isfinite(self.speed) else "max", "span": self.span, "note": self.note, "done": self.done,
                    "track": [list(p) for p in self.track[track_from:]], "track_total": len(self.track),
                    "track_epoch": self.track_epoch}

    def value(self, prefix):
        """The newest value of the field whose name starts with ``prefix`` (e.g. ``"YAW["``), or None."""
        with self.lock:
            if self.values is None:
                return None
            for n, v in zip(self.names, self.values):
                if n.startswith(prefix):
                    return v
        return None


def _finite(v):
    v = float(v)
    return v if math.isfinite(v) else None
