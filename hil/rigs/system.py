"""The whole system in simulation: world -> JSD twin -> CAN -> JN twin -> the JN's serial ports.

Both units boot at scenario time 0.  The JSD side (world + JSD) and the JN side (the JN) run on
two deterministic clocks joined by the CAN bus: the JN never sends on CAN, so after each world
chunk the frames the JSD sent (with their delivery times on the 1 Mbit/s bus) are queued on the
JN's clock, which then runs up to the world's time.  ``parallel=True`` splits the work over two
processes (two CPU cores): this one produces the world's open-loop half of each chunk
(``World.produce``) and queues it to a forked process that runs the chunk's events with the JSD
(``World.consume``) and queues its CAN frames back; this one feeds them to the JN.  Up to
``PIPELINE_CHUNKS`` chunks are in flight, the queues never make either side wait for the other
to read, and the bytes are identical to one process.

The JN side -- its ports, ``connect``/``send``, ``probe``, ``unit_counters()`` -- is
``jn_side.JnSide``.  The JN powers up when the run starts, so everything connected before hears
it from its first byte.  World observers (``rig.world.observers``) are called with each chunk once the JN has
caught up with it; in parallel mode they run in this process and get the chunk (the ``world``
they are handed is this process's idle copy), and ``rig.jsd`` is not the live JSD side:
``rig.jsd_stats`` has its counters after ``close``.
"""
import collections
import json
import multiprocessing
import os
import multiprocessing.queues
import queue
import traceback

import hil
from hil.rigs.jn_side import JnSide
from hil.rigs.jsd import JsdRig
from mcu_twin import config as unit_config

CHUNK_S = 2.0             # world chunk [s]: the JN catches up after each; short, so that with two processes
                          # the pipeline fills and drains quickly (the output does not depend on it)
PIPELINE_CHUNKS = 3       # parallel: chunks the JSD side may be ahead of the JN side
# the unit configuration shipped with TG-INS (what the unit knows of itself: config/unit.json)
# (found from the package, not this module: a compiled copy of this module lives in a cache)
CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(hil.__file__)), "..", "config")
DEFAULT_UNIT_CONFIG = os.path.join(CONFIG_DIR, "unit.json")
# the same unit in the ideal world's vehicle, whose antenna sits at the IMU (no lever arm)
IDEAL_UNIT_CONFIG = os.path.join(CONFIG_DIR, "unit_ideal.json")


