"""The JSD firmware twin wired to the simulated world (host side).

``JsdRig(scenario, seed)`` builds the world with per-frame gyro delivery, the
``hal`` bindings of ``hil.rigs.ports`` to its devices, and the ``mcu_twin`` JSD on
them.  After every callback into the firmware (a UART burst, a DRDY edge, a
timer tick) the rig runs one pass of the firmware's main loop -- a main loop
that is always idle when an interrupt comes -- except after a gyro burst or a
DRDY edge while the unit reports ``quiet`` (that pass would do nothing); until the unit has
synchronised its 1 kHz tick, an idle pass runs every 1 ms as well (time-outs, retries).  The unit's clock is the
scenario clock (both boot at t = 0), seen as a board's wrapping tick counter (``unit_ticks``; ``tick_offset_us``
sets its value at power-up).  CAN frames go to a ``SimCan``: kept in
``rig.can.sent``, optionally on a python-can bus and in a log (CSV, ASC, BLF, candump .log,
chosen by file suffix: python-can's formats).
"""
import types

import can

from hil.rigs.can_csv import CsvFrameLog
from hil.rigs.ports import SimCan, SimResetPin, SimSpi, SimTimer, SimUart
from hil.world.world import World
from mcu_twin.drivers import dsp3100, hmr2300, neo6
from mcu_twin import compat
from mcu_twin.units.jsd import Jsd


def unit_ticks(clock, offset_us=0):
    """The unit's ``ticks_us()`` on the simulated clock: microseconds from ``offset_us`` at
    scenario time 0, wrapping at ``compat.TICKS_PERIOD`` as a board's do."""
    period = compat.TICKS_PERIOD

    def ticks():
        return (clock.now_ns // 1000 + offset_us) % period
    return ticks


class JsdRig:
    def __init__(self, scenario, seed=1, noise=True, imu_only=False, boot_wait_s=0.5,
                 can_bus=None, can_log=None, can_faults=(), unit_kwargs=None, record_hal=False, tick_offset_us=0,
                 keep_can=True):
        self.world = w = World(scenario, seed, noise=noise, gyro_mode="deliver")
        clock = w.clock
        p = types.SimpleNamespace()
        p.gyro_uarts = [SimUart(clock, None, line, dsp3100.BAUD) for line in w.gyro_lines]
        p.mag_uart = SimUart(clock, w.mag_rx, w.mag_tx, hmr2300.BAUD)
        p.gps_uart = SimUart(clock, w.gps_rx, w.gps_tx, neo6.FACTORY_BAUD)
        p.spi = SimSpi(clock, w.adcs)
        p.adc_reset = SimResetPin(clock, w.adcs)
        p.can = self.can = SimCan(clock, can_bus, can_faults, keep_sent=keep_can or record_hal)
        p.tick_timer = SimTimer(clock)
        self.ports = p
        ticks = unit_ticks(clock, tick_offset_us)
        self.power_up_us = ticks()
        self.unit = Jsd(p, imu_only=imu_only, boot_wait_us=int(boot_wait_s * 1e6), power_up_us=self.power_up_us,
                        **(unit_kwargs or {}))
        unit = self.unit

        def service():
            unit.service(ticks())

        def service_unless_quiet():             # after a gyro burst or DRDY: nothing to serve when quiet
            if not unit.quiet:
                unit.service(ticks())
        bank = unit.adc

        def drdy(i):
            bank.on_drdy(i)
            service_unless_quiet()
        for u in p.gyro_uarts:
            u.after = service_unless_quiet
        for u in (p.mag_uart, p.gps_uart):
            u.after = service
        p.tick_timer.after = service
        for adc in w.adcs:
            adc.drdy_cb = drdy
        # the main loop also runs when nothing interrupts (time-outs, retries: none while quiet),
        # every 1 ms until the 1 kHz tick runs -- from then on the tick's pass is that pass
        clock.every(1_000_000, lambda t: False if unit.synced else service_unless_quiet())
        self.hal = None
        if record_hal:                                  # for the MicroPython replay (hil/replay/jsd.py)
            from hil.replay.hal_log import HalRecorder
            self.hal = HalRecorder()
            self.hal.attach(self)
        self.logger = None
        if can_log:
            self.open_can_log(can_log)

    def open_can_log(self, path):
        """Log every CAN frame the JSD sends (python-can's format for the suffix; stamped with its
        send time: a replay puts it on the bus, ``hil.rigs.can_replay``).  A ``.csv``: python-can's
        CSV, written from the frames (``can_csv``: the same bytes, no message object a frame);
        any other suffix: python-can's writer."""
        if path.lower().endswith(".csv"):
            self.logger = self.can.log = CsvFrameLog(path)
        else:
            self.logger = can.Logger(path)
            self.can.listeners.append(self.logger)

    def run(self, until_s):
        self.world.run(until_s)

    def close(self):
        if self.logger is not None:
            self.logger.stop()
            self.logger = self.can.log = None
