"""The host end of the navigation unit's serial link: capture, decode, collect.

A ``Recorder`` takes the bytes of one port as they arrive: it writes every byte to the capture
file at once (flushed at least once a second, so a killed session leaves what it received), and
feeds them to the byte-fed ``serial_frames.Decoder``, whose layout comes from the unit's info
message (SPEC 6.1: a host decodes by the info message, never by a hard-coded layout).  Data
messages become records (tuples of the announced fields), text messages (status, info) are kept
with their receipt time.  Nothing here knows whether the unit is a twin: ``tgins demo`` feeds it
from the simulated unit's port, a recording from a real port or a capture file (ROADMAP).
"""
import time

from mcu_twin.link import serial_frames as sf


class CaptureFile:
    """Raw bytes to ``path`` as they arrive, flushed once ``flush_s`` [s] of wall time has passed."""

    def __init__(self, path, flush_s=1.0):
        self.f = open(path, "wb")
        self.flush_s = flush_s
        self.flushed = time.monotonic()
        self.bytes = 0

    def write(self, data):
        self.f.write(data)
        self.bytes += len(data)
        now = time.monotonic()
        if now - self.flushed >= self.flush_s:
            self.f.flush()
            self.flushed = now

    def close(self):
        if not self.f.closed:
            self.f.close()


class Recorder:
    def __init__(self, capture=None):
        self.capture = CaptureFile(capture) if capture else None
        self.layout = None          # serial_frames.Layout of the last info message
        self.records = []           # decoded data messages (tuples), in order
        self.texts = []             # (receipt time, [fields as str]) of text messages
        self.skipped = 0            # data messages before an info message, or not of its layout
        self.t = None
        self.decoder = sf.Decoder(on_text=self._on_text, on_data=self._on_data)

    def feed(self, data, t=None):
        """Bytes as they arrive on the port; ``t``: their receipt time (any unit; kept with texts)."""
        self.t = t
        if self.capture is not None:
            self.capture.write(data)
        self.decoder.feed(data)

    def _on_text(self, fields):
        self.texts.append((self.t, [f.decode(errors="replace") for f in fields]))
        if fields and fields[0] == b"002":
            self.layout = sf.Layout.from_info(fields)

    def _on_data(self, buf, x):
        if self.layout is not None and x == self.layout.size + 1:
            self.records.append(self.layout.unpack(buf[:x]))
        else:
            self.skipped += 1

    def status_messages(self):
        """The texts of the unit's status messages (id 004), in order."""
        return [f[1] for _, f in self.texts if len(f) > 1 and f[0] == "004"]

    def close(self):
        """End of the stream: the decoder gives up a pending candidate; the capture is closed."""
        self.decoder.flush()
        if self.capture is not None:
            self.capture.close()
