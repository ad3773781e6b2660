# ruff: noqa: F821 -- runs after hil/mpy_replay_ports.py, which defines Log, the ports and struct
# Runs INSIDE MicroPython after hil/mpy_replay_ports.py: replays a hal_log into mcu_twin's JSD.
# Globals set by the caller: EVENTS (path of the log), OUT (path for the CAN frames), UNIT_KW.
from mcu_twin.units.jsd import Jsd

data = open(EVENTS, "rb").read()
log = Log(data)
p = Ports()
p.gyro_uarts = [Uart(log, 0), Uart(log, 1), Uart(log, 2)]
p.mag_uart = Uart(log, 3)
p.gps_uart = Uart(log, 4)
p.spi = Spi(log)
p.adc_reset = Pin(log)
p.can = Can(log)
p.tick_timer = Timer(log)
unit = Jsd(p, **UNIT_KW)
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
open(OUT, "wb").write(p.can.frames)
print(log.count, len(p.can.frames) // 10)
