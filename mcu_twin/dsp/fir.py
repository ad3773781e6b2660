"""FIR low-pass + decimation, 1000 -> 100 Hz (SPEC.md 4.4).

Design: Kaiser-windowed sinc, 51 taps (order 50), fs 1000 Hz, cut-off 30 Hz
at -6 dB, beta 1.7, normalised to unit DC gain; group delay (N-1)/2 = 25
samples = 25 ms.  Measured (tests/test_fir.py against scipy.signal): the
thesis design attenuates everything at or above fs/(2D) = 50 Hz by at least
25.6 dB, so its "> 20 dB" requirement holds.  ``DESIGNS["kaiser_b3"]`` (same
51 taps, so the same 25 ms delay, beta 3.0) gives >= 36.3 dB for the price of
a -3 dB point at 23.2 Hz instead of 24.8 Hz.

The coefficients are computed once at boot in double and stored float32.
``Decimator`` is the polyphase form that computes only the outputs that
survive decimation, spread over the input samples: each input sample adds
its contribution to the ceil(N/D) pending outputs (<= 6 multiply-adds per
channel per 1 ms tick for N = 51, D = 10) instead of a 51-tap sum every
10th tick.  Equal to ``lfilter(h, 1, x)[D-1::D]`` from zero state.  On a Cortex-M4F board the
multiply-adds run on the FPU (``fir_thumb``: the same sums, bit-identical to the bytecode there).
"""
import math
from array import array

from mcu_twin.compat import const

try:                                    # a Cortex-M4F board: the multiply-adds on its FPU (fir_thumb)
    from mcu_twin.dsp.fir_thumb import push_phase as _push_phase, take_output as _take_output
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _push_phase = _take_output = None

FS_HZ = const(1000)
DECIMATION = const(10)
NUM_TAPS = const(51)

# name -> (taps, cut-off [Hz] at -6 dB, Kaiser beta)
DESIGNS = {
    "thesis": (51, 30.0, 1.7),
    "kaiser_b3": (51, 30.0, 3.0),
}


def _bessel_i0(x):
    """Modified Bessel function of the first kind, order 0 (power series)."""
    s = 1.0
    term = 1.0
    k = 1
    while True:
        term *= (x / (2.0 * k)) ** 2
        s += term
        if term < 1e-17 * s:
            return s
        k += 1


def kaiser_lowpass(numtaps, cutoff_hz, fs_hz, beta):
    """Windowed-sinc low-pass taps (double, list), DC gain exactly 1."""
    fc = cutoff_hz / fs_hz                    # cycles per sample
    m = (numtaps - 1) / 2.0
    i0b = _bessel_i0(beta)
    h = []
    for n in range(numtaps):
        x = n - m
        sinc = 2.0 * fc if x == 0 else math.sin(2.0 * math.pi * fc * x) / (math.pi * x)
        r = x / m if m > 0 else 0.0
        h.append(sinc * _bessel_i0(beta * math.sqrt(max(0.0, 1.0 - r * r))) / i0b)
    s = sum(h)
    return [c / s for c in h]


def design(name="thesis"):
    """float32 taps of a named design."""
    taps, cut, beta = DESIGNS[name]
    return array("f", kaiser_lowpass(taps, cut, FS_HZ, beta))


class Decimator:
    """Polyphase FIR decimator over ``nch`` channels, float32 state, preallocated.

    ``push(x)`` takes one input sample per channel (indexable of ``nch``);
    it returns True when the decimated output for every channel is ready in
    ``self.out`` (every ``D``-th call).
    """

    def __init__(self, taps, decimation, nch):
        self.h = array("f", taps)
        self.n_taps = len(taps)
        self.d = decimation
        self.nch = nch
        self.k = (self.n_taps + decimation - 1) // decimation      # pending outputs per channel
        self.acc = array("f", [0.0] * (self.k * nch))
        self.out = array("f", [0.0] * nch)
        self.n = 0                                                 # index of the next input sample
        # input n = q d + p contributes to outputs j = q + m (m = 0, 1, ...) with tap
        # h[m d + d - 1 - p]: the taps of each phase p, fixed once
        d, nt = decimation, self.n_taps
        self.phase_taps = tuple(tuple(self.h[o] for o in range(d - 1 - p, nt, d)) for p in range(d))
        if _push_phase is not None:     # the same taps as float32 arrays, and the kernel's control words
            self.phase_arr = tuple(array("f", t) for t in self.phase_taps)
            self.ctl = array("i", [0, 0, nch * 4, self.k * nch * 4, nch])

    def push(self, x):
        n = self.n
        d = self.d
        k = self.k
        nch = self.nch
        acc = self.acc
        q = n // d
        p = n - q * d
        if _push_phase is not None:         # the same sums on the FPU (``x``: an array('f') there)
            ctl = self.ctl
            taps = self.phase_arr[p]
            ctl[0] = len(taps) * 4
            ctl[1] = (q % k) * nch * 4
            _push_phase(acc, x, taps, ctl)
        else:
            taps = self.phase_taps[p]
            end = k * nch
            for ch in range(nch):           # each pending output once: acc[(q + m) % k][ch] += h * x[ch]
                xc = x[ch]
                b = (q % k) * nch + ch
                for c in taps:
                    acc[b] += c * xc
                    b += nch
                    if b >= end:
                        b -= end
        self.n = n + 1
        if p == d - 1:                                              # output q is complete
            b = (q % k) * nch
            out = self.out
            if _take_output is None:
                for ch in range(nch):
                    out[ch] = acc[b + ch]
                    acc[b + ch] = 0.0
            else:                           # the same, no float objects
                _take_output(out, acc, b * 4, nch)
            return True
        return False

    def group_delay_s(self, fs_hz=FS_HZ):
        return (self.n_taps - 1) / 2.0 / fs_hz
