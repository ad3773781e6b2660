"""``tgins replay``: a ``.mat`` log played as if live (SPEC 7): the same views a recording shows,
at the log's own pace (``speed`` times real time), with seeking.

The playback position is the unit's time of the log (``time_s``); ``start_s`` is an offset from
its first record.  Each view tick shows the newest record at or before the position, the status
messages up to it and the track so far (rebuilt on a seek).  Keys on a terminal: space pause,
left/right 10 s, up/down 60 s, +/- speed, q quit.  ``Player.seek``/``pause`` are the same
actions for the browser or a script.  ``speed=float("inf")`` (``--speed max``) plays as fast as it
can, every record in order.  ``listeners`` (a MAVLink publisher) get every record played
(``record(values, t)``), every status message (``status(text, t)``) and a ``tick(t, counters)``
per step, ``t`` being the playback position; records jumped over by a seek are not played, and
at ``--speed max`` a step's newest record stands for it (the listeners' rates are wall-clock).
"""
import time

import numpy as np

from tools import matlog
from tools.live.state import TRACK_STEP_S, LiveState
from tools.live.terminal import SEEK_BIG_S, SEEK_SMALL_S

TICK_S = 0.01               # [s] wall time between steps (a listener's 50 Hz messages need < 20 ms)
MAX_BATCH = 2000            # records a step at --speed max (the views tick between steps)


class Player:
    def __init__(self, path, speed=1.0, start_s=0.0, views=(), state=None, keys=None, listeners=()):
        self.arrays, self.meta = matlog.load_recording(path)
        self.names = tuple(self.arrays)
        tname = next((n for n in self.names if n.startswith("time")), None)
        if tname is None or not len(self.arrays[tname]):
            raise matlog.LogError(f"{path}: a log with no data messages (nothing to replay)")
        self.t = np.asarray(self.arrays[tname], dtype=float) / 1000.0
        self.cols = [np.asarray(self.arrays[n], dtype=float) for n in self.names]
        self.rows = None                # a record's values as one row, built for the listeners only
        self.dt = float(np.median(np.diff(self.t[:1000]))) if len(self.t) > 1 else 0.0   # [s] between records
        self.listeners = list(listeners)
        self.fed = -1               # the last record given to the listeners
        self.state = state or LiveState(path, "replay")
        self.state.set_layout(self.names)
        self.state.info = self.meta["info"]
        self.state.span = (float(self.t[0]), float(self.t[-1]))
        self.state.speed = speed
        self.state.counters = dict(self.meta["counters"]) or {"data_messages": len(self.t)}
        self.views, self.keys = list(views), keys
        self.status = list(self.meta["status"])          # (unit time or None: before any data, text)
        self.pos = float(self.t[0]) + max(0.0, start_s)
        self.shown = -1             # index of the record shown
        self.status_shown = 0
        self._seek_to(self.pos)

    # ------------------------------------------------------------------ control
    def pause(self, paused=None):
        self.state.paused = (not self.state.paused) if paused is None else paused

    def seek(self, delta_s):
        self._seek_to(min(max(self.pos + delta_s, self.t[0]), self.t[-1]))

    def _seek_to(self, pos):
        """Jump to ``pos`` [s]: the track and the status log rebuilt up to it."""
        self.pos = pos
        k = int(np.searchsorted(self.t, pos, side="right"))
        pts = []
        lat, lon = self._col("LAT["), self._col("LON[")
        st = self.state
        if lat is not None and lon is not None:
            st.origin = None
            step = max(1, int(round(TRACK_STEP_S / max(self.dt, 1e-6)))) if self.dt > 0 else 1
            for i in range(0, k, step):
                if np.isfinite(lat[i]) and np.isfinite(lon[i]) and not (lat[i] == 0 and lon[i] == 0):
                    n, e = st.local_metres(lat[i], lon[i])
                    pts.append((float(self.t[i]), n, e))
        st.reset_track(pts)
        with st.lock:
            st.status = [(t, s) for t, s in self.status if t is None or t <= pos]
        self.status_shown = len(st.status)
        self.shown = -1
        self._show(k - 1)
        self.fed = k - 1

    def _col(self, prefix):
        for n, c in zip(self.names, self.cols):
            if n.startswith(prefix):
                return c
        return None

    def _show(self, i):
        if i < 0 or i == self.shown:
            return
        self.shown = i
        self.state.show_record([c[i] for c in self.cols], float(self.t[i]))

    # ------------------------------------------------------------------ playing
    def step(self, dt_wall):
        """Advance the position by ``dt_wall`` [s] of wall time; False at the log's end."""
        st = self.state
        n = len(self.t)
        if not st.paused:
            if st.speed == float("inf"):
                self.pos = float(self.t[min(self.shown + MAX_BATCH, n - 1)])
            else:
                self.pos += dt_wall * st.speed
        k = int(np.searchsorted(self.t, self.pos, side="right"))
        new = [(t, s) for t, s in self.status[self.status_shown:] if t is None or t <= self.pos]
        if self.listeners:
            for t, s in new:
                for li in self.listeners:
                    li.status(s, self.pos if t is None else t)
            if self.rows is None:
                self.rows = np.column_stack(self.cols)
            rows, t = self.rows, self.t
            # at --speed max a step is < 1 ms of wall time: its newest record stands for it (the
            # listeners send at wall-clock rates, with the newest record when due)
            first = max(self.fed + 1, k - 1) if st.speed == float("inf") else self.fed + 1
            for i in range(first, k):
                for li in self.listeners:
                    li.record(rows[i], t[i])
            for li in self.listeners:
                li.tick(self.pos, st.counters)
        self.fed = max(self.fed, k - 1)
        self._show(k - 1)
        for t, s in new:
            st.add_status(t, s)
        self.status_shown += len(new)
        st.rate_hz = 0.0 if st.paused or self.dt <= 0 or st.speed == float("inf") else st.speed / self.dt
        if st.speed == float("inf"):
            return self.shown < n - 1
        return self.pos <= self.t[-1]

    def handle(self, key):
        """One key: False to quit."""
        if key == "q":
            return False
        if key == "space":
            self.pause()
        elif key in ("left", "right", "up", "down"):
            self.seek({"left": -SEEK_SMALL_S, "right": SEEK_SMALL_S, "up": SEEK_BIG_S, "down": -SEEK_BIG_S}[key])
        elif key == "+" and self.state.speed != float("inf"):
            self.state.speed = min(self.state.speed * 2, 1024.0)
        elif key == "-":
            self.state.speed = 1024.0 if self.state.speed == float("inf") else max(self.state.speed / 2, 1.0 / 64)
        return True

    def run(self):
        """Play to the end (or q); returns the number of records shown last."""
        last = time.monotonic()
        try:
            while True:
                now = time.monotonic()
                more = self.step(now - last)
                last = now
                for v in self.views:
                    v.tick()
                if self.keys is not None and not all(self.handle(k) for k in self.keys.read()):
                    break
                if not more:
                    break
                if self.state.speed != float("inf"):
                    time.sleep(TICK_S)
        finally:
            self.state.done = True
            for v in self.views:
                v.tick(True)
        return self.shown + 1
