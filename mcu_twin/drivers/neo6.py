"""u-blox NEO-6 GPS: UBX configuration messages and NMEA framing (SPEC.md 3.4).

UBX frame: 0xB5 0x62, class, id, length (u16 LE), payload, CK_A, CK_B
(8-bit Fletcher over class..payload).  The two configuration messages are
built from their fields here and must equal the thesis' u-center bytes
(tests check them).  NMEA: ``$ttsss,d1,...*hh\\r\\n`` with the XOR of the
bytes between ``$`` and ``*``.
"""
import struct
from mcu_twin.compat import const

BAUD = const(115200)
BITS_PER_CHAR = const(10)   # 8N1
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)   # tried by baud detection
FACTORY_BAUD = const(9600)
RATE_MS = const(200)        # 5 Hz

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


CFG_PRT_115200 = cfg_prt(BAUD)
CFG_RATE_200MS = cfg_rate(RATE_MS)


def nmea_checksum(buf, start, end):
    """XOR of ``buf[start:end]`` (the bytes between ``$`` and ``*``)."""
    c = 0
    for i in range(start, end):
        c ^= buf[i]
    return c
