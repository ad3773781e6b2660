"""The simulated world: truth, sensors and devices on one deterministic clock.

``World(scenario, seed)`` builds the three gyros, three ADCs, the
magnetometer and the GPS receiver with their serial lines.  ``run`` walks the
trajectory in chunks, each in two halves: ``produce`` -- the open-loop,
vectorised half: truth, the gyros' frames and their line timing, the ADCs'
conversions -- and ``consume`` -- the closed-loop half: the clock runs every
scheduled event up to the chunk end (frame deliveries, DRDY edges, SPI
answers, magnetometer and GPS output, commands from the host), and observers
see the chunk.  The halves meet only through the picklable ``ChunkInputs``, so
a forked copy of the world can consume what this one produces
(``hil.rigs.system``, two processes); the bytes are the same either way, and
whatever the chunk length.

Two ways to take the gyro frames: ``gyro_mode="record"`` writes them straight
to recorders (the world alone, fast), ``"deliver"`` sends every frame on its
UART line as a clock event so a firmware receiver gets them at their times.
"""
import numpy as np

from mcu_twin.drivers import dsp3100 as dsp_proto, hmr2300 as hmr_proto, neo6 as neo_proto
from hil.world import sensors
from hil.world.clock import NS_PER_S, SameInstant, SimClock
from hil.world.devices.ads1282 import Ads1282, CONV_NS
from hil.world.devices.dsp3100 import Dsp3100
from hil.world.devices.hmr2300 import Hmr2300
from hil.world.devices.neo6 import Neo6
from hil.world.trajectory import RunningIntegral, TruthChunk
from hil.world.wires import UartLine


LOOKAHEAD_NS = 2_000_000


