"""Honeywell HMR-2300 model: command interpreter and sample stream.

Receives command lines (terminated by ``\\r``) at 19200 baud 8N1 and answers
per SPEC.md 3.3 (``BINARY ON``, ``S/R ON``, ``OK``, ``AVG ON``; ``?`` for an
unknown command).  ESC stops continuous output, ``*99P`` selects poll mode
(and, in poll mode, asks for one sample), ``*99C`` starts continuous output
at the configured rate.  ``*99WE`` may precede a command on the same line.
Power-up state (its EEPROM): continuous ASCII output at 20 samples/s.
Binary sample: X, Y, Z int16 big-endian + ``\\r``; ASCII sample:
``SX,XXX SY,YYY SZ,ZZZ\\r`` style text (approximate datasheet format).
Field values come from ``field_counts(t_s)`` (the world's magnetometer model).
"""
import struct

from mcu_twin.drivers import hmr2300 as proto
from hil.world.clock import NS_PER_S


class Hmr2300:
    def __init__(self, clock, tx_line, field_counts):
        self.clock, self.tx, self.field_counts = clock, tx_line, field_counts
        self.binary, self.continuous, self.rate = False, True, 20
        self.sr_auto, self.avg = False, False
        self._line = bytearray()
        self._gen = 0
        self.samples_sent = 0
        self.replies = []
        self._start_stream(0)

    def _start_stream(self, t_ns):
        self._gen += 1
        gen = self._gen
        period = NS_PER_S // self.rate
        self.clock.every(period, lambda t: self._emit(t, gen), first_ns=t_ns + period)

    def _emit(self, t_ns, gen):
        if gen != self._gen or not self.continuous:
            return False
        self._send_sample(t_ns)
        return True

    def _send_sample(self, t_ns):
        x, y, z = self.field_counts(t_ns / NS_PER_S)
        if self.binary:
            data = struct.pack(">hhh", x, y, z) + b"\r"
        else:
            data = ("%7s %7s %7s\r" % tuple("{:,}".format(v) for v in (x, y, z))).encode()
        self.tx.send(t_ns, data)
        self.samples_sent += 1

    def _reply(self, t_ns, text):
        self.replies.append(text)
        self.tx.send(t_ns, text)

    def receive(self, t_ns, data):
        """Bytes from the host (a UART burst)."""
        for b in data:
            if b == 0x1B:
                self.continuous = False
                self._gen += 1
                self._line = bytearray()
            elif b == 0x0D:
                self._command(t_ns, bytes(self._line))
                self._line = bytearray()
            elif len(self._line) < 64:
                self._line.append(b)

    def _command(self, t_ns, line):
        toks = [t for t in line.split(b" ") if t]
        if toks and toks[0].endswith(b"WE") and len(toks) > 1:
            toks = toks[1:]                   # write enable + command on one line
        if not toks:
            return
        tok = toks[0]
        if not (tok.startswith(b"*99") or tok.startswith(b"*00")):
            self._reply(t_ns, b"?\r")
            return
        cmd = tok[3:]
        if cmd == b"WE":
            self._reply(t_ns, b"OK\r")
        elif cmd == b"P":
            if self.continuous:
                self.continuous = False
                self._gen += 1
            else:
                self._send_sample(t_ns)
        elif cmd == b"C":
            self.continuous = True
            self._start_stream(t_ns)
        elif cmd in (b"B", b"A"):
            self.binary = cmd == b"B"
            self._reply(t_ns, b"BINARY ON\r" if self.binary else b"ASCII ON\r")
        elif cmd in (b"TN", b"TF"):
            self.sr_auto = cmd == b"TN"
            self._reply(t_ns, b"S/R ON\r" if self.sr_auto else b"S/R OFF\r")
        elif cmd in (b"VN", b"VF"):
            self.avg = cmd == b"VN"
            self._reply(t_ns, b"AVG ON\r" if self.avg else b"AVG OFF\r")
        elif cmd.startswith(b"R="):
            try:
                r = int(cmd[2:])
            except ValueError:
                r = -1
            if r in proto.RATES_HZ:
                self.rate = r
                self._reply(t_ns, b"OK\r")
            else:
                self._reply(t_ns, b"?\r")
        else:
            self._reply(t_ns, b"?\r")
