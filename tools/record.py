"""``tgins record``: a live session with a unit on a serial port (SPEC 7, DESIGN 4).

GET info (001) until the info message (002) arrives -- again after ``answer_s`` without one (a
damaged answer, its checksum failed, is none) -- and give up with a clear message after ``tries``; the decoder is configured by the info message (``Recorder``).
Then GET status (003) once: a recording started after the unit's last status message (the
filter's start) still knows the unit's state.  Every byte read is in
``DIR/capture.bin`` as it arrives (flushed at least once a second, so SIGKILL leaves a capture
``tgins parse`` turns into the same log), decoded, and shown live (terminal and/or browser).  On
Ctrl-C, SIGTERM, ``--duration`` or the end of the stream (the port closed or the unit gone) the
log is written: ``DIR/log_YYYY-mm-dd_hhmmss.mat`` named by the recording's start (local time).
Data messages that arrive before the info message cannot be decoded (a host decodes by the info
message): they stay in the capture and are counted as skipped.
"""
import datetime
import os
import signal
import time

from mcu_twin.link import serial_frames as sf
from tools import matlog
from tools.live.state import LiveState
from tools.recorder import Recorder
from tools.serial_port import PortError, open_port

GET_INFO = sf.text_message(sf.ID_GET_INFO, "GET info about UNIT!")
GET_STATUS = sf.text_message(sf.ID_GET_STATUS, "GET status")
READ_MAX = 65536


class NoAnswer(Exception):
    """The unit did not answer GET info ``tries`` times."""


class Stop(Exception):
    """A signal asked the session to end (the log is written)."""


def _raise_stop(signum, frame):
    raise Stop(signal.Signals(signum).name)


class Session:
    """One recording: the port, the recorder, the views; ``run()`` until it ends."""

    def __init__(self, port_url, out_dir, baud=115200, tries=5, answer_s=1.0, duration_s=None, views=(),
                 state=None, port=None, listeners=(), keys=None):
        """``listeners``: who takes the decoded stream besides the views (a MAVLink publisher:
        ``Recorder.listeners``, and ``tick(t, counters)`` on every pass of the loop); ``keys``: a
        terminal's key presses (``live.terminal.Keys``): q stops."""
        self.url, self.out_dir, self.baud = port_url, out_dir, baud
        self.tries, self.answer_s, self.duration_s = tries, answer_s, duration_s
        self.port = port or open_port(port_url, baud)
        self.start = datetime.datetime.now()
        self.t0 = time.monotonic()
        self.capture_path = os.path.join(out_dir, "capture.bin")
        self.rec = Recorder(self.capture_path)
        self.rec.listeners.extend(listeners)
        self.listeners = list(listeners)
        self.state = state or LiveState(port_url, "record")
        self.views = list(views)
        self.keys = keys
        self.requests = 0
        self.ended = ""                  # why the session ended
        self.log_path = None

    # ------------------------------------------------------------------ I/O
    def _read(self):
        """The bytes waiting on the port (up to a read timeout); raises PortError when it is gone."""
        try:
            n = self.port.in_waiting
            data = self.port.read(min(max(n, 1), READ_MAX))
        except Exception as e:           # pyserial: SerialException / OSError (EIO when the other end closed)
            raise PortError(f"the port {self.url} closed: {str(e).splitlines()[0] if str(e) else type(e).__name__}")
        if data:
            self.rec.feed(data, time.monotonic() - self.t0)
        return data

    def _request_info(self):
        self.requests += 1
        self.state.note = "GET info (%d of %d) ..." % (self.requests, self.tries)
        self._write(GET_INFO)

    def _write(self, msg):
        try:
            self.port.write(msg)
        except Exception as e:
            raise PortError(f"cannot write to {self.url}: {str(e).splitlines()[0] if str(e) else type(e).__name__}")

    def _tick_views(self, force=False):
        self.state.from_recorder(self.rec)
        for li in self.listeners:
            li.tick(time.monotonic() - self.t0, self.rec.counters())
        for v in self.views:
            v.tick(force)
        if self.rec.capture is not None:
            self.rec.capture.tick()

    def handshake(self):
        """GET info until the unit's info message arrives (``tries`` times at most; a damaged
        answer -- a bad checksum -- is no answer, and is asked again ``answer_s`` later)."""
        while self.rec.layout is None:
            if self.requests >= self.tries:
                raise NoAnswer(f"no info message from {self.url} after {self.tries} GET info requests "
                               f"{self.answer_s:g} s apart (is a TG-INS unit on it, at {self.baud} baud?)")
            self._request_info()
            asked = time.monotonic()
            while self.rec.layout is None and time.monotonic() - asked < self.answer_s:
                self._read()
                self._tick_views()
        self.state.note = ""
        self._write(GET_STATUS)

    def run(self):
        """Handshake, then record until a stop; the log is written whatever ended it."""
        old = {s: signal.signal(s, _raise_stop) for s in (signal.SIGTERM,)} if _main_thread() else {}
        try:
            try:
                self.handshake()
                while True:
                    if self.duration_s is not None and time.monotonic() - self.t0 >= self.duration_s:
                        self.ended = "duration reached"
                        break
                    self._read()
                    self._tick_views()
                    if self.keys is not None and "q" in self.keys.read():
                        self.ended = "stopped (q)"
                        break
            except PortError as e:
                self.ended = str(e)
            except (KeyboardInterrupt, Stop) as e:
                self.ended = "stopped (%s)" % (e.args[0] if e.args else "Ctrl-C")
        finally:
            for s, h in old.items():
                signal.signal(s, h)
            self.finish()
        return self

    def finish(self):
        """End of the session: the capture closed, the log written (once)."""
        if self.log_path is not None:
            return
        try:
            self.port.close()
        except Exception:
            pass
        self.rec.close()
        self.log_path = os.path.join(self.out_dir, self.start.strftime("log_%Y-%m-%d_%H%M%S.mat"))
        matlog.save_recording(self.log_path, self.rec, self.start, rx_origin=0.0)
        self.state.done = True
        self._tick_views(force=True)


def _main_thread():
    import threading
    return threading.current_thread() is threading.main_thread()