class World:
    def __init__(self, scenario, seed=1, noise=True, gyro_mode="record"):
        self.scenario, self.seed, self.noise, self.gyro_mode = scenario, int(seed), noise, gyro_mode
        sc = scenario
        self.clock = SimClock()
        self.traj = sc.trajectory(self.seed if noise else None)
        run_s = max(self.traj.duration, sc.default_duration_s)
        self.integ_w, self.integ_f = RunningIntegral("w"), RunningIntegral("f")
        f = sc.faults
        self.gyros = [Dsp3100(i, sc.gyro, seed, noise, f.gyro_checksum_error_rate) for i in range(3)]
        self.gyro_lines = [UartLine(self.clock, dsp_proto.BAUD, dsp_proto.BITS_PER_CHAR, f"gyro{i}") for i in range(3)]
        self.adcs = adc_board(sc, seed, noise, self.clock)
        site = (sc.lat0_deg, sc.lon0_deg, sc.h0_m, sc.gps.start_utc)
        self.mag_model = sensors.MagModel(sc.mag, sensors.rng_for(seed, "mag"), noise, sensors.rng_for(seed, "mag-unit"),
                                          site, sc.thermal, run_s, sc.gps.urban)
        self.mag_tx = UartLine(self.clock, hmr_proto.BAUD, hmr_proto.BITS_PER_CHAR, "mag")
        self.mag_rx = UartLine(self.clock, hmr_proto.BAUD, hmr_proto.BITS_PER_CHAR, "mcu->mag")
        self.mag = Hmr2300(self.clock, self.mag_tx, self._mag_counts)
        self.mag_rx.connect(self.mag.receive)
        self.gps_model = sensors.GpsFixModel(sc.gps, sensors.rng_for(seed, "gps"), noise,
                                             sensors.rng_for(seed, "gps-unit"), run_s)
        self.gps_tx = UartLine(self.clock, sc.gps.remembered_baud, neo_proto.BITS_PER_CHAR, "gps")
        self.gps_rx = UartLine(self.clock, neo_proto.FACTORY_BAUD, neo_proto.BITS_PER_CHAR, "mcu->gps")
        realistic = noise and (sc.gps.urban or sc.gps.sats_variation or sc.gps.latency_jitter_s)
        self.gps = Neo6(self.clock, self.gps_tx, self._gps_fix, sc.gps, sensors.rng_for(seed, "gps-faults"),
                        self.gps_model.quality if realistic else None,
                        sensors.rng_for(seed, "gps-latency") if realistic else None, self.gps_model.latency_s)
        self.gps_rx.connect(self.gps.receive, baud_of=self.gps.rx_baud)
        self.chunk = None
        self._nodes = None         # (first node time [s], node spacing [s], last index) of self.chunk
        self._cursor = None
        self.gyro_recorders = None
        self.adc_recorders = None
        self.observers = []

    # -------------------------------------------------------------- truth access
    def _node(self, t_s):
        t0, dt, last = self._nodes
        return min(max(int(round((t_s - t0) / dt)), 0), last)

    def _mag_counts(self, t_s):
        return self.mag_model.counts(t_s, self.chunk.c_nb[self._node(t_s)])

    def _gps_fix(self, t_s):
        c, i = self.chunk, self._node(t_s)
        return self.gps_model.fix(t_s, c.lat[i], c.lon[i], c.h[i], c.vel_n[i], c.c_nb[i],
                                  None if c.w_ib_b is None else c.w_ib_b[i])

    # -------------------------------------------------------------- running
    def run(self, until_s, chunk_s=10.0):
        """Simulate up to ``until_s`` [s] of scenario time, continuing from where the last
        call stopped; observers get ``observer(world, chunk)`` after each chunk."""
        for inputs in self.produce(until_s, chunk_s):
            self.consume(inputs)

    def produce(self, until_s, chunk_s=10.0):
        """The open-loop half of ``run``: per chunk, the truth and the vectorised device output
        (gyro frames with their line timing, ADC conversions) as a ``ChunkInputs``.

        Nothing here depends on the clock's events, so another process can produce while this
        one (or another copy of the world forked from it) consumes (``hil.rigs.system``)."""
        if self._cursor is None:
            self._cursor = self.traj.cursor()
        cur = self._cursor
        k_end = int(round(until_s / cur.dt))
        steps = int(round(chunk_s / cur.dt))
        while cur.k < k_end:
            chunk = cur.advance_to(min(k_end, cur.k + steps))
            self.integ_w.extend(chunk)
            self.integ_f.extend(chunk)
            t_end = chunk.t[-1]
            gyro = []
            for g, line in zip(self.gyros, self.gyro_lines):
                t_ns, frames, _ = g.frames(self.integ_w, t_end)
                blob = frames.tobytes()
                plan = line.plan_series(t_ns, dsp_proto.FRAME_LEN) if self.gyro_mode == "deliver" else None
                gyro.append((t_ns, blob, plan))
            adc = [a.signal(self.integ_f, t_end) for a in self.adcs]
            # events in the chunk's last LOOKAHEAD_NS wait for the next chunk, so a device that
            # looks a little ahead (an ADC latching its next conversion) always finds truth prepared;
            # at the end of a run() they run, and a later run() continues after them
            t_run = int(round(t_end * NS_PER_S)) - (0 if cur.k >= k_end else LOOKAHEAD_NS)
            inputs = ChunkInputs(chunk, gyro, adc, t_run)
            inputs.gps_lever = self.gps_model.has_lever
            yield inputs

    def consume(self, inputs):
        """The event half of ``run``: hand a chunk's device output to the lines and ADCs, run the
        clock through the chunk, call the observers."""
        self.load(inputs)
        self.clock.run_until(inputs.t_run)
        for ob in self.observers:
            ob(self, self.chunk)

    def load(self, inputs):
        """A chunk's device output onto the lines and into the ADCs, its truth for the devices that
        sample it -- ``consume`` without running the clock (``hil.rigs.world_feed`` runs it paced)."""
        chunk = self.chunk = inputs.chunk
        self._nodes = (float(chunk.t[0]), float(chunk.dt), len(chunk.t) - 1)
        for i, (t_ns, blob, plan) in enumerate(inputs.gyro):
            if plan is not None:
                self.gyro_lines[i].queue_series(plan, blob, dsp_proto.FRAME_LEN)
            elif self.gyro_recorders:
                self.gyro_recorders[i].write_many(t_ns, blob, np.full(len(t_ns), dsp_proto.FRAME_LEN),
                                                  np.full(len(t_ns), dsp_proto.BAUD))
        for a, block in zip(self.adcs, inputs.adc):
            a.absorb(block)
        if self.adc_recorders:
            self._record_adc(chunk)

    def _record_adc(self, chunk):
        """World alone: every 8th conversion of channel 1 (1 kHz) and one channel-2 conversion a second."""
        t0, t1 = int(round(chunk.t[0] * NS_PER_S)), int(round(chunk.t[-1] * NS_PER_S))
        for adc, rec in zip(self.adcs, self.adc_recorders):
            n_lo = (t0 - adc.phase_ns) // CONV_NS + 1
            n_hi = (t1 - adc.phase_ns) // CONV_NS
            n = np.arange(n_lo, n_hi + 1)
            t_c = adc.phase_ns + n * CONV_NS
            alive = True if adc.answers_until_ns is None else t_c < adc.answers_until_ns
            n1 = n[(n % 8 == 0) & alive]
            n2 = n[((t_c % NS_PER_S) < CONV_NS) & alive]
            ns = np.concatenate([n1, n2])
            ch = np.concatenate([np.ones(len(n1), np.int64), np.full(len(n2), 2)])
            order = np.lexsort((ch, ns))
            ns, ch = ns[order], ch[order]
            if not len(ns):
                continue
            words = (adc.codes(ns, ch) & 0xFFFFFFFF).astype(">u4").tobytes()
            rec.write_many(adc.phase_ns + ns * CONV_NS, words, np.full(len(ns), 4), ch)


