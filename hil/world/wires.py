"""In-process wires between device models, recorders and firmware ports.

A ``UartLine`` is one direction of a serial link: it knows the baud rate and
frame length, serialises bursts back to back when the line is busy, and hands
each burst (start time of its first start bit, bytes) to its sinks:
recorders, and receivers that get the burst when its last stop bit has
passed (an idle-line interrupt, one character time later).  A receiver at a
different baud rate gets garbage of the corresponding length, as a real UART
would (framing errors): deterministic, derived from the bytes.
"""
from collections import deque

import numpy as np

from hil.world.clock import NS_PER_S


class UartLine:
    """One direction of a UART link at ``baud`` with ``bits`` per character."""

    def __init__(self, clock, baud, bits=10, name=""):
        self.clock, self.name = clock, name
        self.bits = bits
        self.set_baud(baud)
        self.busy_until_ns = 0
        self.recorders = []
        self.receivers = []     # (baud_getter, callback(t_ns, data))
        self.bytes_sent = 0
        self._series = deque()       # pending (idle-line time [ns], burst) of queue_series
        self._deliver_next = self._deliver_series     # bound once: it is scheduled once per burst

    def set_baud(self, baud):
        self.baud = int(baud)
        self.char_ns = self.bits * NS_PER_S / self.baud

    def _payload(self, data, rx_baud):
        if rx_baud != self.baud:
            return garble(data, self.baud, rx_baud)
        return data if type(data) is bytes else bytes(data)

    def send(self, t_ns, data):
        """Transmit ``data`` starting no earlier than ``t_ns``; returns the end time [ns].
        The receivers get it at its idle-line time."""
        if not data:
            return t_ns
        start = max(int(t_ns), self.busy_until_ns)
        end = start + int(round(len(data) * self.char_ns))
        self.busy_until_ns = end
        self.bytes_sent += len(data)
        for r in self.recorders:
            r.write(start, data, self.baud)
        idle = end + int(round(self.char_ns))         # idle-line interrupt: one character time later
        for baud_of, cb in self.receivers:
            self.clock.at(max(idle, self.clock.now_ns), cb, idle, self._payload(data, self.baud if baud_of is None else baud_of()))
        return end

    def plan_series(self, times_ns, length):
        """Line timing of a free-running device's bursts of ``length`` bytes, started at ``times_ns``
        (in time order): (first start bits [ns] array, idle-line times [ns] list).

        The series owns the line (the gyros' receive-only links), so its timing is worked out
        for all the bursts at once, vectorised, apart from the clock: ``World.produce`` plans,
        ``queue_series`` delivers (possibly a forked copy of this line, whose own
        ``busy_until_ns`` then stays behind)."""
        t = np.asarray(times_ns, dtype=np.int64)
        n = len(t)
        dur = int(round(length * self.char_ns))
        start = np.maximum(t, self.busy_until_ns)
        if n > 1 and np.any(start[1:] < start[:-1] + dur):      # back to back: wait in turn
            busy = self.busy_until_ns
            for k in range(n):
                start[k] = max(int(t[k]), busy)
                busy = int(start[k]) + dur
        if n:
            self.busy_until_ns = int(start[-1]) + dur
        return start, (start + (dur + int(round(self.char_ns)))).tolist()

    def queue_series(self, plan, blob, length):
        """Send the planned bursts (``blob``: their bytes back to back): the recorders get them all
        at once, and each burst then costs one clock event -- its delivery at the idle-line
        time -- with only the next one waiting in the event queue."""
        start, idle = plan
        n = len(idle)
        if not n:
            return
        self.bytes_sent += n * length
        for r in self.recorders:
            r.write_many(start, blob, np.full(n, length), np.full(n, self.baud))
        q = self._series
        was_idle = not q
        q.extend(zip(idle, [blob[k:k + length] for k in range(0, n * length, length)]))
        if was_idle:
            self.clock.at(max(q[0][0], self.clock.now_ns), self._deliver_next)

    def _deliver_series(self):
        q = self._series
        idle, data = q.popleft()
        for baud_of, cb in self.receivers:
            cb(idle, data if baud_of is None or baud_of() == self.baud else garble(data, self.baud, baud_of()))
        if q:
            self.clock.at(max(q[0][0], self.clock.now_ns), self._deliver_next)

    def connect(self, callback, baud_of=None):
        """Deliver bursts to ``callback(t_ns, data)``; ``baud_of()`` is the receiver's baud
        (None: always the line's)."""
        self.receivers.append((baud_of, callback))


def garble(data, tx_baud, rx_baud):
    """What a UART at ``rx_baud`` makes of bytes sent at ``tx_baud``: junk of the right length."""
    n = max(1, int(len(data) * rx_baud / tx_baud))
    h = (sum(data) * 2654435761 + len(data) * 40503 + tx_baud) & 0xFFFFFFFF
    out = bytearray(n)
    for i in range(n):
        h = (h * 1103515245 + 12345) & 0xFFFFFFFF
        out[i] = (h >> 16) & 0xFF
    return bytes(out)
