"""A recorded JSD CAN stream into the navigation-unit twin: the regression replay (issue 13).

``CanReplayRig(frames, unit_config)`` builds the JN exactly as the system rig does
(``jn_side.JnSide``) and hands it the frames of a log -- python-can's formats (``.log`` candump,
``.asc``, ``.blf``, ``.csv``, ...; ``read_log``) -- as the bus delivered them: each frame takes
``SimCan.FRAME_NS`` on the 1 Mbit/s bus, back to back after the one before, from its logged time
(a logger's stamp: the frame's start on the bus, or the JSD's send time).  The frames are queued
world chunk by world chunk as ``system.SystemRig`` queues them, so the JN's events interleave
with the frames' in the same order and a replay of ``tgins simulate --can-log`` (or of the
``can.log`` ``tgins demo`` writes) gives the JN's bytes of the run itself.

Time: a simulated log is on the JSD's run time (both units boot at 0); a log with absolute
stamps (a real bus logger: more than ``ABSOLUTE_S``) is moved so that its first frame comes
``REAL_LOG_START_S`` after the JN powers up.  ``taps``: callables ``tap(t_ns, can_id, data)``
that see every frame at its delivery (the smoother's sensor record, ``estimator.sensor_record``).
"""
from hil.rigs.can_csv import CsvFrameReader
from hil.rigs.jn_side import JnSide
from hil.rigs.ports import SimCan
from hil.rigs.system import CHUNK_S
from hil.world.world import LOOKAHEAD_NS

ABSOLUTE_S = 1e6            # [s] a stamp above this is wall-clock time, not a run time
REAL_LOG_START_S = 0.5      # [s] after power-up: where a wall-clock log's first frame is put


class CanLogError(ValueError):
    """A CAN log that cannot be read: one line for the user."""


def _records(path):
    """(records of ``(timestamp [s], id, remote, error, data)``, the reader): python-can's CSV by
    ``can_csv`` (the same parse, no message object a frame), any other format by python-can."""
    if path.lower().endswith(".csv"):
        reader = CsvFrameReader(path)
        return reader, reader
    import can
    reader = can.LogReader(path)
    return ((float(m.timestamp), int(m.arbitration_id), m.is_remote_frame, m.is_error_frame, bytes(m.data))
            for m in reader), reader


def read_log(path):
    """Yield ``(t_ns, can_id, bytes)`` of every data frame of a python-can log, in file order."""
    try:
        records, reader = _records(path)
    except (ValueError, OSError) as e:
        raise CanLogError("cannot read CAN log %r: %s" % (path, e))
    shift, last = None, None
    try:
        for ts, can_id, remote, error, data in records:
            if error or remote:
                continue
            if shift is None:
                shift = (REAL_LOG_START_S - ts) if ts > ABSOLUTE_S else 0.0
            t_ns = int(round((ts + shift) * 1e9))
            if last is not None and t_ns < last:
                raise CanLogError("CAN log %r: time goes back at %.6f s (frames must be in time order)" % (path, ts))
            last = t_ns
            yield t_ns, can_id, data
    except (ValueError, IndexError, KeyError, UnicodeDecodeError) as e:
        if isinstance(e, CanLogError):
            raise
        raise CanLogError("CAN log %r: unreadable line or record (%s)" % (path, e))
    finally:
        stop = getattr(reader, "stop", None)
        if stop:
            stop()


class CanReplayRig(JnSide):
    def __init__(self, frames, unit_config, jn_kwargs=None, taps=()):
        JnSide.__init__(self, unit_config, jn_kwargs)
        self.frames = frames
        self.taps = list(taps)
        self.frames_in = 0
        self.last_ns = 0

    def run(self, until_s=None):
        """Replay every frame (and the JN up to ``until_s`` [s], or to the last frame's delivery)."""
        self.jn.start()
        bus_free = 0
        chunk_ns = int(round(CHUNK_S * 1e9))
        end = chunk_ns - LOOKAHEAD_NS
        pending = []
        taps = self.taps
        for t, can_id, data in self.frames:
            while t > end:
                self._advance(end, pending)
                pending = []
                end += chunk_ns
            bus_free = max(bus_free, t) + SimCan.FRAME_NS
            pending.append((bus_free, can_id, data))
            for tap in taps:
                tap(bus_free, can_id, data)
            self.frames_in += 1
        self.last_ns = bus_free
        stop = int(round(until_s * 1e9)) if until_s is not None else bus_free
        self.frames_to_jn(pending)
        while end < stop:
            self.clock.run_until(end)
            end += chunk_ns
        self.clock.run_until(stop)


def play(frames, bus, speed=1.0, stop=lambda: False, start_delay_s=0.0):
    """Send ``frames`` (``read_log``'s) on the python-can ``bus`` at their logged times, ``speed``
    times real time, the first ``start_delay_s`` [s] of wall time after the call; returns how many
    were sent.  A frame falls late when the host is busy, never early (a real bus's timing fault)."""
    import time
    import can
    t0 = time.perf_counter() + start_delay_s
    first = None
    n = 0
    for t_ns, can_id, data in frames:
        if stop():
            break
        if first is None:
            first = t_ns
        due = t0 + (t_ns - first) / 1e9 / speed
        wait = due - time.perf_counter()
        if wait > 0.0005:
            time.sleep(wait)
        bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
        n += 1
    return n


def main(argv=None):
    """``python -m hil.rigs.can_replay LOG --interface NAME [--channel CH] [--speed X]``: play a
    recorded JSD CAN stream onto a bus (for ``tgins twin jn`` without a JSD)."""
    import argparse
    import sys
    import can
    ap = argparse.ArgumentParser(prog="python -m hil.rigs.can_replay")
    ap.add_argument("log")
    ap.add_argument("--interface", required=True)
    ap.add_argument("--channel", default=None)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--start-delay", type=float, default=0.0, help="wall seconds before the first frame")
    a = ap.parse_args(argv)
    try:
        frames = list(read_log(a.log))
        bus = can.Bus(interface=a.interface, channel=a.channel)
    except (CanLogError, can.CanError, OSError, ValueError, ImportError) as e:
        print("can_replay: error: %s" % e, file=sys.stderr)
        return 2
    try:
        n = play(frames, bus, a.speed, start_delay_s=a.start_delay)
    finally:
        bus.shutdown()
    print("sent %d frames" % n)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
