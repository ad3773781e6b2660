"""TI ADS1282 model: an SPI device with registers, commands, mux settling and DRDY.

Converts continuously at 8 kSPS (sinc filter, DR = 000); the three ADCs
share one clock, so their conversions are simultaneous (SPEC 3.2).
Conversion n (instant t_n) carries the mean specific force over its 125 us window through the inverse accelerometer SEM row, the temperature
drift dA(tau) [V] and the error process, on channel 1; the temperature
voltage on channel 2; as 32-bit codes of LSB = 2.328306439e-9 V.  Noise is
band-limited: the error process is white at 1 kHz and held over each group
of 8 conversions, so an RDATA read every 1 ms sees exactly the specified
random walk whichever conversion it gets.

Commands (first MOSI byte of a transfer): RESET, SDATAC, RDATAC, RDATA,
RREG/WREG (second byte = count - 1), SYNC, STANDBY/WAKEUP.  After power-up
or RESET the device is in RDATAC mode with the datasheet register values.
A write to CONFIG0/CONFIG1 or SYNC restarts the filter: for 64 conversions
(8 ms) the output moves linearly from the old input to the new one -- a
driver that does not wait reads a blend.  RDATA latches the next
conversion and pulls DRDY low at its instant; the next 4 clocked bytes
shift it out MSB first.  Faults: ``dead`` (never answers: MISO stuck high),
``stops_at_s`` (stops answering from then on).
"""

from array import array

import numpy as np

from mcu_twin.drivers import ads1282 as proto
from hil.world import sensors
from hil.world.clock import NS_PER_S

CONV_NS = NS_PER_S // proto.DATA_RATE_HZ      # 125 000 ns
GROUP = 8                                      # conversions per 1 ms noise sample


