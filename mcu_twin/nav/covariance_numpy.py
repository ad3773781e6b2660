"""The EKF's covariance products vectorised with numpy: a host's (CPython's) way to the loops' numbers.

``covariance.propagate`` and ``scalar_update`` run these on CPython, their Thumb kernels on a board
and their bytecode on any other MicroPython.  On CPython they were half of the navigation unit's
time (docs/speed.md).  Each value is the bytecode's: the same double products and sums in the same
order -- a sum over k is accumulated k by k (``np.add.accumulate`` along k), never by a matrix
product (BLAS blocks the sums and fuses multiply-adds) -- rounded to float32 where the bytecode
stores into its float32 arrays, so the covariance is bit-identical (``tests/test_covariance_numpy.py``;
the drives' goldens).  The bytecode skips the transition's structural zeros, these add them: a
product with an exact zero adds +-0 to a sum that starts at +0.0, which changes no bit of it (the
matrices are finite); and they write Phi's structural zeros, which the bytecode leaves as
allocated -- the same +0.0, as F is zero off its pattern (``covariance.error_dynamics``).
"""
from mcu_twin.compat import IS_MICROPYTHON, np

if IS_MICROPYTHON or np is None:       # ulab's float is the board's float32: not the bytecode's double sums
    raise ImportError("the vectorised covariance is CPython's (numpy)")

_F32, _F64 = np.float32, np.float64


def _view(buf, n):
    """The float32 array ``buf`` as an n x n numpy view of its memory (no copy: writes go into it)."""
    return np.frombuffer(buf, dtype=_F32).reshape(n, n)


def _outer_sum(a, b_t):
    """S[i][j] = sum over k, in order, of a[i][k] b_t[k][j] (double), starting from +0.0 as the
    bytecode's ``s = 0.0`` does: the products at once, then their running sums along k (an
    accumulation is sequential by definition; a reduction may pair its terms)."""
    prod = a.T[:, :, None] * b_t[:, None, :]      # [k][i][j]
    prod[0] += 0.0                                # 0.0 + -0.0 is +0.0, as in the bytecode
    return np.add.accumulate(prod, axis=0)[-1]


_LOWER = {}


def _mirror_upper(s):
    """``s``'s upper triangle, mirrored into the lower one (the bytecode's P[i][j] = P[j][i] = s, j >= i)."""
    n = s.shape[0]
    lower = _LOWER.get(n)
    if lower is None:
        lower = _LOWER[n] = np.tri(n, k=-1, dtype=bool)
    return np.where(lower, s.T, s)


def propagate(P, F, A2, M, n, T):
    """``covariance.propagate``'s P <- Phi P Phi^T over ``T`` [s], Phi = I + F T + (F T)^2 / 2."""
    f = np.frombuffer(F, dtype=_F32)
    f[:] = f.astype(_F64) * T                     # F *= T
    fd = f.astype(_F64).reshape(n, n)
    a2 = _view(A2, n)
    a2[:] = fd + 0.5 * _outer_sum(fd, fd) + np.eye(n)
    phi = a2.astype(_F64)
    m = _view(M, n)
    m[:] = _outer_sum(phi, _view(P, n).astype(_F64))             # M = Phi P
    _view(P, n)[:] = _mirror_upper(_outer_sum(m.astype(_F64), phi.T))     # P = M Phi^T


def p_ht(P, hidx, hval, ph, n):
    """ph = P H^T for the sparse row H (indices ``hidx``, values ``hval``)."""
    p = _view(P, n)
    s = np.zeros(n)
    for m in range(len(hidx)):
        s += p[:, hidx[m]].astype(_F64) * hval[m]
    np.frombuffer(ph, dtype=_F32)[:] = s


def gain_and_joseph(P, x, ph, k, s_inn, innov, n):
    """K = PH^T / S, x += K innov, and the scalar Joseph form P - K PH^T - PH K^T + S K K^T."""
    kv = np.frombuffer(k, dtype=_F32)
    phd = np.frombuffer(ph, dtype=_F32).astype(_F64)
    kv[:] = phd / s_inn
    kd = kv.astype(_F64)
    xv = np.frombuffer(x, dtype=_F32)
    xv[:] = xv.astype(_F64) + kd * innov
    p = _view(P, n)
    v = ((p.astype(_F64) - np.multiply.outer(kd, phd)) - np.multiply.outer(phd, kd)) + np.multiply.outer(s_inn * kd, kd)
    p[:] = _mirror_upper(v)
