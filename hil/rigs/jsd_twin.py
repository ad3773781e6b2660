"""The measurement unit as its own process on real ports (issue 18: ``tgins twin jsd --world``).

The same ``mcu_twin.units.jsd.Jsd`` as everywhere, its ports bound to the host's: the gyro,
magnetometer and GPS UARTs on pyserial ports (the world process's ptys,
``hil.rigs.world_feed``, or real devices on USB serial adapters), CAN on any python-can bus, its
1 kHz TIM3 from the host clock.  The three ADS1282s are on the unit's board: their digital side
(``hil.world.devices.ads1282``: SPI, DRDY, registers, reset) runs here on an event clock held at
the host clock, and absorbs the conversions the world process sends for each chunk
(``adc_feed``: a ``multiprocessing`` connection, ``("adc", blocks)`` messages) -- what the converters' analog inputs make of
the world.  The board is this unit's (``world.adc_board``: the scenario and seed that drew the
world's accelerometers); the firmware sees only its ports.

The loop polls the ports, runs each 1 kHz tick due at its own instant (the converters' clock
first at that instant -- their DRDY edges call the firmware -- then the tick's main-loop pass),
the converters' clock to now and one pass of the main loop; it sleeps ``IDLE_S`` when nothing
came.  A host that falls behind runs the late ticks in a row, each still seeing the converters as
they were at its instant and the gyros' frames handed on one per tick in the order they came
(``FrameUart``), so a stall of the host does not make the unit's samples stale.
"""
import time
import types

from hil.rigs.host_ports import BusCan, FrameUart, HostClock, HostTimer, SerialUart
from hil.rigs.ports import SimResetPin, SimSpi
from hil.world.clock import NS_PER_S, SimClock
from hil.world.world import adc_board
from mcu_twin.compat import ticks_diff
from mcu_twin.drivers import dsp3100, hmr2300, neo6

IDLE_S = 0.0002            # [s] of wall time slept when a pass found nothing to do
GYRO_BURST = 200 * dsp3100.FRAME_LEN     # the most one poll hands over: whole frames
KEEP_CONVERSIONS = 16000                 # 2 s at 8 kSPS: eight of the world's 0.25 s chunks


class JsdTwin:
    def __init__(self, bus, sensor_ports, scenario, seed=1, noise=True, adc_feed=None, speed=1.0, t0=None,
                 unit_kwargs=None, boot_wait_s=0.5):
        """``sensor_ports``: pyserial ports by name (``world_feed.DEVICES``); ``adc_feed``: a
        connection the world process sends each chunk's ADC blocks on."""
        from mcu_twin.units.jsd import Jsd
        self.clock = HostClock(speed, t0)
        self.adc_clock = SimClock()
        self.adcs = adc_board(scenario, seed, noise, self.adc_clock)
        for adc in self.adcs:       # the world sends a chunk's conversions ahead: the last chunk's stay readable
            adc.keep = KEEP_CONVERSIONS
        self.adc_feed = adc_feed
        p = types.SimpleNamespace()
        p.gyro_uarts = [FrameUart(sensor_ports["gyro%d" % i], dsp3100.FRAME_LEN, burst=GYRO_BURST) for i in range(3)]
        p.mag_uart = SerialUart(sensor_ports["mag"])
        p.gps_uart = SerialUart(sensor_ports["gps"])
        # the UARTs as the board brings them up (SPEC 3): the firmware changes only the receiver's
        for u, baud in zip(p.gyro_uarts + [p.mag_uart, p.gps_uart], [dsp3100.BAUD] * 3 + [hmr2300.BAUD, neo6.FACTORY_BAUD]):
            u.set_baud(baud)
        p.spi = SimSpi(self.adc_clock, self.adcs)
        p.adc_reset = SimResetPin(self.adc_clock, self.adcs)
        p.can = BusCan(bus)
        p.tick_timer = HostTimer()
        self.ports = p
        self.uarts = p.gyro_uarts + [p.mag_uart, p.gps_uart]
        # powered up at unit time 0 (``t0`` may be a moment ahead: the world starts then too)
        self.unit = unit = Jsd(p, boot_wait_us=int(boot_wait_s * 1e6),
                               power_up_us=self.clock.ticks_us() if self.clock.seconds() > 0 else 0,
                               **(unit_kwargs or {}))
        bank = unit.adc
        for adc in self.adcs:
            adc.drdy_cb = bank.on_drdy
        self.passes = 0
        self.chunks_in = 0
        self.feed_end = None

    def _adc_in(self):
        feed = self.adc_feed
        while feed is not None and feed.poll():
            try:
                kind, blocks = feed.recv()
            except EOFError:                # the world is gone: the converters hold their last codes
                self.adc_feed = None
                return
            if kind != "adc":               # the world's end: its word stays for whoever started it
                self.feed_end = blocks
                self.adc_feed = None
                return
            for adc, block in zip(self.adcs, blocks):
                adc.absorb(block)
            self.chunks_in += 1

    def run(self, duration_s=None, stop=lambda: False):
        """Run until ``duration_s`` of unit time [s] (None: until ``stop()``) or ``stop()``."""
        p, unit, clock, adc_clock = self.ports, self.unit, self.clock, self.adc_clock
        uarts = self.uarts
        gyros = p.gyro_uarts
        while clock.seconds() < 0 and not stop():          # until power-up
            time.sleep(min(0.01, -clock.seconds() / clock.speed))
        for u in uarts:                 # what came before the unit was on is not its to read
            u.port.reset_input_buffer()
        while not stop():
            t = clock.seconds()
            if duration_s is not None and t >= duration_s:
                break
            self._adc_in()
            got = 0
            for u in uarts:
                n = u.rx_bytes
                u.poll()
                got += u.rx_bytes - n
            now_ns = int(t * NS_PER_S)
            now = clock.ticks_us(t)             # the same instant (two readings would disagree under load)

            def at_tick(due_us, cb):
                # a late tick runs at its own instant: the converters' clock there, then its main-loop
                # pass -- as on the chip, where ticks are 1 ms apart (several ticks read at one
                # instant would read the converters before their mux has settled)
                due_ns = now_ns - ticks_diff(now, due_us) * 1000
                adc_clock.run_until(due_ns)
                for g in gyros:                 # the frame each gyro had sent by then
                    g.deliver(1)
                cb(p.tick_timer)
                unit.service(due_us)
            p.tick_timer.poll(now, at_tick)
            for g in gyros:
                g.deliver()
            adc_clock.run_until(now_ns)
            unit.service(now)
            self.passes += 1
            if not got:
                time.sleep(IDLE_S)

    def counters(self):
        u = self.unit
        return {"can_frames": self.ports.can.tx_frames, "can_errors": self.ports.can.errors, "ticks": u.ticks,
                "cycles": u.tx.cycles, "gyro_good": [g.good for g in u.gyro],
                "gyro_bad": [g.bad_length + g.bad_checksum for g in u.gyro], "passes": self.passes,
                "adc_chunks": self.chunks_in, "sensor_bytes": sum(x.rx_bytes for x in self.uarts)}
