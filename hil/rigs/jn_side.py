"""The navigation unit's side of a rig: the JN twin on its own simulated clock and ports.

Both the whole-system rig (``system.SystemRig``: world -> JSD -> CAN -> here) and the CAN replay
(``can_replay.CanReplayRig``: a recorded JSD CAN stream -> here) build the JN the same way, so a
replay of the frames the JN got, at the times it got them, gives the same bytes out.

The JN's world ends at its two serial ports, lines of their own: the RS-232 UART at 115200 baud
(thesis layout) and the USB VCP (modelled at 12 Mbit/s, ``jn_kwargs["layout"]``).  What is after
them -- capturing, decoding, scoring -- is host code (``tools.recorder``), attached with
``connect(port, callback)``; the host talks to the unit with ``send(port, data)``.  ``probe``
samples the filter's own state and covariance once a second (a view inside the twin only a
simulation has, for NEES: ``probe.arrays()``); ``unit_counters()`` the unit's counters.
``frames_to_jn(frames)`` queues CAN frames ``(delivery time [ns], id, bytes)`` on the JN's clock.
"""
import types

from hil.rigs.jsd import unit_ticks
from hil.rigs.ports import SimCan, SimTimer, SimUart
from hil.rigs.probe import FilterProbe
from hil.world.clock import SimClock
from hil.world.wires import UartLine
from mcu_twin.boards.pins import JN_HOST_BAUD as BAUD
from mcu_twin.units.jn import Jn

VCP_BAUD = 12_000_000


class JnSide:
    def __init__(self, unit_config, jn_kwargs=None, tick_offset_us=0):
        """``unit_config``: the navigation unit's configuration (``mcu_twin.config.UnitConfig``) --
        the JN gets that and its ports, nothing else."""
        self.clock = clock = SimClock()             # the JN side's clock
        p = types.SimpleNamespace()
        p.can = SimCan(clock)
        self.uart_line = UartLine(clock, BAUD, 10, "jn-uart")
        self.vcp_line = UartLine(clock, VCP_BAUD, 10, "jn-vcp")
        self.host_to_jn = UartLine(clock, BAUD, 10, "host->jn")
        p.uart = SimUart(clock, self.uart_line, self.host_to_jn, BAUD)
        self.host_to_vcp = UartLine(clock, VCP_BAUD, 10, "host->vcp")
        p.vcp = SimUart(clock, self.vcp_line, self.host_to_vcp, VCP_BAUD)
        p.systick = SimTimer(clock)
        self.ticks = unit_ticks(clock, tick_offset_us)
        self.power_up_us = self.ticks()
        self.unit_config = unit_config
        kw = dict(power_up_us=self.power_up_us)
        kw.update(jn_kwargs or {})
        self.jn = Jn(p, self.unit_config, **kw)
        self.ports = p
        for port in (p.can, p.uart, p.vcp, p.systick):
            port.after = self._service
        self.probe = FilterProbe(clock, self.jn)

    def _service(self):
        self.jn.service(self.ticks())

    def connect(self, port, callback):
        """``callback(t_ns, data)`` gets the bursts the JN sends on ``port`` ("vcp" or "uart")."""
        (self.vcp_line if port == "vcp" else self.uart_line).connect(callback)

    def send(self, port, data):
        """The host sends ``data`` to the JN on ``port`` ("vcp" or "uart") now."""
        (self.host_to_vcp if port == "vcp" else self.host_to_jn).send(self.clock.now_ns, data)

    def frames_to_jn(self, frames):
        """CAN frames ``(delivery time [ns], id, bytes)`` onto the JN's clock."""
        at, deliver = self.clock.at, self.ports.can.deliver
        for t, can_id, payload in frames:
            at(t, deliver, can_id, payload)

    def _advance(self, t_ns, frames):
        self.frames_to_jn(frames)
        self.clock.run_until(t_ns)

    def unit_counters(self):
        """The JN's counters: its filter's updates, the messages it sent, the CAN frames it took."""
        f, jn = self.jn.filter, self.jn
        return {"gps_updates": f.gps_updates, "heading_updates": f.heading_updates,
                "speed_updates": f.speed_updates, "zupt_updates": f.zupt_updates, "nhc_updates": f.nhc_updates,
                "rejected_updates": f.rejected,
                "rejected_by_source": dict(zip(("gps", "velocity", "mag", "zupt", "nhc"), f.rejected_by)),
                "messages_sent": jn.host.messages_sent, "can_frames_rx": jn.data.frames_rx}
