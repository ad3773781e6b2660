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


def drdy(lg):                                         # D: ADS1282 DRDY edge
    axis = lg.d[lg.i]
    lg.i += 1
    unit.adc.on_drdy(axis)


run(log, unit, p.tick_timer, {k: u for k, u in enumerate(uarts)}, {0x44: drdy})
open(OUT, "wb").write(p.can.frames)
print(log.count, len(p.can.frames) // 10)
