"""The terminal face of the live view: a dashboard redrawn a few times a second (ANSI), and the
replay's keys; ``PlainView`` for a stream that is not a terminal (a log file, a test): the status
messages as they come and one line of numbers every few seconds.

Keys (replay, on a terminal): space pause/play, left/right seek 10 s, up/down 60 s, +/- speed x2
/ /2, q quit (a recording: q or Ctrl-C stops it and writes the ``.mat``).
"""
import os
import select
import sys
import time

SEEK_SMALL_S = 10.0
SEEK_BIG_S = 60.0


def _fmt(v, name=""):
    if v is None:
        return "-"
    if name in ("LAT", "LON"):
        return "%.8f" % v                       # 1e-8 deg ~ 1 mm: the float64 fields' worth
    a = abs(v)
    if a != 0 and (a >= 1e6 or a < 1e-3):
        return "%.4e" % v
    if a >= 1000:
        return "%.2f" % v
    return "%.6f" % v if a < 100 else "%.4f" % v


class TerminalView:
    """Redraws the whole screen from ``state.snapshot()`` every ``period_s``."""

    def __init__(self, state, stream=None, period_s=0.25, columns=3):
        self.state, self.stream = state, stream or sys.stdout
        self.period_s, self.columns = period_s, columns
        self.last = 0.0

    def tick(self, force=False):
        now = time.monotonic()
        if not force and now - self.last < self.period_s:
            return
        self.last = now
        self.stream.write("\x1b[H\x1b[2J" + self.render() + "\n")
        self.stream.flush()

    def render(self):
        s = self.state.snapshot(track_from=1 << 62)
        c = s["counters"]
        lines = ["TG-INS %s  %s  %s" % (s["mode"], s["source"], s["info"].split(";")[1] if s["info"].count(";") > 1 else ""),
                 "unit time %s s   %.1f msg/s   data %d  text %d  bad frames %d  CRC errors %d  skipped %d  %s" % (
                     "-" if s["t_unit"] is None else "%.2f" % s["t_unit"], s["rate_hz"], c.get("data_messages", 0),
                     c.get("text_messages", 0), c.get("bad_frames", 0), c.get("crc_errors", 0), c.get("skipped", 0),
                     _bytes(c.get("bytes", 0)))]
        if s["mode"] == "replay" and s["span"]:
            lines.append("replay %s x%s   %.1f / %.1f s   [space] pause  [<-/->] 10 s  [up/down] 60 s  [+/-] speed  [q] quit"
                         % ("PAUSED" if s["paused"] else "playing", "%g" % s["speed"] if s["speed"] != "max" else "max", (s["t_unit"] or s["span"][0]) - s["span"][0],
                            s["span"][1] - s["span"][0]))
        if s["mode"] == "record":
            lines.append("[q] stop the recording and write the log (or Ctrl-C)")
        if s["note"]:
            lines.append(s["note"])
        lines.append("")
        cells = ["%-12s %14s %-7s" % (f["name"], _fmt(f["value"], f["name"]), f["unit"]) for f in s["fields"]]
        rows = (len(cells) + self.columns - 1) // self.columns
        for r in range(rows):
            lines.append("  ".join(cells[r + k * rows] for k in range(self.columns) if r + k * rows < len(cells)))
        lines.append("")
        lines.append("status:")
        for st in s["status"][-8:]:
            lines.append("  %9s  %s" % ("-" if st["t"] is None else "%.2f s" % st["t"], st["text"]))
        return "\n".join(lines)


class PlainView:
    """For a stream that is not a terminal: new status messages, and a line every ``period_s``."""

    def __init__(self, state, stream=None, period_s=5.0):
        self.state, self.stream, self.period_s = state, stream or sys.stdout, period_s
        self.last = time.monotonic()
        self.seen = 0

    def tick(self, force=False):
        s = self.state.snapshot(track_from=1 << 62)
        for st in s["status"][self.seen:]:
            self.stream.write("status %s: %s\n" % ("-" if st["t"] is None else "%.2f s" % st["t"], st["text"]))
        self.seen = len(s["status"])
        now = time.monotonic()
        if force or now - self.last >= self.period_s:
            self.last = now
            v = {f["name"]: f["value"] for f in s["fields"]}
            c = s["counters"]
            self.stream.write("t %s s  %d messages (%.0f/s)  bad %d  crc %d  lat %s lon %s alt %s  roll %s pitch %s yaw %s\n" % (
                "-" if s["t_unit"] is None else "%.2f" % s["t_unit"], c.get("data_messages", 0), s["rate_hz"],
                c.get("bad_frames", 0), c.get("crc_errors", 0), *(_fmt(v.get(k), k) for k in ("LAT", "LON", "ALT", "ROLL", "PITCH", "YAW"))))
        self.stream.flush()


def _bytes(n):
    return "%.1f MB" % (n / 1e6) if n >= 1e5 else "%d B" % n


class Keys:
    """Single key presses from a terminal's stdin (cbreak, no echo), restored on ``close``; on a
    stream that is not a terminal, none."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stdin
        self.fd = None
        try:
            if self.stream.isatty():
                import termios
                import tty
                self.fd = self.stream.fileno()
                self.saved = termios.tcgetattr(self.fd)
                tty.setcbreak(self.fd)
        except (OSError, ValueError, ImportError):
            self.fd = None

    def read(self):
        """The keys pressed since the last call: "space", "left", "right", "up", "down", "+", "-", "q"."""
        if self.fd is None:
            return []
        out = []
        while select.select([self.fd], [], [], 0)[0]:
            b = os.read(self.fd, 16)
            if not b:
                break
            i = 0
            while i < len(b):
                if b[i:i + 3] in (b"\x1b[D", b"\x1b[C", b"\x1b[A", b"\x1b[B"):
                    out.append({b"D": "left", b"C": "right", b"A": "up", b"B": "down"}[b[i + 2:i + 3]])
                    i += 3
                    continue
                ch = chr(b[i])
                out.append("space" if ch == " " else ch.lower())
                i += 1
        return out

    def close(self):
        if self.fd is not None:
            import termios
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)
            self.fd = None
