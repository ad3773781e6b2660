"""UBX, u-blox's binary protocol (SPEC.md 3.4): frame builder and the receiver of ACK-ACK/ACK-NAK.

Frame: 0xB5 0x62, class, id, length (u16 LE), payload, CK_A, CK_B (8-bit Fletcher over
class..payload).  Message fields are tables of ``struct`` formats, used by the firmware that
sends them and by the simulated receiver that answers (``hil``).
"""
import struct

from mcu_twin.compat import const

SYNC1 = const(0xB5)
SYNC2 = const(0x62)
CLS_ACK = const(0x05)
ID_ACK_NAK = const(0x00)
ID_ACK_ACK = const(0x01)
CLS_CFG = const(0x06)
ID_CFG_PRT = const(0x00)
ID_CFG_RATE = const(0x08)

# CFG-PRT payload layout (20 bytes): portID, reserved0, txReady, mode, baudRate,
# inProtoMask, outProtoMask, flags, reserved5
CFG_PRT_FMT = "<BBHIIHHHH"
CFG_PRT_UART1 = const(1)
CFG_PRT_MODE_8N1 = const(0x08D0)
CFG_RATE_FMT = "<HHH"       # measRate [ms], navRate [cycles], timeRef (1 = GPS)


def ubx_checksum(buf, start, end):
    """8-bit Fletcher (CK_A, CK_B) over ``buf[start:end]``."""
    a = 0
    b = 0
    for i in range(start, end):
        a = (a + buf[i]) & 0xFF
        b = (b + a) & 0xFF
    return a, b


def ubx_frame(cls, msg_id, payload):
    """A complete UBX frame (configuration time only: allocates)."""
    n = len(payload)
    body = bytes((cls, msg_id, n & 0xFF, n >> 8)) + bytes(payload)
    a, b = ubx_checksum(body, 0, len(body))
    return bytes((SYNC1, SYNC2)) + body + bytes((a, b))


def cfg_prt(baud):
    """CFG-PRT for UART1, 8N1 at ``baud``, UBX+NMEA in, UBX+NMEA out."""
    return ubx_frame(CLS_CFG, ID_CFG_PRT,
                     struct.pack(CFG_PRT_FMT, CFG_PRT_UART1, 0, 0, CFG_PRT_MODE_8N1,
                                 baud, 0x0007, 0x0003, 0, 0))


def cfg_rate(meas_ms):
    """CFG-RATE: one measurement every ``meas_ms``, navRate 1, GPS time."""
    return ubx_frame(CLS_CFG, ID_CFG_RATE, struct.pack(CFG_RATE_FMT, meas_ms, 1, 1))


def ack(cls, msg_id, ok):
    """ACK-ACK (ok) or ACK-NAK for the message ``cls``/``msg_id``."""
    return ubx_frame(CLS_ACK, ID_ACK_ACK if ok else ID_ACK_NAK, bytes((cls, msg_id)))


MAX_LEN = const(64)          # a longer claimed payload is no reply we asked for (ACK/NAK: 2 bytes)
_RAW = const(6 + MAX_LEN + 2)


class UbxAckParser:
    """Byte-fed UBX receiver for ACK-ACK / ACK-NAK (other frames up to ``MAX_LEN`` are skipped by length).

    ``byte(c)`` returns False when the current candidate fails (a wrong second sync byte, a
    claimed length over ``MAX_LEN``, a bad checksum): its bytes, ``c`` included, are then in
    ``raw[0:nraw]`` for the caller to scan again (``Neo6Driver``: from the byte after its first,
    so UBX framing never costs an intact NMEA sentence).  ``in_frame`` is True while bytes belong
    to a candidate.  Results: ``acked`` / ``naked`` hold (cls << 8) | id of the last acknowledged /
    rejected message, -1 for none; ``bad`` counts failed candidates after a full header.
    """

    def __init__(self):
        self.raw = bytearray(_RAW)       # the candidate's bytes: sync1 sync2 class id len_lo len_hi payload ck_a ck_b
        self.nraw = 0
        self.state = 0
        self.left = 0
        self.a = 0
        self.b = 0
        self.acked = -1
        self.naked = -1
        self.bad = 0
        self.in_frame = False

    def reset(self):
        self.state = 0
        self.nraw = 0
        self.in_frame = False

    def byte(self, c):
        st = self.state
        if st == 0:
            if c == SYNC1:
                self.state = 1
                self.in_frame = True
                self.raw[0] = c
                self.nraw = 1
            return True
        raw = self.raw
        raw[self.nraw] = c
        self.nraw += 1
        if st == 1:
            if c != SYNC2:
                self.state = 0
                self.in_frame = False
                return False
            self.state = 2
            self.a = 0
            self.b = 0
            return True
        if st == 2:                                   # class, id, length
            self.a = (self.a + c) & 0xFF
            self.b = (self.b + self.a) & 0xFF
            if self.nraw == 6:
                self.left = raw[4] | (raw[5] << 8)
                if self.left > MAX_LEN:
                    self.bad += 1
                    self.state = 0
                    self.in_frame = False
                    return False
                self.state = 3 if self.left > 0 else 4
            return True
        if st == 3:                                   # payload
            self.a = (self.a + c) & 0xFF
            self.b = (self.b + self.a) & 0xFF
            self.left -= 1
            if self.left == 0:
                self.state = 4
            return True
        if st == 4:
            if c != self.a:
                self.bad += 1
                self.state = 0
                self.in_frame = False
                return False
            self.state = 5
            return True
        # st == 5: CK_B
        self.state = 0
        self.in_frame = False
        if c != self.b:
            self.bad += 1
            return False
        if raw[2] == CLS_ACK and raw[4] == 2 and raw[5] == 0:
            key = (raw[6] << 8) | raw[7]
            if raw[3] == ID_ACK_ACK:
                self.acked = key
            elif raw[3] == ID_ACK_NAK:
                self.naked = key
        self.nraw = 0
        return True