class Ads1282:
    """One ADC digitising one accelerometer (``axis`` 0, 1, 2)."""

    def __init__(self, axis, acc, thermal, seed, noise=True, dead=False, stops_at_s=None, clock=None):
        rng = sensors.rng_for(seed, f"adc{axis}")
        self.axis, self.acc, self.thermal, self.clock = axis, acc, thermal, clock
        self.events = clock        # where DRDY edges are scheduled (the world shares one SameInstant)
        # the three ADCs share one 4.096 MHz clock: conversions at the same instants (SPEC 3.2)
        self.phase_ns = int(sensors.rng_for(seed, "adc-clock").integers(0, CONV_NS))
        M = np.linalg.inv(sensors.sem_ts(acc.sem))
        f = (1.0, 1.0, 1.0)
        self.thermal_residual = 0.0       # [g] per unit of (T - T_steady) / 15 K
        if noise and (acc.unit_spread or acc.sf_residual_ppm or acc.misalign_residual_deg or any(acc.thermal_residual_g)):
            # this unit (drawn once for the triad): noise figures, calibration and temperature-model residuals
            u = sensors.rng_for(seed, "accel-unit")
            f = tuple(sensors.unit_factor(u, acc.unit_spread) for _ in range(3))
            M = M @ sensors.calibration_residual(u, acc.sf_residual_ppm, acc.misalign_residual_deg)
            self.thermal_residual = float(u.normal(0.0, 1.0, 3)[axis]) * acc.thermal_residual_g[axis]
        self.row = M[axis]
        self.bias_raw = acc.sem[1][axis]
        self.poly = acc.temp_poly[axis]
        self.err = None
        self.temp_rng = None
        if noise:
            self.err = sensors.ErrorProcess(
                rng, GROUP * CONV_NS / NS_PER_S, N=acc.vrw_mps_sqrt_h / 60.0 / sensors.G0,
                B=f[1] * acc.bias_instability_g, K=f[2] * acc.rrw_g_sqrt_s, bias=rng.normal(0.0, acc.turn_on_bias_g))
            self.temp_rng = sensors.rng_for(seed, f"adc{axis}-temp")
        self.dead, self.stops_at_ns = dead, None if stops_at_s is None else int(stops_at_s * NS_PER_S)
        # the device answers at times before this [ns]; None: always (0 for a dead ADC)
        self.answers_until_ns = 0 if dead else self.stops_at_ns
        self.n_next = 1            # next conversion index to compute
        self.err_groups = np.zeros(0)
        self.g_first = 0
        self.n0 = 1
        self.ch = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        self._read = (array("q"), array("q"))
        self.raw_g = np.zeros(0)
        self.drdy_cb = None
        # conversions of the last block kept when the next comes [conversions]: in the world a block
        # comes when its chunk begins; a twin in another process gets it up to a chunk early
        self.keep = 2 * GROUP * 8
        self.power_up()

    # ---------------------------------------------------------------- signal
    def conversion_time_ns(self, n):
        return self.phase_ns + n * CONV_NS

    def signal(self, integ_f, t_end_s):
        """The conversions not yet computed, up to ``t_end_s``: (first n, channel-1 codes,
        channel-2 codes, raw reading [g]), or None.  Signal state only (truth, noise,
        temperature): ``World.produce`` calls it, possibly in another process."""
        n_end = (int(t_end_s * NS_PER_S) - self.phase_ns) // CONV_NS
        if n_end < self.n_next:
            return None
        n = np.arange(self.n_next, n_end + 1)
        t = self.conversion_time_ns(n) / NS_PER_S
        f = integ_f.means_contiguous(t[0] - CONV_NS / NS_PER_S, CONV_NS / NS_PER_S, len(n)) / sensors.G0  # [g]
        y = f @ self.row + self.bias_raw
        T_k = self.thermal.temperature_c(t) + proto.KELVIN_OFFSET
        if self.err is not None:
            g_need = n[-1] // GROUP
            have = self.g_first + len(self.err_groups)
            if g_need >= have:
                new = self.err.sample(g_need - have + 1)
                keep = self.err_groups[-1:] if len(self.err_groups) else self.err_groups
                self.g_first = have - len(keep)
                self.err_groups = np.concatenate([keep, new])
            y = y + self.err_groups[n // GROUP - self.g_first]
        if self.thermal_residual:                            # what the temperature model leaves [g]
            y = y + self.thermal_residual * (T_k - proto.KELVIN_OFFSET - self.thermal.t_steady_c) / 15.0
        tau = T_k * sensors.TEMP_V_PER_K                     # the true temperature drives the drift ...
        v_acc = y * sensors.ACC_V_PER_G + sensors.temp_drift_v(self.poly, self.acc.tau_ref_v, tau)
        if self.temp_rng is not None:                        # ... the temperature channel reads it with noise
            tau = tau + self.temp_rng.normal(0.0, self.acc.temp_noise_k, len(n)) * sensors.TEMP_V_PER_K
        c1 = sensors.quantize(v_acc, proto.LSB_V, sensors.ADC_MIN, sensors.ADC_MAX)
        c2 = sensors.quantize(tau, proto.LSB_V, sensors.ADC_MIN, sensors.ADC_MAX)
        first = self.n_next
        self.n_next = n_end + 1
        return first, c1, c2, y

    def absorb(self, block):
        """Take a ``signal`` block as the codes the SPI side answers with."""
        if block is None:
            return
        first, c1, c2, y = block
        # keep the last block's end too: a read may refer to a conversion before the boundary
        k = min(len(self.ch[0]), self.keep)
        self.n0 = first - k
        self.ch = (np.concatenate([self.ch[0][len(self.ch[0]) - k:], c1]),
                   np.concatenate([self.ch[1][len(self.ch[1]) - k:], c2]))
        # the raw reading [g] before drift and quantisation (what the error model put in), same
        # indexing; not kept when the block came without it (``ChunkInputs.for_events``)
        self.raw_g = np.zeros(0) if y is None else np.concatenate([self.raw_g[len(self.raw_g) - k:], y])
        # the per-read path indexes a Python array: a numpy scalar read costs ~5x more
        self._read = tuple(array("q", c.astype(np.int64).tobytes()) for c in self.ch)

    def codes(self, n, channel):
        """Prepared codes of conversions ``n`` on input channels 1 or 2 (arrays or scalars).

        Past the end of the simulated time the ADC holds its last conversion.
        """
        i = np.minimum(np.asarray(n) - self.n0, len(self.ch[0]) - 1)
        return np.where(np.asarray(channel) == 1, self.ch[0][i], self.ch[1][i])

    def code(self, n, channel):
        """Scalar ``codes`` (the per-read path: plain indexing, no numpy call overhead); channel 0:
        an input the mux does not connect (0)."""
        if not channel:
            return 0
        c = self._read[channel - 1]
        i = n - self.n0
        return c[i] if i < len(c) else c[-1]

    def latest_conversion(self, t_ns):
        return (t_ns - self.phase_ns) // CONV_NS

    # ---------------------------------------------------------------- SPI device
    def power_up(self):
        self.regs = list(proto.RESET_VALUES)
        self.regs[proto.REG_ID] |= 0x20          # factory ID nibble
        self.continuous = True                   # RDATAC after reset
        self.settle = (0, 1, 1)                  # (start conversion, old mux, new mux)
        self.latched = None
        self.out = b""

    def _mux(self):
        m = (self.regs[proto.REG_CONFIG1] & proto.CONFIG1_MUX_MASK) >> 4
        return {0: 1, 1: 2}.get(m, 0)

    def value_at(self, n):
        """Output code of conversion n, with the 64-conversion settling after a change."""
        start, old, new = self.settle
        k = n - start
        if k >= proto.SETTLE_CONVERSIONS:
            return self.code(n, new)
        a = max(0, k) / proto.SETTLE_CONVERSIONS
        return int(round((1 - a) * self.code(n, old) + a * self.code(n, new)))

    def _restart_filter(self, t_ns, old_mux):
        n = self.latest_conversion(t_ns) + 1
        self.settle = (n, old_mux, self._mux())

    def answering(self, t_ns):
        until = self.answers_until_ns
        return until is None or t_ns < until

    def reset_pulse(self, t_low_ns, t_high_ns):
        """RESET pin held low from t_low to t_high: resets if >= 2 fCLK periods."""
        if self.answering(t_high_ns) and (t_high_ns - t_low_ns) / NS_PER_S >= proto.RESET_LOW_MIN_S:
            self.power_up()
            self._restart_filter(t_high_ns, 1)

    def transfer(self, t_ns, tx, n=None):
        """One chip-select assertion: MOSI bytes ``tx[:n]`` (default: all) at ``t_ns`` -> MISO bytes."""
        if n is None:
            n = len(tx)
        # answering(), _rdata's conversion arithmetic and _drdy_fall's settled read are written out
        # inline: they run 3-6 times per simulated ms, and the calls cost 6 % of the JSD side's events
        until = self.answers_until_ns
        if until is not None and t_ns >= until:
            return b"\xff" * n
        out = self.out
        if len(out) == 4 and n == 4:    # the hot paths: the latched word read on DRDY ...
            self.out = b""
            return out
        if n == 1 and not out and tx[0] == proto.CMD_RDATA and self.drdy_cb is not None:
            self._rdata(t_ns)           # ... and a lone RDATA
            return b"\x00"
        rx = bytearray(n)
        i = 0
        if out:                         # a latched word is being shifted out
            m = min(n, len(self.out))
            rx[:m] = self.out[:m]
            self.out = self.out[m:]
            i = m
        elif self.continuous and n >= 4 and not any(tx[:4]):
            rx[:4] = _word(self.value_at(self.latest_conversion(t_ns)))
            i = 4
        while i < n:
            cmd = tx[i]
            i += 1
            if cmd in (proto.CMD_RESET, proto.CMD_RESET | 1):
                self.power_up()
                self._restart_filter(t_ns, 1)
            elif cmd == proto.CMD_SDATAC:
                self.continuous = False
            elif cmd == proto.CMD_RDATAC:
                self.continuous = True
            elif cmd in (proto.CMD_SYNC, proto.CMD_SYNC | 1):
                self._restart_filter(t_ns, self._mux())
            elif cmd == proto.CMD_RDATA:
                self._rdata(t_ns)
            elif cmd & 0xE0 in (proto.CMD_RREG, proto.CMD_WREG) and i < n:
                addr, count = cmd & 0x1F, (tx[i] & 0x1F) + 1
                i += 1
                if self.continuous:
                    continue            # register access needs SDATAC first
                for j in range(count):
                    a = addr + j
                    if cmd & 0xE0 == proto.CMD_RREG:
                        if i < n:
                            rx[i] = self.regs[a] if a < proto.NUM_REGS else 0
                            i += 1
                    elif i < n:
                        if 0 < a < proto.NUM_REGS:
                            old_mux = self._mux()
                            self.regs[a] = tx[i]
                            if a in (proto.REG_CONFIG0, proto.REG_CONFIG1):
                                self._restart_filter(t_ns, old_mux)
                        i += 1
        return bytes(rx)

    def _rdata(self, t_ns):
        """RDATA: latch the next conversion; DRDY falls at its instant (or, unwired, it is ready now)."""
        nxt = (t_ns - self.phase_ns) // CONV_NS + 1          # latest_conversion + 1
        self.latched = nxt
        if self.clock is not None and self.drdy_cb is not None:
            self.events.at(self.phase_ns + nxt * CONV_NS, self._drdy_fall, nxt)
        else:
            self.out = _word(self.value_at(nxt))

    def _drdy_fall(self, n):
        start, _, mux = self.settle
        if n - start >= proto.SETTLE_CONVERSIONS and mux:       # settled on an input: ``code`` inline,
            c = self._read[mux - 1]                              # the ~3 kHz path
            i = n - self.n0
            self.out = ((c[i] if i < len(c) else c[-1]) & 0xFFFFFFFF).to_bytes(4, "big")
        else:
            self.out = _word(self.value_at(n))
        self.drdy_cb(self.axis)


def _word(code):
    return (code & 0xFFFFFFFF).to_bytes(4, "big")
