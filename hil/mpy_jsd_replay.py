# Runs INSIDE MicroPython (not imported by CPython): replays a hal_log into mcu_twin's JSD.
# Globals set by the caller before exec: EVENTS (path of the log), OUT (path for the CAN frames),
# UNIT_KW (dict for Jsd(...)).  Raises Divergence at the first request that differs.
import struct
from mcu_twin.units.jsd import Jsd


class Divergence(Exception):
    pass


class Log:
    def __init__(self, data):
        self.d = data
        self.i = 0
        self.count = 0

    def expect(self, tag):
        d = self.d
        if self.i >= len(d) or d[self.i] != tag:
            got = chr(d[self.i]) if self.i < len(d) else "end"
            raise Divergence("at byte %d: firmware did %s, recorded %s" % (self.i, chr(tag), got))
        self.i += 1
        self.count += 1


class Uart:
    def __init__(self, log, k):
        self.log = log
        self.k = k
        self.cb = None

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        lg = self.log
        lg.expect(0x57)
        k, n = struct.unpack_from("<BH", lg.d, lg.i)
        lg.i += 3
        if k != self.k or bytes(lg.d[lg.i:lg.i + n]) != bytes(buf):
            raise Divergence("UART %d write differs" % self.k)
        lg.i += n

    def set_baud(self, baud):
        lg = self.log
        lg.expect(0x42)
        k, b = struct.unpack_from("<BI", lg.d, lg.i)
        lg.i += 5
        if k != self.k or b != baud:
            raise Divergence("UART %d baud %d, recorded %d" % (self.k, baud, b))


class Spi:
    def __init__(self, log):
        self.log = log

    def transfer(self, cs, tx, rx, n):
        lg = self.log
        lg.expect(0x53)
        d = lg.d
        i = lg.i
        if d[i] != cs or d[i + 1] != n:
            raise Divergence("SPI transfer cs %d n %d, recorded cs %d n %d" % (cs, n, d[i], d[i + 1]))
        i += 2
        for k in range(n):
            if d[i + k] != tx[k]:
                raise Divergence("SPI MOSI differs at byte %d" % lg.i)
        i += n
        for k in range(n):
            rx[k] = d[i + k]
        lg.i = i + n


class Pin:
    def __init__(self, log):
        self.log = log

    def value(self, v=None):
        if v is not None:
            lg = self.log
            lg.expect(0x50)
            if lg.d[lg.i] != (1 if v else 0):
                raise Divergence("RESET pin level differs")
            lg.i += 1
        return 1


class Timer:
    def __init__(self, log):
        self.log = log
        self.cb = None

    def start(self, period_us, cb):
        self.log.expect(0x4D)
        self.cb = cb


class Can:
    def __init__(self, log):
        self.log = log
        self.err_cb = None
        self.rx_cb = None
        self.frames = bytearray()

    def on_error(self, cb):
        self.err_cb = cb

    def on_rx(self, cb):
        self.rx_cb = cb

    def reinit(self):
        pass

    def send(self, can_id, data, n):
        lg = self.log
        lg.expect(0x43)
        ok = lg.d[lg.i]
        code = lg.d[lg.i + 1]
        lg.i += 2
        if not ok:
            self.err_cb(code)
            return False
        self.frames += struct.pack("<H", can_id) + bytes(data[:n])
        return True


class Ports:
    pass


data = open(EVENTS, "rb").read()                  # noqa: F821 (set by the caller)
log = Log(data)
p = Ports()
p.gyro_uarts = [Uart(log, 0), Uart(log, 1), Uart(log, 2)]
p.mag_uart = Uart(log, 3)
p.gps_uart = Uart(log, 4)
p.spi = Spi(log)
p.adc_reset = Pin(log)
p.can = Can(log)
p.tick_timer = Timer(log)
unit = Jsd(p, **UNIT_KW)                          # noqa: F821
uarts = p.gyro_uarts + [p.mag_uart, p.gps_uart]
rxbuf = bytearray(512)
d = data
end = len(d)
while log.i < end:
    tag = d[log.i]
    log.i += 1
    log.count += 1
    if tag == 0x56:                                   # V
        t = struct.unpack_from("<q", d, log.i)[0]
        log.i += 8
        unit.service(t)
    elif tag == 0x52:                                 # R
        k, n = struct.unpack_from("<BH", d, log.i)
        log.i += 3
        for j in range(n):
            rxbuf[j] = d[log.i + j]
        log.i += n
        uarts[k].cb(rxbuf, n)
    elif tag == 0x54:                                 # T
        p.tick_timer.cb(p.tick_timer)
    elif tag == 0x44:                                 # D
        axis = d[log.i]
        log.i += 1
        unit.adc.on_drdy(axis)
    else:
        raise Divergence("at byte %d: recorded %s, but the firmware did not ask for it" % (log.i - 1, chr(tag)))
open(OUT, "wb").write(p.can.frames)               # noqa: F821
print(log.count, len(p.can.frames) // 10)
