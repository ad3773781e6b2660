"""u-blox NEO-6 GPS receiver driver (SPEC.md 3.4): baud detection, configuration, then NMEA.

The configuration messages are UBX (``drivers.ubx``) built from their fields and must equal the
thesis' u-center bytes (tests check them); the fix arrives as NMEA (``drivers.nmea``).  The
receive path routes each byte: a UBX frame (from its 0xB5) to the ACK receiver, the rest to the
NMEA receiver.
"""
from mcu_twin.compat import const
from mcu_twin.drivers import ubx
from mcu_twin.drivers.nmea import FRAME_AT_ONCE, NmeaParser
from mcu_twin.drivers.ubx import CLS_CFG, ID_CFG_PRT, ID_CFG_RATE, SYNC1, UbxAckParser

BAUD = const(115200)
BITS_PER_CHAR = const(10)   # 8N1
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)   # tried by baud detection
FACTORY_BAUD = const(9600)
RATE_MS = const(200)        # 5 Hz

CFG_PRT_115200 = ubx.cfg_prt(BAUD)
CFG_RATE_200MS = ubx.cfg_rate(RATE_MS)

G_SEARCH = const(0)
G_RATE = const(1)
G_RUNNING = const(2)
G_FAILED = const(3)
ACK_TIMEOUT_MS = const(300)
SEARCH_ROUNDS = const(3)
MAX_RATE_TRIES = const(3)

_KEY_PRT = (CLS_CFG << 8) | ID_CFG_PRT
_KEY_RATE = (CLS_CFG << 8) | ID_CFG_RATE


class Neo6Driver:
    """Baud detection and configuration of the NEO-6, then NMEA (SPEC.md 3.4).

    For each rate in BAUD_RATES: set the UART to it and send CFG-PRT(115200);
    the rate at which ACK-ACK comes back is the module's stored one
    (``baud_found``).  Then UART -> 115200 and CFG-RATE 200 ms until acknowledged
    (``MAX_RATE_TRIES``).  Up to ``SEARCH_ROUNDS`` full searches, then failed.
    ``on_burst(buf, n)`` is the UART rx callback; ``poll(now_ms)`` advances the
    state machine from the main loop.  ``nmea`` holds the fix.
    """

    def __init__(self, uart):
        self.uart = uart
        self.ubx = UbxAckParser()
        self.scratch = bytearray(len(self.ubx.raw))
        self.nmea = NmeaParser()
        self.state = G_SEARCH
        self.baud_found = 0
        self._i = 0
        self._round = 0
        self._tries = 0
        self._sent_ms = -1

    def on_burst(self, buf, n):
        if not FRAME_AT_ONCE:
            for k in range(n):
                self._route(buf[k])
            return
        nm = self.nmea                          # a board: the NMEA framing at once, UBX routed
        ubx = self.ubx
        k = 0
        while k < n:
            if not ubx.in_frame:
                k = nm.take(buf, k, n)          # up to a 0xB5, a UBX frame's start
                if k >= n:
                    break
            self._route(buf[k])
            k += 1

    def _route(self, c):
        """A UBX candidate (from its 0xB5) to the ACK receiver, everything else to the NMEA receiver."""
        ubx = self.ubx
        if ubx.in_frame or c == SYNC1:
            if not ubx.byte(c):
                self._rescan()
        else:
            self.nmea.byte(c)

    def _rescan(self):
        """A UBX candidate failed: its first byte goes to the NMEA receiver (every byte not of an
        intact UBX frame reaches it exactly once: a 0xB5 inside a sentence breaks that sentence),
        the rest is routed again (an NMEA sentence that followed a stray 0xB5 or a truncated frame is
        received intact, late by <= ``ubx.MAX_LEN`` + 8 bytes); a candidate that fails inside them
        starts over the same way after its own first byte."""
        ubx = self.ubx
        nm = self.nmea
        sc = self.scratch
        n = ubx.nraw
        for i in range(n):
            sc[i] = ubx.raw[i]
        ubx.reset()
        nm.byte(sc[0])
        i = 1
        start = 0
        while i < n:
            c = sc[i]
            if ubx.in_frame or c == SYNC1:
                if not ubx.in_frame:
                    start = i
                if not ubx.byte(c):
                    ubx.reset()
                    nm.byte(sc[start])
                    i = start + 1
                    continue
            else:
                nm.byte(c)
            i += 1

    def poll(self, now_ms):
        st = self.state
        if st == G_SEARCH:
            if self._sent_ms < 0:
                self.ubx.acked = -1
                self.uart.set_baud(BAUD_RATES[self._i])
                self.uart.write(CFG_PRT_115200)
                self._sent_ms = now_ms
            elif self.ubx.acked == _KEY_PRT:
                self.baud_found = BAUD_RATES[self._i]
                self.uart.set_baud(BAUD)
                self.state = G_RATE
                self._sent_ms = -1
            elif now_ms - self._sent_ms >= ACK_TIMEOUT_MS:
                self._sent_ms = -1
                self._i += 1
                if self._i >= len(BAUD_RATES):
                    self._i = 0
                    self._round += 1
                    if self._round >= SEARCH_ROUNDS:
                        self.state = G_FAILED
        elif st == G_RATE:
            if self._sent_ms < 0:
                self.ubx.acked = -1
                self.uart.write(CFG_RATE_200MS)
                self._sent_ms = now_ms
            elif self.ubx.acked == _KEY_RATE:
                self.state = G_RUNNING
            elif now_ms - self._sent_ms >= ACK_TIMEOUT_MS:
                self._tries += 1
                self._sent_ms = -1
                if self._tries >= MAX_RATE_TRIES:
                    self.state = G_FAILED