def adc_board(scenario, seed, noise, clock):
    """The three ADS1282s of a unit (its accelerometer triad's errors drawn from ``seed``), on one
    conversion clock: simultaneous DRDY edges.  A host twin of the JSD builds the same board on its
    own clock and absorbs the conversions the world process computes (``hil.rigs.jsd_twin``)."""
    f = scenario.faults
    adcs = [Ads1282(i, scenario.accel, scenario.thermal, seed, noise, dead=(f.dead_adc == i),
                    stops_at_s=f.adc_stops_at_s if f.adc_stops_axis == i else None, clock=clock)
            for i in range(3)]
    drdy = SameInstant(clock)
    for adc in adcs:
        adc.events = drdy
    return adcs


class ChunkInputs:
    """What ``World.produce`` hands to ``World.consume`` for one chunk (picklable): the truth
    ``chunk``, per gyro ``(t_ns, frame bytes, line plan or None)``, per ADC its conversion block,
    and ``t_run`` [ns], the time up to which the clock runs."""

    def __init__(self, chunk, gyro, adc, t_run):
        self.chunk, self.gyro, self.adc, self.t_run = chunk, gyro, adc, t_run
        self.gps_lever = False          # the GPS model needs the body rate (an antenna lever arm)

    def for_events(self):
        """The same inputs with only what ``consume`` reads, for another process: the truth the
        magnetometer and GPS models sample, the ADC codes as int32 (their range), without the raw
        readings (a diagnostic: ``Ads1282.raw_g`` then stays empty).  ~0.8 MB per 2 s chunk
        instead of 1.8, so that one fits whole in the pipe (``hil.rigs.system``)."""
        c = self.chunk
        truth = TruthChunk(c.k0, c.dt, c.t, c.lat, c.lon, c.h, c.vel_n, None, None, None, c.c_nb,
                           c.w_ib_b if self.gps_lever else None, None, None, None)
        return ChunkInputs(truth, self.gyro, compact_adc(self.adc), self.t_run)


def compact_adc(blocks):
    """ADC conversion blocks (``Ads1282.signal``'s) as another process needs them: the codes as
    int32 (their range), without the raw readings."""
    return [None if b is None else (b[0], b[1].astype(np.int32), b[2].astype(np.int32), None) for b in blocks]
