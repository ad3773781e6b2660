"""A whole capture file at once: the byte-fed decoder's result, at numpy speed (``tgins parse``).

``Recorder.feed`` runs the state machine of SPEC 6.1 over every byte (~15-20 MB/s).  A capture on
disk is mostly data messages back to back, all of the announced layout's length ``L``, so this
takes them as rows of a ``(m, L)`` view of the buffer and checks every row's frame at once (header,
the content's closing ';', the sum byte, ';\\r\\n'; the CRC-16 with ``binascii.crc_hqx``, as the
recorder does).  The run ends at the first row that is no message; from there, messages are
looked for one by one exactly as the byte-fed decoder accepts them:

* the decoder takes the **leftmost** position at which a whole valid message starts (a failed
  candidate is re-scanned from its second byte, so a message hiding in damage is found), then
  goes on after that message's end; a data message must have the announced length once an info
  message has set it (``Decoder.data_x``);
* so the leftmost valid message at or after the current position is found here by looking at the
  next ``##;``/``$$;`` (``bytes.find``, C speed), and a run is tried again after each data message;
* every ``$``/``#`` byte outside accepted messages was the start of a failed candidate: the
  decoder's ``bad`` count.

The result fills a ``Recorder`` (its segments, texts, counters) exactly as feeding the bytes and
closing it would -- ``tests/test_pc_program.py`` checks that on damaged captures (hypothesis).
"""
import binascii

import numpy as np

from mcu_twin.link import serial_frames as sf
from tools.recorder import Recorder

_CRLF = (0x3B, 0x0D, 0x0A)


def _frame_at(buf, q, data_x):
    """(kind, X, end) of the whole valid message starting at ``buf[q]`` (``##;``/``$$;`` there), or
    None: the byte-fed decoder's checks, in the same order of bytes."""
    n = len(buf)
    i = q + 3
    x = 0
    k = 0
    while i < n and 0x30 <= buf[i] <= 0x39 and k < 4 and (k > 0 or buf[i] != 0x30):
        x = x * 10 + buf[i] - 0x30
        k += 1
        i += 1
    if k == 0 or i >= n or buf[i] != 0x3B or not 0 < x <= sf.MAX_CONTENT:
        return None
    kind = buf[q]
    if kind == 0x23 and data_x and x != data_x:
        return None
    s = i + 1
    e = s + x                        # the sum byte
    if e + 3 >= n or buf[e - 1] != 0x3B or buf[e] != (sum(buf[s:e]) & 0xFF) \
            or buf[e + 1] != 0x3B or buf[e + 2] != 0x0D or buf[e + 3] != 0x0A:
        return None
    return kind, x, s, e + 4


class _Finder:
    """The next ``##;`` and ``$$;`` at or after a position, each found once (``bytes.find``)."""

    def __init__(self, buf):
        self.buf = buf
        self.next = {b"##;": -2, b"$$;": -2}

    def at_or_after(self, i):
        best = -1
        for pat, at in self.next.items():
            if at != -1 and at < i:
                at = self.buf.find(pat, i)
                self.next[pat] = at
            if at != -1 and (best == -1 or at < best):
                best = at
        return best


def parse(buf, rec=None):
    """``buf`` (a whole capture) into ``rec`` (a new ``Recorder`` by default), as ``rec.feed(buf)``
    then ``rec.close()`` would leave it; returns ``rec``."""
    rec = rec or Recorder()
    buf = bytes(buf)
    a = np.frombuffer(buf, np.uint8)
    n = len(buf)
    find = _Finder(buf)
    dec = rec.decoder
    i = 0
    bad = 0
    while True:
        q = find.at_or_after(i)
        while q != -1:
            f = _frame_at(buf, q, dec.data_x)
            if f is not None:
                break
            q = find.at_or_after(q + 1)
        end = n if q == -1 else q
        bad += buf.count(b"#", i, end) + buf.count(b"$", i, end)
        if q == -1:
            break
        kind, x, s, i = f
        if kind == 0x24:
            dec.text += 1
            rec.t = None
            rec.take_text(buf[s:s + x].split(b";")[:-1])
            continue
        i = _data_run(rec, buf, a, q, s - q, x, i)
    dec.bad += bad
    rec.bytes_fed += n
    return rec


def _data_run(rec, buf, a, q, h, x, end):
    """The data message at ``q`` (header ``h`` bytes, content ``x``, accepted) and the rows of the
    same length right after it that are whole messages too; returns the position after the run."""
    dec = rec.decoder
    L = h + x + 4
    if dec.data_x != x:              # no layout yet: a message of any length, skipped
        dec.data += 1
        rec.skipped += 1
        return end
    head = np.frombuffer(buf[q:q + h], np.uint8)
    p = q
    block = FIRST_BLOCK_ROWS
    while True:                      # blocks of rows, growing: a run that ends early costs little
        m = min(block, (len(buf) - p) // L)
        v = a[p:p + m * L].reshape(m, L)
        ok = (v[:, :h] == head).all(axis=1)
        ok &= v[:, h + x - 1] == 0x3B
        for j, c in enumerate(_CRLF):
            ok &= v[:, h + x + 1 + j] == c
        ok &= v[:, h:h + x].sum(axis=1, dtype=np.uint32).astype(np.uint8) == v[:, h + x]
        whole = bool(ok.all())
        k = m if whole else int(np.argmin(ok))
        if p == q:
            k = max(k, 1)            # row 0 was checked by the caller
        if k:
            _take_rows(rec, buf, v[:k, h:h + x], p + h, L)
        p += k * L
        if not whole or k < block:
            return p
        block = min(2 * block, BLOCK_ROWS)


FIRST_BLOCK_ROWS = 64
BLOCK_ROWS = 1 << 14


def _take_rows(rec, buf, rows, first, L):
    """Data messages of the current layout (their contents as ``rows``, the first at ``buf[first]``):
    into the recorder's log, those whose CRC-16 fails counted and dropped, as ``Recorder.take_data``."""
    m = len(rows)
    rec.decoder.data += m
    lay = rec.layout
    if lay.crc:
        k = lay.size - 2
        crc, seed, mv = binascii.crc_hqx, rec.crc_seed, memoryview(buf)
        got = rows[:, k].astype(np.uint16) | (rows[:, k + 1].astype(np.uint16) << 8)
        want = np.fromiter((crc(mv[o:o + k], seed) for o in range(first, first + m * L, L)), np.uint16, m)
        good = got == want
        if not good.all():
            rec.crc_errors += m - int(good.sum())
            rows = rows[good]
    rec.segments[-1][1] += rows.tobytes()
    rec.n_records += len(rows)


def parse_file(path):
    """A capture file -> a closed ``Recorder`` with its decoded log."""
    with open(path, "rb") as f:
        return parse(f.read())
