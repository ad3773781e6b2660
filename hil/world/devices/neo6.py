"""u-blox NEO-6 model: remembered baud, UBX CFG with ACK, NMEA GGA/RMC/VTG.

At power-up the module talks at its remembered baud (scenario parameter,
factory 9600) and outputs one fix a second.  Bytes from the host that arrive
at another baud are garbage to it (``wires.garble``) and get no answer.  A
valid CFG-PRT (UART1) is acknowledged with ACK-ACK at the *current* baud, and
the module switches to the new baud when the ACK has left; a valid CFG-RATE
is acknowledged and changes the measurement period.  Other CFG messages get
ACK-NAK; frames with a bad checksum are ignored.  Each epoch's sentences
(GGA, RMC, VTG, one burst) leave ``latency`` after the epoch; during an
outage the fields are empty and the status void, as a receiver without a
fix reports them.
"""
import datetime
import math
import struct

from mcu_twin.drivers import nmea as nmea_proto, ubx
from hil.world.clock import NS_PER_S


class Neo6:
    def __init__(self, clock, tx_line, fix_at, params, seed_rng, quality_at=None, latency_rng=None, latency_s=None):
        self.clock, self.tx, self.fix_at, self.p = clock, tx_line, fix_at, params
        self.quality_at = quality_at        # t [s] -> (satellites, HDOP); None: the parameters' constants
        self.latency_rng = latency_rng      # draws the latency jitter (None: a fixed latency)
        self.latency_s = params.latency_s if latency_s is None else latency_s     # [s] before the jitter
        self.baud = params.remembered_baud
        tx_line.set_baud(self.baud)
        self.meas_ms = 1000
        self.rng = seed_rng
        self.acks, self.naks = 0, 0
        self._rx = bytearray()
        self._gen = 0
        self.sentences_sent = 0
        self.epoch0 = datetime.datetime(*[int(x) for x in params.start_utc[:6]])
        self._schedule(0)

    # ------------------------------------------------------------- output
    def _schedule(self, t_ns):
        self._gen += 1
        gen = self._gen
        period = self.meas_ms * 1_000_000
        first = (t_ns // period + 1) * period
        self.clock.every(period, lambda t: self._epoch(t, gen), first_ns=first)

    def _epoch(self, t_ns, gen):
        if gen != self._gen:
            return False
        fix = self.fix_at(t_ns / NS_PER_S)
        text = b"".join(self.sentences(t_ns / NS_PER_S, fix))
        lat = self.latency_s
        if self.latency_rng is not None and self.p.latency_jitter_s > 0:
            lat += self.latency_rng.uniform(0.0, self.p.latency_jitter_s)
        self.clock.at(t_ns + int(lat * NS_PER_S), self._send_epoch, text)
        return True

    def _send_epoch(self, text):
        if self.p.nmea_error_rate > 0 and self.rng.random() < self.p.nmea_error_rate:
            b = bytearray(text)
            b[int(self.rng.integers(1, len(b) - 2))] ^= 0x20
            text = bytes(b)
        self.tx.send(self.clock.now_ns, text)
        self.sentences_sent += 3

    def sentences(self, t_s, fix):
        """GGA, RMC, VTG for the epoch at ``t_s``; ``fix`` None during an outage."""
        utc = self.epoch0 + datetime.timedelta(seconds=t_s)
        hms = "%02d%02d%05.2f" % (utc.hour, utc.minute, utc.second + utc.microsecond / 1e6)
        date = utc.strftime("%d%m%y")
        if fix is None:
            return [nmea("GPGGA,%s,,,,,0,00,99.99,,,,,," % hms),
                     nmea("GPRMC,%s,V,,,,,,,%s,,,N" % (hms, date)),
                     nmea("GPVTG,,,,,,,,,N")]
        lat, lon, alt_msl, vn, ve, vd = fix
        spd = (vn * vn + ve * ve) ** 0.5
        kn, kmh = spd / 0.514444, spd * 3.6

        course = "%.2f" % (math.degrees(math.atan2(ve, vn)) % 360.0) if spd > 0.5 else ""
        la, lo = _ddmm(lat, 2, "NS"), _ddmm(lon, 3, "EW")
        sats, hdop = self.quality_at(t_s) if self.quality_at else (self.p.num_sats, self.p.hdop)
        return [nmea("GPGGA,%s,%s,%s,1,%02d,%.2f,%.1f,M,%.1f,M,," % (hms, la, lo, sats, hdop,
                                                                     alt_msl, self.p.geoid_sep_m)),
                nmea("GPRMC,%s,A,%s,%s,%.3f,%s,%s,,,A" % (hms, la, lo, kn, course, date)),
                nmea("GPVTG,%s,T,,M,%.3f,N,%.3f,K,A" % (course, kn, kmh))]

    # ------------------------------------------------------------- input
    def rx_baud(self):
        return self.baud

    def receive(self, t_ns, data):
        self._rx += data
        buf = self._rx
        while True:
            i = buf.find(b"\xb5\x62")
            if i < 0:
                del buf[:max(0, len(buf) - 1)]
                return
            del buf[:i]
            if len(buf) < 8:
                return
            n = buf[4] | (buf[5] << 8)
            if n > 512:
                del buf[:2]
                continue
            if len(buf) < 8 + n:
                return
            frame = bytes(buf[:8 + n])
            del buf[:8 + n]
            a, b = ubx.ubx_checksum(frame, 2, 6 + n)
            if (a, b) == (frame[6 + n], frame[7 + n]):
                self._handle(t_ns, frame[2], frame[3], frame[6:6 + n])

    def _handle(self, t_ns, cls, mid, payload):
        if cls != ubx.CLS_CFG:
            return
        if mid == ubx.ID_CFG_PRT and len(payload) == 20 and payload[0] == ubx.CFG_PRT_UART1:
            baud = struct.unpack(ubx.CFG_PRT_FMT, payload)[4]
            end = self.tx.send(t_ns, ubx.ack(cls, mid, True))
            self.acks += 1
            self.clock.at(max(end, self.clock.now_ns), self._set_baud, baud)
        elif mid == ubx.ID_CFG_RATE and len(payload) == 6:
            meas = struct.unpack(ubx.CFG_RATE_FMT, payload)[0]
            self.tx.send(t_ns, ubx.ack(cls, mid, True))
            self.acks += 1
            if meas >= 50:
                self.meas_ms = meas
                self._schedule(t_ns)
        else:
            self.tx.send(t_ns, ubx.ack(cls, mid, False))
            self.naks += 1

    def _set_baud(self, baud):
        self.baud = baud
        self.tx.set_baud(baud)


def nmea(body):
    """``$body*hh\\r\\n`` with the checksum rule of ``mcu_twin.drivers.neo6``."""
    b = body.encode()
    return b"$" + b + b"*%02X\r\n" % nmea_proto.nmea_checksum(b, 0, len(b))


def _ddmm(deg, width, hemis):
    h = hemis[0] if deg >= 0 else hemis[1]
    d = abs(deg)
    whole = int(d)
    minutes = (d - whole) * 60.0
    if round(minutes, 5) >= 60.0:
        whole, minutes = whole + 1, 0.0
    return "%0*d%08.5f,%s" % (width, whole, minutes, h)
