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


class UbxAckParser:
    """Byte-fed UBX receiver for ACK-ACK / ACK-NAK (other frames are skipped by length).

    ``in_frame`` is True while bytes belong to a UBX frame (the driver then keeps
    them away from the NMEA parser).  Results: ``acked`` / ``naked`` hold
    (cls << 8) | id of the last acknowledged / rejected message, -1 for none.
    """

    def __init__(self):
        self.hdr = bytearray(6)          # sync1 sync2 class id len_lo len_hi
        self.state = 0
        self.i = 0
        self.left = 0
        self.a = 0
        self.b = 0
        self.p0 = 0
        self.p1 = 0
        self.acked = -1
        self.naked = -1
        self.bad = 0
        self.in_frame = False

    def byte(self, c):
        st = self.state
        if st == 0:
            if c == SYNC1:
                self.state = 1
                self.in_frame = True
            return
        if st == 1:
            if c == SYNC2:
                self.state = 2
                self.i = 2
                self.a = 0
                self.b = 0
            else:
                self.state = 0
                self.in_frame = False
            return
        if st == 2:                                   # class, id, length
            self.hdr[self.i] = c
            self.i += 1
            self.a = (self.a + c) & 0xFF
            self.b = (self.b + self.a) & 0xFF
            if self.i == 6:
                self.left = self.hdr[4] | (self.hdr[5] << 8)
                self.i = 0
                self.state = 3 if self.left > 0 else 4
                if self.left > 512:
                    self.bad += 1
                    self.state = 0
                    self.in_frame = False
            return
        if st == 3:                                   # payload
            if self.i == 0:
                self.p0 = c
            elif self.i == 1:
                self.p1 = c
            self.i += 1
            self.a = (self.a + c) & 0xFF
            self.b = (self.b + self.a) & 0xFF
            self.left -= 1
            if self.left == 0:
                self.state = 4
            return
        if st == 4:
            self.state = 5 if c == self.a else 0
            if self.state == 0:
                self.bad += 1
                self.in_frame = False
            return
        # st == 5: CK_B
        self.state = 0
        self.in_frame = False
        if c != self.b:
            self.bad += 1
            return
        if self.hdr[2] == CLS_ACK and self.hdr[4] == 2:
            key = (self.p0 << 8) | self.p1
            if self.hdr[3] == ID_ACK_ACK:
                self.acked = key
            elif self.hdr[3] == ID_ACK_NAK:
                self.naked = key
