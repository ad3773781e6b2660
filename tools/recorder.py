"""The host end of the navigation unit's serial link: capture, decode, collect.

A ``Recorder`` takes the bytes of one port as they arrive: it writes every byte to the capture
file at once (flushed at least once a second, so a killed session leaves what it received), and
feeds them to the byte-fed ``serial_frames.Decoder``, whose layout comes from the unit's info
message (SPEC 6.1: a host decodes by the info message, never by a hard-coded layout).  Data
messages become records (tuples of the announced fields), text messages (status, info) are kept
with their receipt time.  Nothing it is fed makes it raise: a data message that does not fit the
announced layout (or comes before any info message), one whose CRC-16 field (the extended
layout's ``CRC16[-]``) does not match, and an info message that does not parse are counted
(``skipped``, ``crc_errors``, ``bad_info``) and dropped.  The CRC is checked with
``binascii.crc_hqx``, the C implementation of the firmware's ``serial_frames.crc16`` (tested equal).  Nothing here knows whether the unit is a twin: ``tgins demo`` feeds it
from the simulated unit's port, a recording from a real port or a capture file (ROADMAP).
"""
import binascii
import time

import numpy as np

from mcu_twin.link import serial_frames as sf

NUMPY_TYPES = {1: "<u1", 2: "<u2", 3: "<u4", 4: "<u8", 5: "<f4", 6: "<i1", 7: "<i2", 8: "<i4", 9: "<i8", 10: "<f8"}


def layout_dtype(layout):
    """The numpy dtype of one data message's content under ``layout`` (its fields, then the ';')."""
    return np.dtype([(n, NUMPY_TYPES[t]) for n, t in zip(layout.names, layout.types)] + [("_end", "u1")])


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

    def tick(self):
        """Flush if ``flush_s`` has passed since the last flush (call it when no bytes come); a
        closed capture has nothing left to flush (the session's last view tick after its end)."""
        now = time.monotonic()
        if now - self.flushed >= self.flush_s and not self.f.closed:
            self.f.flush()
            self.flushed = now

    def close(self):
        if not self.f.closed:
            self.f.close()


class Recorder:
    def __init__(self, capture=None):
        self.capture = CaptureFile(capture) if capture else None
        self.layout = None          # serial_frames.Layout of the last info message
        self.segments = []          # [layout, bytearray of the contents of its data messages], in order
        self.n_records = 0
        self.texts = []             # (receipt time, [fields as str]) of text messages
        self.text_records = []      # the number of data records before each text message (its place in the log)
        self.crc_seed = 0xFFFF      # the CRC-16 of the layout's data header "##;X;" (the same for every message)
        self.skipped = 0            # data messages before an info message, or not of its layout
        self.crc_errors = 0
        self.bad_info = 0
        self.t = None
        self.bytes_fed = 0
        self.first_data_t = None    # the receipt time of the first data message kept
        # who else takes the stream as it is decoded (a MAVLink publisher): ``set_layout(names)``,
        # ``record(values, t)``, ``status(text, t)`` with the receipt time ``t``
        self.listeners = []
        self.decoder = sf.Decoder(on_text=self.take_text, on_data=self.take_data)

    def feed(self, data, t=None):
        """Bytes as they arrive on the port; ``t``: their receipt time (any unit; kept with texts)."""
        self.t = t
        self.bytes_fed += len(data)
        if self.capture is not None:
            self.capture.write(data)
        self.decoder.feed(data)

    def take_text(self, fields):
        """A text message's fields (the decoder's ``on_text``); an info message sets the layout."""
        self.texts.append((self.t, [f.decode(errors="replace") for f in fields]))
        self.text_records.append(self.n_records)
        if fields and fields[0] == b"002":
            try:
                lay = sf.Layout.from_info(fields)
            except (ValueError, IndexError):
                self.bad_info += 1
                return
            if self.layout is None or (lay.names, lay.types) != (self.layout.names, self.layout.types):
                self.segments.append([lay, bytearray()])
            self.layout = lay
            self.decoder.data_x = lay.size + 1          # a data header of another length is no message
            self.crc_seed = binascii.crc_hqx(b"##;%d;" % (lay.size + 1), 0xFFFF)
            for li in self.listeners:
                li.set_layout(lay.names)
        elif len(fields) > 1 and fields[0] == b"004":
            for li in self.listeners:
                li.status(fields[1].decode(errors="replace"), self.t)

    def take_data(self, buf, x):
        """A data message's content ``buf[:x]`` (the decoder's ``on_data``): kept if it fits the layout."""
        lay = self.layout
        if lay is None or x != lay.size + 1:
            self.skipped += 1
            return
        content = bytes(buf[:x])
        if lay.crc:
            k = lay.size - 2
            if binascii.crc_hqx(content[:k], self.crc_seed) != content[k] | (content[k + 1] << 8):
                self.crc_errors += 1
                return
        self.segments[-1][1] += content              # compact: decoded in bulk by ``arrays``
        if not self.n_records:
            self.first_data_t = self.t
        self.n_records += 1
        if self.listeners:
            values = lay.unpack(content)
            for li in self.listeners:
                li.record(values, self.t)

    def arrays(self, free=False):
        """The decoded log: field name -> float64 array (a ``time`` field int64), every field
        announced by any info message (NaN where a segment of another layout has none), in order.
        ``free``: the recorder's bytes are released (the session is over)."""
        parts = [np.frombuffer(buf, dtype=layout_dtype(lay)) for lay, buf in self.segments]     # views
        names = []
        for lay, _ in self.segments:
            names += [n for n in lay.names if n not in names]
        out = {}
        for n in names:
            dt = np.int64 if n.startswith("time") else np.float64
            cols = [p[n].astype(dt) if n in p.dtype.names else np.full(len(p), np.nan) for p in parts]
            out[n] = cols[0] if len(cols) == 1 else np.concatenate(cols)
        del parts                                      # the views end: the buffers may grow again
        if free:
            self.segments = [[lay, bytearray()] for lay, _ in self.segments[-1:]]
        return out

    @property
    def records(self):
        """The decoded data messages as tuples (for a short stream: a long one is ``arrays()``)."""
        return [lay.unpack(bytes(buf[k:k + lay.size + 1])) for lay, buf in self.segments
                for k in range(0, len(buf), lay.size + 1)]

    def last_record(self):
        """The newest data message's values (a tuple in the current layout's order), or None."""
        if not self.segments or not self.segments[-1][1]:
            return None
        lay, buf = self.segments[-1]
        return lay.unpack(bytes(buf[-(lay.size + 1):]))

    def counters(self):
        """What the recorder took and dropped: messages, bytes, and each kind of damage."""
        d = self.decoder
        return {"data_messages": self.n_records, "text_messages": d.text, "bad_frames": d.bad,
                "crc_errors": self.crc_errors, "skipped": self.skipped, "bad_info": self.bad_info,
                "bytes": self.bytes_fed}

    def status_messages(self):
        """The texts of the unit's status messages (id 004), in order."""
        return [f[1] for _, f in self.texts if len(f) > 1 and f[0] == "004"]

    def close(self):
        """End of the stream: the decoder gives up a pending candidate; the capture is closed."""
        self.decoder.flush()
        if self.capture is not None:
            self.capture.close()
