"""Raw device byte streams on disk, written as they are produced.

Each stream is ``NAME.bin`` (the bytes, in order) plus ``NAME.idx`` (one
record per burst, numpy dtype ``INDEX_DTYPE``, little-endian): ``t_ns`` the
time of the first start bit (SPI/ADC: the conversion instant), ``offset`` and
``length`` into the .bin, ``flags`` (ADC: the channel).  Byte k of a UART burst
ends at t_ns + (k+1) * char_ns, with char_ns = bits / baud.  ``streams.json``
describes every stream (device, baud, bits per character, units).
"""
import json
import os
import struct

import numpy as np

INDEX_DTYPE = np.dtype([("t_ns", "<i8"), ("offset", "<i8"), ("length", "<i4"), ("flags", "<i4")])
_INDEX = struct.Struct("<qqii")         # one INDEX_DTYPE record (a burst at a time: numpy's array was
assert _INDEX.size == INDEX_DTYPE.itemsize      # a third of a ``--can-log`` simulation's time)


class StreamRecorder:
    """Append-only writer of one device stream."""

    def __init__(self, directory, name, meta):
        self.name, self.meta = name, dict(meta)
        self._bin = open(os.path.join(directory, name + ".bin"), "wb")
        self._idx = open(os.path.join(directory, name + ".idx"), "wb")
        self.offset = 0
        self.bursts = 0
        self._pend_bin = bytearray()     # single bursts gathered until the next ``flush`` (the run's
        self._pend_idx = bytearray()     # chunk) or SPILL_B: an SPI transfer is a few bytes

    SPILL_B = 1 << 16

    def write(self, t_ns, data, flags=0):
        """Append one burst; UART streams put the burst's baud rate in ``flags``."""
        n = len(data)
        self._pend_bin += data
        self._pend_idx += _INDEX.pack(t_ns, self.offset, n, flags)
        self.offset += n
        self.bursts += 1
        if len(self._pend_idx) > self.SPILL_B:
            self._spill()

    def _spill(self):
        if self._pend_idx:
            self._bin.write(self._pend_bin)
            self._idx.write(self._pend_idx)
            self._pend_bin = bytearray()
            self._pend_idx = bytearray()

    def write_many(self, t_ns, blob, lengths, flags=None):
        """Vectorised append: bursts with start times ``t_ns`` and ``lengths`` concatenated in ``blob``."""
        self._spill()
        n = len(t_ns)
        rec = np.empty(n, dtype=INDEX_DTYPE)
        rec["t_ns"] = t_ns
        lengths = np.asarray(lengths)
        rec["offset"] = self.offset + np.concatenate([[0], np.cumsum(lengths)[:-1]])
        rec["length"] = lengths
        rec["flags"] = 0 if flags is None else flags
        self._bin.write(bytes(blob))
        self._idx.write(rec.tobytes())
        self.offset += int(lengths.sum())
        self.bursts += n

    def flush(self):
        self._spill()
        self._bin.flush()
        self._idx.flush()

    def close(self):
        self._spill()
        self._bin.close()
        self._idx.close()


class StreamSet:
    """All recorders of a run in one directory, plus ``streams.json``."""

    def __init__(self, directory):
        self.directory = directory
        os.makedirs(directory, exist_ok=True)
        self.recorders = {}

    def add(self, name, **meta):
        r = StreamRecorder(self.directory, name, meta)
        self.recorders[name] = r
        return r

    def flush(self):
        for r in self.recorders.values():
            r.flush()

    def close(self):
        info = {}
        for name, r in self.recorders.items():
            r.close()
            info[name] = dict(r.meta, bytes=r.offset, bursts=r.bursts)
        with open(os.path.join(self.directory, "streams.json"), "w") as f:
            json.dump(info, f, indent=1)
        return info


def read_stream(directory, name):
    """(bytes, index records) of one recorded stream."""
    with open(os.path.join(directory, name + ".bin"), "rb") as f:
        data = f.read()
    idx = np.fromfile(os.path.join(directory, name + ".idx"), dtype=INDEX_DTYPE)
    return data, idx
