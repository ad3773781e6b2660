"""In-process wires between device models, recorders and firmware ports.

A ``UartLine`` is one direction of a serial link: it knows the baud rate and
frame length, serialises bursts back to back when the line is busy, and hands
each burst (start time of its first start bit, bytes) to its sinks:
recorders, and receivers that get the burst when its last stop bit has
passed (an idle-line interrupt, one character time later).  A receiver at a
different baud rate gets garbage of the corresponding length, as a real UART
would (framing errors): deterministic, derived from the bytes.
"""
from hil.clock import NS_PER_S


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

    def set_baud(self, baud):
        self.baud = int(baud)
        self.char_ns = self.bits * NS_PER_S / self.baud

    def send(self, t_ns, data):
        """Transmit ``data`` starting no earlier than ``t_ns``; returns the end time [ns]."""
        if not data:
            return t_ns
        start = max(int(t_ns), self.busy_until_ns)
        end = start + int(round(len(data) * self.char_ns))
        self.busy_until_ns = end
        self.bytes_sent += len(data)
        for r in self.recorders:
            r.write(start, data, self.baud)
        if self.receivers:
            idle = end + int(round(self.char_ns))
            for baud_of, cb in self.receivers:
                rx_baud = baud_of()
                payload = bytes(data) if rx_baud == self.baud else garble(data, self.baud, rx_baud)
                self.clock.at(max(idle, self.clock.now_ns), cb, idle, payload)
        return end

    def connect(self, callback, baud_of=None):
        """Deliver bursts to ``callback(t_ns, data)``; ``baud_of()`` is the receiver's baud."""
        self.receivers.append((baud_of or (lambda: self.baud), callback))


def garble(data, tx_baud, rx_baud):
    """What a UART at ``rx_baud`` makes of bytes sent at ``tx_baud``: junk of the right length."""
    n = max(1, int(len(data) * rx_baud / tx_baud))
    h = (sum(data) * 2654435761 + len(data) * 40503 + tx_baud) & 0xFFFFFFFF
    out = bytearray(n)
    for i in range(n):
        h = (h * 1103515245 + 12345) & 0xFFFFFFFF
        out[i] = (h >> 16) & 0xFF
    return bytes(out)
