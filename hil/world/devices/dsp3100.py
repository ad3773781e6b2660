"""KVH DSP-3100 gyro model: 5-byte frames at its own ~1 kHz clock.

Each gyro has its own sample clock (rate within +-``rate_spread`` of 1 kHz,
random phase, first frame <= 5 ms after power-up) -- the three are not
synchronised.  Frame k carries the mean rate over that gyro's own period
ending at its sample instant, distorted by the inverse SEM row of its axis
(non-orthogonal axes see the other axes' rates), plus its error process,
quantised to the 2.384e-5 deg/s LSB.  The frame's first start bit leaves at
the sample instant; bytes follow at 230400 baud 8O1 (11 bits per char).
Encoding is vectorised with the constants and checksum rule of
``mcu_twin.drivers.dsp3100`` (the scalar encoder is the test oracle).
"""
import math

import numpy as np

from mcu_twin.drivers import dsp3100 as proto
from hil.world import sensors
from hil.world.clock import NS_PER_S

DEG = math.pi / 180.0


class Dsp3100:
    """One gyro (``axis`` 0, 1, 2)."""

    def __init__(self, axis, params, seed, noise=True, checksum_error_rate=0.0):
        rng = sensors.rng_for(seed, f"gyro{axis}")
        self.axis = axis
        self.rate_hz = proto.SAMPLE_RATE_HZ * (1.0 + rng.uniform(-params.rate_spread, params.rate_spread))
        self.period_s = 1.0 / self.rate_hz
        self.first_s = self.period_s + rng.uniform(0.0, 0.004)   # first frame <= 5 ms after power-up
        self.char_ns = proto.BITS_PER_CHAR * NS_PER_S / proto.BAUD
        M = np.linalg.inv(sensors.sem_ts(params.sem))
        f = (1.0, 1.0, 1.0)
        if noise and (params.unit_spread or params.sf_residual_ppm or params.misalign_residual_deg):
            # this unit (drawn once for the triad): its noise figures and what its calibration left
            u = sensors.rng_for(seed, "gyro-unit")
            f = tuple(sensors.unit_factor(u, params.unit_spread) for _ in range(3))
            M = M @ sensors.calibration_residual(u, params.sf_residual_ppm, params.misalign_residual_deg)
        self.row = M[axis]
        self.bias_raw = params.sem[1][axis]
        self.lsb = params.lsb_dps
        self.err = None
        if noise:
            self.err = sensors.ErrorProcess(
                rng, self.period_s, N=params.arw_deg_sqrt_h / 60.0, B=f[1] * params.bias_instability_deg_h / 3600.0,
                K=f[2] * params.rrw_deg_h_sqrt_h / 3600.0 / 60.0, bias=rng.normal(0.0, params.turn_on_bias_deg_h / 3600.0))
        self.fault_rng = sensors.rng_for(seed, f"gyro{axis}-faults")
        self.checksum_error_rate = checksum_error_rate
        self.k = 0          # next sample index
        self.frames_sent = 0
        self.bad_frames_sent = 0

    def sample_times(self, t_end):
        """Sample instants [s] not yet produced, up to ``t_end``."""
        n_end = int(math.floor((t_end - self.first_s) / self.period_s)) + 1
        k = np.arange(self.k, max(self.k, n_end))
        self.k = max(self.k, n_end)
        return self.first_s + k * self.period_s

    def frames(self, integ_w, t_end):
        """(t_ns, frames (n,5) uint8, raw rate [deg/s]) for samples up to ``t_end``."""
        t = self.sample_times(t_end)
        if len(t) == 0:
            return np.zeros(0, np.int64), np.zeros((0, 5), np.uint8), np.zeros(0)
        w = integ_w.mean(t, self.period_s) / DEG                      # true body rate [deg/s]
        y = w @ self.row + self.bias_raw
        if self.err is not None:
            y = y + self.err.sample(len(t))
        counts = sensors.quantize(y, self.lsb, proto.COUNT_MIN, proto.COUNT_MAX)
        fr = encode_frames(counts, proto.STATUS_VALID)
        if self.checksum_error_rate > 0:
            bad = self.fault_rng.random(len(t)) < self.checksum_error_rate
            fr[bad, 4] ^= 0x5A
            self.bad_frames_sent += int(bad.sum())
        self.frames_sent += len(t)
        return np.round(t * NS_PER_S).astype(np.int64), fr, y


def encode_frames(counts, status):
    """Vectorised ``mcu_twin.drivers.dsp3100.encode_into``: (n,) counts -> (n, 5) bytes."""
    v = np.asarray(counts, dtype=np.int64) & 0xFFFFFF
    fr = np.empty((len(v), proto.FRAME_LEN), dtype=np.uint8)
    fr[:, 0] = v >> 16
    fr[:, 1] = (v >> 8) & 0xFF
    fr[:, 2] = v & 0xFF
    fr[:, 3] = status
    s = fr[:, :4].astype(np.int64).sum(axis=1)
    fr[:, 4] = (0xFF - s) & 0xFF
    return fr
