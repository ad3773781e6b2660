"""The world's inertial sensors read at their outputs, without the MCUs: long static records for
Allan variance (``tgins simulate --sensors HZ``; issue 16's 18 h record).

The world's open-loop half runs as in every run (``World.produce``: the truth, the DSP-3100
frames with their own clocks, the ADS1282 conversions); no clock events (magnetometer, GPS,
bring-up) and no MCU.  The gyro frames are decoded by the driver's rules -- the checksum and the
valid bit drop a frame, the 24-bit count times ``LSB_DPS`` -- vectorised; the accelerometers'
channel-1 conversions are taken every 1 ms (every 8th, the conversion the JSD's RDATA reads) and
scaled by the datasheet's V/g; their channel-2 (temperature) voltage at the same instants, for
the temperature fit (``tgins calibrate temperature sensors.npz``).  Both are averaged into bins of 1/HZ s on the world's time.
Raw sensor axes, no SEM and no temperature correction: what the thesis analysed (its Allan
figures are of the sensors).  A bin mean is the Allan cluster of its length, so the deviation at
tau >= 1/HZ is the 1 kHz data's.
"""
import numpy as np

from hil.world.devices.ads1282 import CONV_NS, GROUP
from hil.world.clock import NS_PER_S
from hil.world.world import World
from mcu_twin.drivers import ads1282, dsp3100

INERTIAL = ("gyro_x[deg/s]", "gyro_y[deg/s]", "gyro_z[deg/s]", "acc_x[g]", "acc_y[g]", "acc_z[g]")
TEMPERATURE = ("temp_x[V]", "temp_y[V]", "temp_z[V]")     # the ADCs' channel 2 (tau, SPEC 4.1)
CHANNELS = INERTIAL + TEMPERATURE


def decode_frames(blob):
    """(valid mask, rate [deg/s]) of DSP-3100 frames ``blob`` (n x 5 bytes): ``dsp3100.GyroParser``'s
    rules for each frame, on arrays."""
    f = np.frombuffer(blob, np.uint8).reshape(-1, dsp3100.FRAME_LEN).astype(np.int64)
    b0, b1, b2, st, ck = f[:, 0], f[:, 1], f[:, 2], f[:, 3], f[:, 4]
    ok = (dsp3100.checksum(b0, b1, b2, st) == ck) & ((st & dsp3100.STATUS_VALID) != 0)
    v = (b0 << 16) | (b1 << 8) | b2
    v = v - ((v & 0x800000) << 1)                       # decode_count's two's complement
    return ok, v * dsp3100.LSB_DPS


class SensorTap:
    """Bin sums of the six channels over ``duration_s`` at ``rate_hz``."""

    def __init__(self, world, duration_s, rate_hz):
        self.world, self.rate = world, float(rate_hz)
        self.bin_ns = int(round(NS_PER_S / self.rate))
        self.n = int(duration_s * self.rate)
        self.sums = np.zeros((len(CHANNELS), self.n))
        self.counts = np.zeros((len(CHANNELS), self.n), np.int32)
        self.bad_frames = [0, 0, 0]

    def _add(self, ch, t_ns, values):
        k = t_ns // self.bin_ns
        keep = k < self.n
        k, values = k[keep], values[keep]
        if not len(k):
            return
        lo = int(k[0])
        self.sums[ch, lo:lo + int(k[-1]) - lo + 1] += np.bincount(k - lo, values)
        self.counts[ch, lo:lo + int(k[-1]) - lo + 1] += np.bincount(k - lo)

    def take(self, inputs):
        for i, (t_ns, blob, _) in enumerate(inputs.gyro):
            if not len(t_ns):
                continue
            ok, rate = decode_frames(blob)
            self.bad_frames[i] += int((~ok).sum())
            self._add(i, np.asarray(t_ns)[ok], rate[ok])
        for i, (adc, block) in enumerate(zip(self.world.adcs, inputs.adc)):
            if block is None:
                continue
            first, c1, c2 = block[0], block[1], block[2]
            n = first + np.arange(len(c1))
            read = n % GROUP == 0                           # the conversion of each 1 ms the JSD reads
            t_ns = adc.phase_ns + n[read] * CONV_NS
            self._add(3 + i, t_ns, c1[read] * (ads1282.LSB_V / ads1282.V_PER_G))
            self._add(6 + i, t_ns, c2[read] * ads1282.LSB_V)

    def columns(self):
        """{channel: bin means}, the bins every channel has data in (the first and last may be part-filled
        and are left out)."""
        full = np.all(self.counts > 0, axis=0)
        idx = np.flatnonzero(full)
        i0, i1 = (int(idx[0]) + 1, int(idx[-1])) if len(idx) > 2 else (0, 0)
        out = {"t_s": (np.arange(i0, i1) + 0.5) / self.rate}
        for c, name in enumerate(CHANNELS):
            out[name] = self.sums[c, i0:i1] / np.maximum(self.counts[c, i0:i1], 1)
        return out


def record(scenario, duration_s, seed, rate_hz=100.0, noise=True, chunk_s=10.0, progress=None):
    """Run the world's sensors for ``duration_s`` [s]: ({channel: array}, the world); ``progress``:
    called with the simulated time after each chunk."""
    world = World(scenario, seed, noise=noise, gyro_mode="record")
    tap = SensorTap(world, duration_s, rate_hz)
    for inputs in world.produce(duration_s, chunk_s):
        tap.take(inputs)
        if progress is not None:
            progress(float(inputs.chunk.t[-1]))
    return tap, world


def unit_truth(world):
    """The noise figures the world drew for this unit's sensors (white N, bias instability B, rate
    random walk K, in the channels' units per sqrt(s) etc.), for comparison with an Allan analysis."""
    out = {}
    for name, dev in zip(INERTIAL, list(world.gyros) + list(world.adcs)):
        e = dev.err
        if e is not None:
            out[name] = {"N": e.N, "B": e.B, "K": e.K}
    return out
