"""The whole system in simulation: world -> JSD twin -> CAN -> JN twin -> serial bytes -> host decoder.

Both units boot at scenario time 0.  The JSD side (world + JSD) and the JN
side (JN + host) run on two deterministic clocks joined by the CAN bus: the
JN never sends on CAN, so after each world chunk the frames the JSD sent
(with their delivery times on the 1 Mbit/s bus) are queued on the JN's clock,
which then runs up to the world's time.  ``parallel=True`` runs the JSD side
in a forked process that streams each chunk's frames and truth to this one
(two CPU cores: the two units at once); the bytes are identical either way.

The JN's two serial ports are lines: the RS-232 UART at 115200 baud (thesis
layout) and the USB VCP (modelled at 12 Mbit/s, ``jn_kwargs["layout"]``).  The
host listens on ``host_port`` ("vcp" by default, "uart"): every byte is
written to ``capture`` as it arrives (``capture.bin``) and fed to a
``serial_frames.Decoder``, which configures its layout from that port's info
message.  ``nav_samples`` holds, once a second, the JN filter's own state and
covariance for consistency (NEES).  World observers (``rig.world.observers``)
are called with each chunk once the JN has caught up with it; in parallel mode
they run in this process and get the chunk (the ``world`` they are handed is
this process's idle copy), and ``rig.jsd`` is not the live JSD side:
``rig.jsd_stats`` has its counters after ``close``.
"""
import multiprocessing
import traceback
import types

import numpy as np

from hil.clock import SimClock
from hil.jsd_rig import JsdRig
from hil.ports import SimCan, SimTimer, SimUart
from hil.wires import UartLine
from mcu_twin.link import serial_frames as sf
from mcu_twin.nav.ekf import N
from mcu_twin.units.jn import Jn

BAUD = 115200
VCP_BAUD = 12_000_000


