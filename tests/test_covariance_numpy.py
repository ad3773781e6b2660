"""CPython's vectorised covariance (``nav.covariance_numpy``) is the bytecode's, bit for bit."""
import random
from array import array

import pytest

from mcu_twin.nav import covariance as cov
from mcu_twin.nav.covariance import N


def _spd(rng):
    """A covariance as the EKF's: symmetric, positive definite, sigmas over six decades."""
    s = [10.0 ** rng.uniform(-6.0, 0.5) for _ in range(N)]
    a = [[rng.gauss(0.0, 1.0) for _ in range(N)] for _ in range(N)]
    p = array("f", [0.0] * (N * N))
    for i in range(N):
        for j in range(N):
            v = sum(a[i][k] * a[j][k] for k in range(N)) / N + (1.0 if i == j else 0.0)
            p[i * N + j] = v * s[i] * s[j]
    for i in range(N):                  # exactly symmetric, as the filter keeps it
        for j in range(i):
            p[i * N + j] = p[j * N + i]
    return p


def _transition(rng):
    """The error dynamics' F (``error_dynamics``) at a random attitude, specific force and turn."""
    import math
    a, b, c = (rng.uniform(-math.pi, math.pi) for _ in range(3))
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    c_nb = ((cb * cc, sa * sb * cc - ca * sc, ca * sb * cc + sa * sc),
            (cb * sc, sa * sb * sc + ca * cc, ca * sb * sc - sa * cc),
            (-sb, sa * cb, ca * cb))
    f_n = (rng.gauss(0.0, 2.0), rng.gauss(0.0, 2.0), -9.81 + rng.gauss(0.0, 0.5))
    w_in = (rng.gauss(0.0, 5e-5), 0.0, rng.gauss(0.0, 5e-5))
    w_cor = tuple(2.0 * w for w in w_in)
    f = array("f", [0.0] * (N * N))
    cov.error_dynamics(f, interval(c_nb, f_n, w_in, w_cor, 300.0, 300.0, rng.gauss(0.0, 0.3)))
    return f


def interval(c_nb, f_n, w_in, w_cor, tc_e, tc_m, w_z):
    """``covariance.interval_array`` holding C_nb (rows), f_n, w_in, w_cor and w_z."""
    m = cov.interval_array(tc_e, tc_m)
    for i in range(3):
        for j in range(3):
            m[cov.M_C + 3 * i + j] = c_nb[i][j]
        m[cov.M_FN + i], m[cov.M_WIN + i], m[cov.M_WCOR + i] = f_n[i], w_in[i], w_cor[i]
    m[cov.M_WZ] = w_z
    return m


@pytest.fixture
def loops(monkeypatch):
    """Run ``fn`` with the bytecode's loops (no numpy) and return what it returned."""
    def run(fn):
        with monkeypatch.context() as m:
            m.setattr(cov, "_vec", None)
            return fn()
    return run


def test_numpy_path_is_the_one_in_use_on_cpython():
    assert cov._vec is not None and cov._thumb is None


@pytest.mark.parametrize("seed", range(6))
def test_propagate_bit_identical(seed, loops):
    rng = random.Random(seed)
    nzr = cov.transition_pattern()
    p0, f0 = _spd(rng), _transition(rng)
    t = rng.choice((0.1, 0.1000000013, 0.0998))
    bufs = []
    for vec in (True, False):
        p, f = array("f", p0), array("f", f0)
        a2, m = array("f", [0.0] * (N * N)), array("f", [0.0] * (N * N))
        call = lambda: cov.propagate(p, f, a2, m, nzr, t)     # noqa: E731
        call() if vec else loops(call)
        bufs.append([b.tobytes() for b in (p, f, a2, m)])
    assert bufs[0] == bufs[1]
    assert bufs[0][0] != p0.tobytes()           # it did change P


@pytest.mark.parametrize("seed", range(8))
def test_scalar_update_bit_identical(seed, loops):
    rng = random.Random(100 + seed)
    p0 = _spd(rng)
    x0 = array("f", [rng.gauss(0.0, 1e-3) for _ in range(N)])
    nh = rng.choice((1, 2, 3, 8))
    hidx = tuple(rng.sample(range(N), nh))
    hval = tuple(rng.choice((1.0, -1.0, rng.gauss(0.0, 10.0))) for _ in range(nh))
    r = 10.0 ** rng.uniform(-4.0, 0.0)
    z = rng.gauss(0.0, 0.5)
    out = []
    for vec in (True, False):
        p, x = array("f", p0), array("f", x0)
        ph, k = array("f", [0.0] * N), array("f", [0.0] * N)
        call = lambda: cov.scalar_update(p, x, ph, k, z, hidx, hval, r, 1e9)     # noqa: E731
        ok = call() if vec else loops(call)
        out.append((ok, [b.tobytes() for b in (p, x, ph, k)]))
    assert out[0] == out[1]
    assert out[0][0] and out[0][1][0] != p0.tobytes()


def test_a_gated_out_update_changes_nothing_in_either(loops):
    rng = random.Random(7)
    p0 = _spd(rng)
    for vec in (True, False):
        p, x = array("f", p0), array("f", [0.0] * N)
        ph, k = array("f", [0.0] * N), array("f", [0.0] * N)
        call = lambda: cov.scalar_update(p, x, ph, k, 1e6, (0,), (1.0,), 1.0, 16.0)     # noqa: E731
        assert (call() if vec else loops(call)) is False
        assert p.tobytes() == p0.tobytes() and not any(x)
