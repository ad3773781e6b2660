"""FIR design and polyphase decimator against scipy.signal; the 20 dB requirement measured."""
import numpy as np
import pytest
from scipy import signal

from mcu_twin.dsp import fir


@pytest.mark.parametrize("name", list(fir.DESIGNS))
def test_design_equals_scipy_firwin(name):
    taps, cut, beta = fir.DESIGNS[name]
    ours = np.array(fir.kaiser_lowpass(taps, cut, fir.FS_HZ, beta))
    ref = signal.firwin(taps, cut, window=("kaiser", beta), fs=fir.FS_HZ)
    assert np.allclose(ours, ref, rtol=0, atol=1e-15)
    assert abs(ours.sum() - 1.0) < 1e-15                      # DC gain 1
    assert np.allclose(ours, ours[::-1])                      # linear phase: delay (N-1)/2


def _response(h):
    w, H = signal.freqz(h, worN=16384, fs=fir.FS_HZ)
    return w, 20 * np.log10(np.abs(H) + 1e-300)


def test_thesis_design_meets_20db_above_50hz_and_cutoff_is_minus_6db():
    w, a = _response(np.array(fir.design("thesis"), dtype=float))
    stop = a[w >= fir.FS_HZ / (2 * fir.DECIMATION)].max()
    assert stop < -20.0 and stop == pytest.approx(-25.55, abs=0.05)
    assert np.interp(30.0, w, a) == pytest.approx(-6.0, abs=0.1)
    assert a[w <= 10].min() > -1.0 and a.max() < 0.01         # no gain in the pass band
    w, a = _response(np.array(fir.design("kaiser_b3"), dtype=float))
    assert a[w >= 50].max() < -36.0


@pytest.mark.parametrize("nch", [1, 6])
def test_decimator_equals_lfilter_then_keep_every_10th(nch):
    rng = np.random.default_rng(1)
    x = rng.normal(0, 1, (1000, nch)) + np.linspace(0, 3, 1000)[:, None]
    h = fir.design("thesis")
    dec = fir.Decimator(h, fir.DECIMATION, nch)
    outs = []
    for row in x.astype(np.float32):
        if dec.push(row):
            outs.append(list(dec.out))
    ref = signal.lfilter(np.array(h, dtype=float), 1.0, x, axis=0)[fir.DECIMATION - 1::fir.DECIMATION]
    assert len(outs) == 100
    assert np.allclose(np.array(outs), ref, atol=2e-5)        # float32 accumulation


def test_group_delay_is_25_ms():
    """A step starting at sample 104: the output due at sample 129 (25 samples later) is the
    symmetric filter's half-height sum(h[0..25]) = 0.5 + h[25]/2."""
    h = fir.design()
    dec = fir.Decimator(h, fir.DECIMATION, 1)
    assert dec.group_delay_s() == 0.025
    got = {}
    for n in range(200):
        if dec.push([1.0 if n >= 104 else 0.0]):
            got[n] = dec.out[0]
    assert got[129] == pytest.approx(0.5 + h[25] / 2, abs=1e-6)
    assert got[119] < 0.25 and got[139] > 0.75


def test_decimator_in_micropython(micropython):
    out = micropython.exec(
        "from mcu_twin.dsp import fir\nd = fir.Decimator(fir.design(), 10, 2)\nr = []\n"
        "for n in range(300):\n    if d.push((1.0, (n % 7) * 0.25)):\n        r.append((d.out[0], d.out[1]))\n"
        "print(len(r), '%.6f %.6f' % r[-1])")
    n, a, b = out.split()
    h = np.array(fir.design(), dtype=float)
    x2 = (np.arange(300) % 7) * 0.25
    ref = signal.lfilter(h, 1.0, x2)[9::10]
    assert int(n) == 30 and abs(float(a) - 1.0) < 1e-5 and abs(float(b) - ref[-1]) < 1e-5
