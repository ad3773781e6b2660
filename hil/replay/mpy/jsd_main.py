"""Replays a HAL log into mcu_twin's JSD (runs INSIDE MicroPython): ``run(events, out, unit_kw)``
writes the CAN frames the firmware sent (id<H> + 8 bytes each) to ``out`` and returns
(records, frames)."""
from hil.replay.mpy import hal_format as hf
from hil.replay.mpy.ports import Can, Log, Pin, Ports, Spi, Timer, Uart, run as run_log
from mcu_twin.units.jsd import Jsd


def build(log, unit_kw):
    """The JSD on replay ports of ``log``: (ports, unit, {port number: uart}, {tag: handler})."""
    p = Ports()
    p.gyro_uarts = [Uart(log, 0), Uart(log, 1), Uart(log, 2)]
    p.mag_uart = Uart(log, 3)
    p.gps_uart = Uart(log, 4)
    p.spi = Spi(log)
    p.adc_reset = Pin(log)
    p.can = Can(log)
    p.tick_timer = Timer(log)
    unit = Jsd(p, **unit_kw)
    uarts = p.gyro_uarts + [p.mag_uart, p.gps_uart]

    def drdy(axis, at):                               # D: ADS1282 DRDY edge
        unit.adc.on_drdy(axis)

    return p, unit, {k: u for k, u in enumerate(uarts)}, {hf.D: drdy}


def run(events, out, unit_kw):
    log = Log(open(events, "rb").read())
    p, unit, uarts, extra = build(log, unit_kw)
    run_log(log, unit, p.tick_timer, uarts, extra)
    open(out, "wb").write(p.can.frames.view())
    return log.count, p.can.frames.n // 10
