"""The navigation unit as its own process on real ports (issue 18: ``tgins twin jn``).

The same ``mcu_twin.units.jn.Jn`` as everywhere, its ports bound to the host's
(``hil.rigs.host_ports``): CAN from any python-can bus (a real JSD's, or a recorded stream played
onto a bus: ``hil.rigs.can_replay.play``), its RS-232 and USB VCP ports on pyserial ports (a USB
serial adapter, a pty for ``tgins record`` on the same machine), its 100 Hz SysTick and its tick
counter from the host clock (``speed`` times real time for a stream played faster).  The main loop
polls the ports and runs the firmware's main loop each pass, sleeping ``IDLE_S`` when nothing came;
a pass takes at most one JSD cycle off the bus (up to its time frame 0x14F), as the real unit's
main loop serves each cycle before the next one arrives 10 ms later; SysTicks that fell due
while the host was busy run one per cycle taken off the bus, in order.  The host must keep up: at
``speed`` x the JSD's 1300 frames a second and the filter's 100 Hz are ``speed`` times as many
(a 2-core machine keeps up at 2x with the player and a ground station beside it, not at 5x).
"""
import time

from hil.rigs.host_ports import BusCan, HostClock, HostTimer, SerialUart
from mcu_twin.link import can_frames as cf

IDLE_S = 0.0005            # [s] of wall time slept when a pass found nothing to do


class Ports:
    pass


class JnTwin:
    def __init__(self, bus, vcp, uart=None, unit_config=None, speed=1.0, jn_kwargs=None, vcp_taps=()):
        """``bus``: a python-can bus; ``vcp``, ``uart``: pyserial ports (``uart`` None: its bytes are
        dropped); ``unit_config``: ``mcu_twin.config.UnitConfig``; ``vcp_taps``: callables that get
        every byte the unit writes to its VCP (a recorder, a MAVLink publisher's decoder)."""
        from mcu_twin.units.jn import Jn
        self.clock = HostClock(speed)
        p = Ports()
        p.can = BusCan(bus)
        p.vcp = SerialUart(vcp, vcp_taps)
        p.uart = SerialUart(uart) if uart is not None else _Sink()
        p.systick = HostTimer()
        self.ports = p
        kw = {"layout": "extended"}
        kw.update(jn_kwargs or {})
        self.unit = Jn(p, unit_config, power_up_us=self.clock.ticks_us(), **kw)
        self.passes = 0

    def run(self, duration_s=None, stop=lambda: False):
        """Run until ``duration_s`` of unit time [s] (None: until ``stop()``) or ``stop()``."""
        p, unit, clock = self.ports, self.unit, self.clock
        unit.start()
        late = [0]

        def at_tick(due_us, cb):
            # a host that fell behind runs its late SysTicks in a row: each after the JSD cycle
            # that had come by then (the pass's own cycle for the first), as the chip, whose ticks
            # and the JSD's cycles keep step, would have -- not all after one cycle
            if late[0]:
                p.can.poll(until_id=cf.ID_TIME)
            late[0] += 1
            cb(p.systick)
            unit.service(due_us)
        while not stop() and (duration_s is None or clock.seconds() < duration_s):
            got = p.can.poll(until_id=cf.ID_TIME)          # one JSD cycle a pass at most
            p.vcp.poll()
            p.uart.poll()
            now = clock.ticks_us()
            late[0] = 0
            p.systick.poll(now, at_tick)
            unit.service(now)
            self.passes += 1
            if not got:
                time.sleep(IDLE_S)

    def drain(self, timeout_s=5.0):
        """The bytes still in the ports' transmit FIFOs out (at the end of a run; a host that fell
        behind may have seconds of them: what is left after ``timeout_s`` [s] counts as lost)."""
        for port in (self.ports.vcp, self.ports.uart):
            if hasattr(port, "drain"):
                port.drain(timeout_s)

    def counters(self):
        f = self.unit.filter
        return {"can_frames": self.ports.can.rx_frames, "vcp_bytes": self.ports.vcp.tx_bytes,
                "vcp_lost": getattr(self.ports.vcp, "tx_lost", 0),
                "host_bytes": self.ports.vcp.rx_bytes + self.ports.uart.rx_bytes, "passes": self.passes,
                "gps_updates": getattr(f, "gps_updates", 0), "state": self.unit.state}


class _Sink:
    """A port nobody listens to (the RS-232 without ``--uart``)."""

    rx_bytes = tx_bytes = 0

    def write(self, buf):
        self.tx_bytes += len(buf)

    def on_rx(self, cb):
        pass

    def set_baud(self, baud):
        pass

    def poll(self):
        pass
