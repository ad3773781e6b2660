"""The simulated world as its own process, in wall-clock time, for a JSD on a host (issue 18).

The world's UART devices talk over pseudo-terminals (``pty_end.PtyEnd``), one per device as on
the unit's connectors: the three DSP-3100 gyros (device -> unit), the HMR2300 magnetometer and
the NEO-6 receiver (both ways: the unit configures them).  The twin -- or any program -- opens the
slaves by name as serial ports.  The ADS1282 converters are chips on the JSD's board, not a cable
away: the unit's own process runs their digital side (SPI, DRDY, registers, reset) and this
process sends it what their inputs make of the world, the conversions of each chunk
(``World.produce``'s ADC blocks), a chunk before they are due -- the analog side, as a
hardware-in-the-loop rig drives the converters' inputs from its signal generators.

Time: unit time 0 is the ``time.monotonic()`` value ``t0`` both processes are given (one clock
system-wide), ``speed`` times real time.  The world runs its event clock up to ``LEAD_S`` ahead of
that time and keeps what the lines deliver until it is due, so the expensive open-loop half of a
chunk (``World.produce``, ~4 ms per ``CHUNK_S``) never holds a frame back; a command from the unit
enters its line when it arrives (up to ``LEAD_S`` later than on a wire).  A pty carries no bit
timing: a device still sees its bytes garbled when the unit's port is set to another baud rate
(the slave's termios, ``PtyEnd.peer_baud``), as the NEO-6's baud search needs.
"""
import collections
import time

from hil.rigs.pty_end import PtyEnd
from hil.world.clock import NS_PER_S
from hil.world.truth import TruthRecorder
from hil.world.world import World, compact_adc

CHUNK_S = 0.25          # [s] of unit time per produced chunk
LEAD_S = 0.03           # [s] of unit time the event clock may run ahead of the wall clock
BAUD_LOOK_S = 0.05      # [s] of wall time between looks at the ports' baud rates
IDLE_S = 0.0005         # [s] slept when nothing is due
DEVICES = ("gyro0", "gyro1", "gyro2", "mag", "gps")


class WorldFeed:
    def __init__(self, scenario, seed=1, noise=True):
        self.world = w = World(scenario, seed, noise, gyro_mode="deliver")
        self.ends = {name: PtyEnd() for name in DEVICES}
        self.due = {name: collections.deque() for name in DEVICES}      # (delivery [ns], bytes)
        self.baud = {name: 0 for name in DEVICES}                       # the unit's port rates
        lines = dict(zip(DEVICES, w.gyro_lines + [w.mag_tx, w.gps_tx]))
        for name, line in lines.items():
            line.connect(self._keeper(name), baud_of=lambda n=name: self.baud[n])
        self.to_device = {"mag": w.mag_rx, "gps": w.gps_rx}            # unit -> device lines
        self.truth = TruthRecorder(100)
        w.observers.append(self.truth)
        self.chunks = 0

    def _keeper(self, name):
        q = self.due[name]
        return lambda t_ns, data: q.append((t_ns, data))

    def paths(self):
        """The slaves' names, per device: what the unit opens."""
        return {name: end.path for name, end in self.ends.items()}

    def _look_at_bauds(self):
        for name, end in self.ends.items():
            self.baud[name] = end.peer_baud()

    def _from_unit(self):
        """What the unit sent its magnetometer and receiver, onto their lines at its rate."""
        now = self.world.clock.now_ns
        for name, line in self.to_device.items():
            end = self.ends[name]
            data = end.read()
            if data:
                self.baud[name] = end.peer_baud()       # as the unit sent them: it may have just changed it
                if self.baud[name] and self.baud[name] != line.baud:
                    line.set_baud(self.baud[name])
                line.send(now, data)

    def _emit(self, now_ns):
        for name, q in self.due.items():
            if q and q[0][0] <= now_ns:
                out = bytearray()
                while q and q[0][0] <= now_ns:
                    out += q.popleft()[1]
                self.ends[name].write(bytes(out))

    def run(self, duration_s, t0, speed=1.0, adc_sink=None, stop=lambda: False):
        """Run to ``duration_s`` [s] of unit time; ``adc_sink(blocks)`` gets each chunk's ADC
        conversions (``compact_adc``) before the chunk is due.  Returns when done or ``stop()``."""
        w = self.world
        clock = w.clock
        lead = int(LEAD_S * NS_PER_S)
        next_look = 0.0
        for inputs in w.produce(duration_s, CHUNK_S):
            if adc_sink is not None:
                adc_sink(compact_adc(inputs.adc))
            w.load(inputs)
            while True:
                wall = time.monotonic()
                if wall >= next_look:
                    self._look_at_bauds()
                    next_look = wall + BAUD_LOOK_S
                now_ns = int((wall - t0) * speed * NS_PER_S)
                self._from_unit()
                clock.run_until(min(inputs.t_run, now_ns + lead))
                self._emit(now_ns)
                if clock.now_ns >= inputs.t_run:
                    break
                if stop():
                    return
                time.sleep(IDLE_S)
            for ob in w.observers:
                ob(w, w.chunk)
            self.chunks += 1
        while any(self.due.values()) and not stop():        # the last chunk's bytes, when due
            self._emit(int((time.monotonic() - t0) * speed * NS_PER_S))
            time.sleep(IDLE_S)

    def stats(self):
        """Bytes per device line: sent to the unit, lost (nobody read), received from it; the raw
        GPS fixes' errors (the receiver's accuracy, as the demo reports it)."""
        return {"lines": {n: {"sent": e.sent, "lost": e.lost, "received": e.received} for n, e in self.ends.items()},
                "chunks": self.chunks, "gps_fix_errors": self.world.gps_model.log}

    def close(self):
        for e in self.ends.values():
            e.close()