class SystemRig(JnSide):
    def __init__(self, scenario, seed=1, noise=True, jn_kwargs=None, jsd_kwargs=None, record_hal=False, parallel=False,
                 tick_offset_us=0, unit_config=None, can_log=None):
        """``unit_config``: the navigation unit's configuration (``mcu_twin.config.UnitConfig``;
        default: config/unit.json) -- the JN gets that and its ports, nothing of ``scenario``.
        ``can_log``: a file for the JSD's CAN stream, written on the JSD side (in parallel mode its
        process, opened there: the JN's side, the run's bound, does not pay for it)."""
        if parallel and (record_hal or (jsd_kwargs or {}).get("can_log") or (jsd_kwargs or {}).get("can_bus")):
            raise ValueError("the MicroPython replay and CAN logs/buses need the JSD side in this process "
                             "(parallel=False)")
        self.jsd = JsdRig(scenario, seed, noise=noise, tick_offset_us=tick_offset_us, **(jsd_kwargs or {}))
        self.world = w = self.jsd.world
        self.parallel = parallel
        self.chunk_s = CHUNK_S
        self._child = None
        self.jsd_stats = None
        JnSide.__init__(self, unit_config or unit_config_default(), jn_kwargs, tick_offset_us)
        self.can_log = can_log
        if can_log and not parallel:
            self.jsd.open_can_log(can_log)
        self.jsd.can.remote = self._can_frames = []
        w.observers.append(self._catch_up)
        self.jn_hal = None
        if record_hal:                       # both units' port traffic, for the MicroPython replay
            from hil.replay.hal_log import HalRecorder
            self.jsd.hal = HalRecorder()
            self.jsd.hal.attach(self.jsd)
            self.jn_hal = HalRecorder()
            self.jn_hal.attach_jn(self, self.jn)
        self.started = False

    # ------------------------------------------------------------------ running
    def _catch_up(self, world, chunk):
        """After a world chunk: the JSD's frames onto the JN clock, the JN side up to the world's time."""
        self._advance(world.clock.now_ns, self._can_frames)
        self._can_frames.clear()

    def run(self, until_s):
        """Simulate up to ``until_s`` [s], continuing from where the last call stopped."""
        if not self.started:                    # power-up: the SysTick and the first status message
            self.started = True
            self.jn.start()
        if not self.parallel:
            self.jsd.world.run(until_s, self.chunk_s)
            return
        if self._child is None:
            self._start_child()
        pending = collections.deque()       # chunks handed to the JSD side, the JN not yet through them
        try:
            for inputs in self.world.produce(until_s, self.chunk_s):
                self._inbox.put(("chunk", inputs.for_events()))
                pending.append(inputs.chunk)
                if len(pending) > PIPELINE_CHUNKS:
                    self._take(pending.popleft())
            while pending:
                self._take(pending.popleft())
        except JsdSideError:
            raise
        except BaseException:               # this side failed (the JN, an observer, ^C): do not leave the other
            self._abort()
            raise

    def _abort(self):
        """The JSD side's process killed and its queues dropped, so that nothing waits for it at exit."""
        if self._child is not None:
            self._child.kill()
            self._child.join(5)
            for q in (self._inbox, self._outbox):
                q.cancel_join_thread()
                q.close()
            self._child = None

    def _take(self, chunk):
        """The JSD side's frames of the oldest pending chunk onto the JN clock; the observers."""
        msg = self._receive()
        if msg[0] != "frames":
            self.close()
            raise JsdSideError(msg[1])
        self._advance(msg[1], msg[2])
        self.world.chunk = chunk
        for ob in self.world.observers:
            if ob != self._catch_up:
                ob(self.world, chunk)

    def _receive(self):
        while True:
            try:
                return self._outbox.get(timeout=1.0)
            except queue.Empty:
                if not self._child.is_alive():
                    return ("error", "the process ended without a word")

    def _start_child(self):
        ctx = multiprocessing.get_context("fork")
        self._inbox, self._outbox = WideQueue(ctx), ctx.Queue()     # queues: neither side waits for the other to read
        self._child = ctx.Process(target=self._jsd_side, daemon=True)
        self._child.start()

    def _jsd_side(self):
        """The forked process: each chunk's inputs through the world's events and the JSD, its CAN
        frames back to the JN side."""
        frames, outbox = self._can_frames, self._outbox
        if self.can_log:
            self.jsd.open_can_log(self.can_log)

        def send_frames(world, chunk):
            outbox.put(("frames", world.clock.now_ns, list(frames)))
            frames.clear()
        self.world.observers[:] = [send_frames]
        try:
            while True:
                cmd = self._inbox.get()
                if cmd[0] == "chunk":
                    self.world.consume(cmd[1])
                else:
                    self.jsd.close()
                    outbox.put(("stats", self._jsd_counters()))
                    return
        except Exception:
            outbox.put(("error", traceback.format_exc()))

    def _jsd_counters(self):
        u, w = self.jsd.unit, self.world
        return {"can_frames": self.jsd.can.frames_sent, "cycles": u.tx.cycles, "ticks": u.ticks,
                "clock_events": w.clock.events_run,
                "gps_fix_errors": w.gps_model.log}     # (t, dN, dE, dD) of every fix: the raw GPS accuracy

    def close(self):
        if self._child is not None:
            self._inbox.put(("stop",))
            msg = self._receive()
            self.jsd_stats = msg[1] if msg[0] == "stats" else None
            self._child.join(10)
            if self._child.is_alive():
                self._child.kill()
            for q in (self._inbox, self._outbox):
                q.cancel_join_thread()      # chunks a failed side never took: do not wait at exit to flush them
                q.close()
            self._child = None
        else:
            self.jsd.close()
            self.jsd_stats = self._jsd_counters()


class JsdSideError(RuntimeError):
    """The JSD side failed in its process; ``child_traceback`` is its traceback."""

    def __init__(self, child_traceback):
        last = child_traceback.strip().splitlines()[-1] if child_traceback.strip() else "no word"
        super().__init__("JSD side failed: " + last)
        self.child_traceback = child_traceback


class WideQueue(multiprocessing.queues.Queue):
    """A queue whose pipe holds a chunk whole (Linux: up to fs.pipe-max-size, 1 MiB by default).

    With the default 64 KiB the parent's feeder thread pushes a ~1 MB chunk through in pieces, and
    needs the GIL -- busy with the JN -- for each piece, so the JSD side waited ~5 ms per chunk."""

    def __init__(self, ctx, size=1 << 20):
        super().__init__(ctx=ctx)
        try:
            import fcntl
            fcntl.fcntl(self._writer.fileno(), fcntl.F_SETPIPE_SZ, size)
        except (ImportError, AttributeError, OSError):
            pass                              # not Linux, or not allowed: the default pipe works, slower


def load_unit_config(path):
    """The unit configuration in the JSON file ``path`` (``mcu_twin.config.UnitConfig``)."""
    with open(path) as f:
        return unit_config.UnitConfig(json.load(f))


def unit_config_default(path=DEFAULT_UNIT_CONFIG):
    """A shipped unit configuration: config/unit.json (default), or ``IDEAL_UNIT_CONFIG``."""
    return load_unit_config(path)
