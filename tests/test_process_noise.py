"""``process_noise.StepNoise``: the process noise's increments computed once per step length and
thermal state -- the same sums as computing them at every step (the former ``add``, written out
here), bit for bit, over the rotation window's steps, steps of another length and the
accelerometers' temperatures arriving."""
import math
import random
from array import array

from mcu_twin.nav import process_noise as pn
from mcu_twin.nav.covariance import IE, IL, IM, IT, N
from mcu_twin.nav.mechanisation import IA, IBA, IBG, IV


class _Params:
    q_a, q_g, q_bg, q_ba_bi, q_ba = 1.1e-5, 3.3e-11, 2.2e-15, 4.4e-10, [5.5e-9, 6.6e-9, 7.7e-9]
    gps_sig_slow, sig_slope, q_slope_rel = (1.3, 1.3, 2.1), [1e-4, 2e-4, 3e-4], 1.0 / 36000.0
    mag_sig_b, q_lat, gps_tc_slow, mag_tc, sf2, mis2 = 0.0087, 2.7e-9, 150.0, 300.0, 1e-8, 7.6e-7


class _Thermal:
    seen = 0


def _every_step(P, p, T, rot, thermal):
    """The noise as computed at every step before ``StepNoise`` (rot[3]: the steps counted)."""
    phi_e, phi_m = math.exp(-T / p.gps_tc_slow), math.exp(-T / p.mag_tc)
    rot[3] += 1
    q_h, q_v = pn.rotation_noise(p, rot, True) if rot[3] >= pn.ROT_WINDOW_STEPS else (0.0, 0.0)
    for i in range(3):
        P[(IV + i) * N + IV + i] += p.q_a * T
        P[(IA + i) * N + IA + i] += p.q_g * T + (q_v if i == 2 else q_h)
        P[(IBG + i) * N + IBG + i] += p.q_bg * T
        P[(IBA + i) * N + IBA + i] += (p.q_ba_bi if thermal.seen & (1 << i) else p.q_ba[i]) * T
        s = p.gps_sig_slow[i]
        P[(IE + i) * N + IE + i] += s * s * (1.0 - phi_e * phi_e)
        s = p.sig_slope[i]
        P[(IT + i) * N + IT + i] += s * s * p.q_slope_rel * T
    P[IM * N + IM] += p.mag_sig_b * p.mag_sig_b * (1.0 - phi_m * phi_m)
    P[IL * N + IL] += p.q_lat * T
    return phi_e, phi_m


def test_the_cached_increments_give_the_same_sums():
    rng = random.Random(3)
    P0 = array("f", [rng.uniform(0.0, 1e-3) for _ in range(N * N)])
    a, b = array("f", P0), array("f", P0)
    rot_a, rot_b = array("f", [0.0] * 4), array("f", [0.0] * 4)
    sn, th, p = pn.StepNoise(), _Thermal(), _Params()
    windows = 0
    for k in range(130):
        for i in range(3):
            d = rng.uniform(-0.02, 0.02)
            rot_a[i] += d
            rot_b[i] += d
        th.seen = 0 if k < 40 else (2 if k < 70 else 7)
        T = 0.1 if k % 25 != 24 else 0.10000001
        windows += rot_b[3] + 1 >= pn.ROT_WINDOW_STEPS
        phi = _every_step(b, p, T, rot_b, th)
        assert sn.add(a, p, T, rot_a, th) is sn
        assert (sn.phis[0], sn.phis[1], sn.phis[2], sn.phis[3]) == (phi[0], phi[0], phi[0], phi[1])
        assert a.tobytes() == b.tobytes(), k
        assert list(rot_a[:3]) == list(rot_b[:3])
    assert windows == 6 and a.tobytes() != P0.tobytes()