class WorldProcess:
    """A ``WorldFeed`` in a forked process: its ptys' names (``paths``) now, its clock started by
    ``go(t0)``; the ADC blocks arrive on ``conn`` as ``("adc", blocks)``, and at the end
    ``("done", stats)`` after ``truth.mat`` and ``world.json`` are written into ``out_dir``."""

    EXTRA_S = 1.0           # [s] the world runs past the unit's duration (its last frames on their way)

    def __init__(self, scenario, seed, noise, duration_s, speed, out_dir):
        import multiprocessing
        self.feed = WorldFeed(scenario, seed, noise)
        self.paths = self.feed.paths()
        self.args = (scenario, seed, duration_s + self.EXTRA_S, speed, out_dir)
        ctx = multiprocessing.get_context("fork")
        self.conn, child_conn = ctx.Pipe()
        self.halt = ctx.Event()
        self.proc = ctx.Process(target=self._main, args=(child_conn,), daemon=True)
        self.proc.start()
        child_conn.close()
        self.stats = None

    def go(self, t0):
        self.conn.send(("go", t0))

    def _main(self, conn):
        import json
        import os
        scenario, seed, duration_s, speed, out_dir = self.args
        feed = self.feed
        try:
            msg = conn.recv()
            if msg[0] != "go":
                return
            feed.run(duration_s, msg[1], speed, adc_sink=lambda blocks: conn.send(("adc", blocks)),
                     stop=self.halt.is_set)
            stats = feed.stats()
            if out_dir and feed.truth.parts:
                feed.truth.save(os.path.join(out_dir, "truth.mat"), {"scenario": scenario.metadata_json(), "seed": seed})
                with open(os.path.join(out_dir, "world.json"), "w") as f:
                    json.dump(stats, f)
            conn.send(("done", {k: v for k, v in stats.items() if k != "gps_fix_errors"}))
        except (BrokenPipeError, EOFError, KeyboardInterrupt):
            pass
        finally:
            feed.close()

    def finish(self, timeout_s=30.0):
        """Stop the world (if it still runs), wait for its files; returns its stats (None if it
        ended without them)."""
        self.halt.set()
        t_end = time.monotonic() + timeout_s
        while self.stats is None and time.monotonic() < t_end and (self.proc.is_alive() or self.conn.poll()):
            if self.conn.poll(0.1):
                try:
                    msg = self.conn.recv()
                except EOFError:
                    break
                if msg[0] == "done":
                    self.stats = msg[1]
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()
        self.feed.close()
        return self.stats