class SystemRig:
    def __init__(self, scenario, seed=1, noise=True, capture=None, jn_kwargs=None, jsd_kwargs=None, host_port="vcp",
                 record_hal=False, parallel=False):
        if parallel and (record_hal or (jsd_kwargs or {}).get("can_log") or (jsd_kwargs or {}).get("can_bus")):
            raise ValueError("the MicroPython replay and CAN logs/buses need the JSD side in this process "
                             "(parallel=False)")
        self.jsd = JsdRig(scenario, seed, noise=noise, **(jsd_kwargs or {}))
        self.jsd.unit_kwargs = (jsd_kwargs or {}).get("unit_kwargs")
        self.world = w = self.jsd.world
        self.clock = clock = SimClock()             # the JN side's clock
        self.parallel = parallel
        self._child = None
        self.jsd_stats = None
        p = types.SimpleNamespace()
        p.can = SimCan(clock)
        self.jsd.can.remote = self._can_frames = []
        w.observers.append(self._catch_up)
        self.uart_line = UartLine(clock, BAUD, 10, "jn-uart")
        self.vcp_line = UartLine(clock, VCP_BAUD, 10, "jn-vcp")
        self.host_to_jn = UartLine(clock, BAUD, 10, "host->jn")
        p.uart = SimUart(clock, self.uart_line, self.host_to_jn, BAUD)
        self.host_to_vcp = UartLine(clock, VCP_BAUD, 10, "host->vcp")
        p.vcp = SimUart(clock, self.vcp_line, self.host_to_vcp, VCP_BAUD)
        p.systick = SimTimer(clock)
        kw = dict(declination_deg=scenario.mag.declination_deg)
        kw.update(jn_kwargs or {})
        self.jn = Jn(p, **kw)
        self.ports = p
        for port in (p.can, p.uart, p.vcp, p.systick):
            port.after = self._service
        self.capture = open(capture, "wb") if capture else None
        self.layout = None
        self.records = []          # decoded data messages (tuples), in order
        self.texts = []            # (t_ns, fields) of text messages
        self.decoder = sf.Decoder(on_text=self._on_text, on_data=self._on_data)
        self.host_port = host_port
        (self.vcp_line if host_port == "vcp" else self.uart_line).connect(self._host_rx)
        self.nav_samples = []
        clock.every(1_000_000_000, self._sample_nav, first_ns=1_000_000_000)
        self.vcp_bytes = bytearray()
        self.vcp_line.connect(lambda t, d: self.vcp_bytes.extend(d))
        self.jn_hal = None
        if record_hal:                       # both units' port traffic, for the MicroPython replay
            from hil.hal_log import HalRecorder
            self.jsd.hal = HalRecorder()
            self.jsd.hal.attach(self.jsd)
            self.jn_hal = HalRecorder()
            self.jn_hal.attach_jn(self)
        self.jn.start()

    def _service(self):
        self.jn.service(self.clock.now_ns // 1000)

    def _host_rx(self, t_ns, data):
        if self.capture is not None:
            self.capture.write(data)
        self.decoder.feed(data)

    def _on_text(self, fields):
        self.texts.append((self.clock.now_ns, [f.decode(errors="replace") for f in fields]))
        if fields and fields[0] == b"002":
            self.layout = sf.Layout.from_info(fields)

    def _on_data(self, buf, x):
        if self.layout is not None:
            self.records.append(self.layout.unpack(buf[:x]))

    def _sample_nav(self, t_ns):
        e = self.jn.ekf
        if e.running and self.jn.cf is None:
            P = np.frombuffer(e.P, dtype=np.float32).reshape(N, N).astype(float)
            self.nav_samples.append((e.t, e.lat, e.lon, e.h, list(e.v), list(e.q), P[:9, :9].copy()))

    def request(self, msg_id):
        """The host sends a request (e.g. 001 GET info) on the port it listens to."""
        line = self.host_to_vcp if self.host_port == "vcp" else self.host_to_jn
        line.send(self.clock.now_ns, sf.text_message(msg_id, "GET info about UNIT!" if msg_id == 1 else "GET status"))

    # ------------------------------------------------------------------ running
    def _catch_up(self, world, chunk):
        """After a world chunk: the JSD's frames onto the JN clock, the JN side up to the world's time."""
        self._advance(world.clock.now_ns, self._can_frames)
        self._can_frames.clear()

    def _advance(self, t_ns, frames):
        at, deliver = self.clock.at, self.ports.can.deliver
        for t, can_id, payload in frames:
            at(t, deliver, can_id, payload)
        self.clock.run_until(t_ns)

    def run(self, until_s):
        """Simulate up to ``until_s`` [s], continuing from where the last call stopped."""
        if not self.parallel:
            self.jsd.run(until_s)
            return
        if self._child is None:
            self._start_child()
        conn = self._conn
        conn.send(("run", until_s))
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                msg = ("error", "the process ended without a word")
            if msg[0] == "chunk":
                _, t_ns, frames, chunk = msg
                self._advance(t_ns, frames)
                for ob in self.world.observers:
                    if ob != self._catch_up:
                        ob(self.world, chunk)
            elif msg[0] == "ran":
                return
            else:
                self.close()
                raise RuntimeError("JSD side failed:\n" + msg[1])

    def _start_child(self):
        ctx = multiprocessing.get_context("fork")
        self._conn, child_conn = ctx.Pipe()
        self._child = ctx.Process(target=self._jsd_side, args=(child_conn,), daemon=True)
        self._child.start()
        child_conn.close()

    def _jsd_side(self, conn):
        """The forked process: world + JSD, each chunk's CAN frames and truth sent to the JN side."""
        frames = self._can_frames

        def send_chunk(world, chunk):
            conn.send(("chunk", world.clock.now_ns, list(frames), chunk))
            frames.clear()
        self.world.observers[:] = [send_chunk]
        try:
            while True:
                cmd = conn.recv()
                if cmd[0] == "run":
                    self.jsd.run(cmd[1])
                    conn.send(("ran",))
                else:
                    self.jsd.close()
                    conn.send(("stats", self._jsd_counters()))
                    return
        except Exception:
            conn.send(("error", traceback.format_exc()))

    def _jsd_counters(self):
        u, w = self.jsd.unit, self.world
        return {"can_frames": len(self.jsd.can.sent), "cycles": u.cycles, "ticks": u.ticks,
                "clock_events": w.clock.events_run}

    def close(self):
        if self._child is not None:
            try:
                self._conn.send(("stop",))
                msg = self._conn.recv()
                self.jsd_stats = msg[1] if msg[0] == "stats" else None
            except (EOFError, OSError):
                pass
            self._child.join(10)
            self._child = None
        else:
            self.jsd.close()
            self.jsd_stats = self._jsd_counters()
        if self.capture is not None:
            self.capture.close()
            self.capture = None
