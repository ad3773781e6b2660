"""The accelerometers' temperature model fitted to a static record (SPEC 4.1, thesis Tab. 7).

Per axis: A_j [V] the acceleration channel, tau_j [V] the temperature channel.  The reference
A_s and tau_ref are their means over the record's last ``steady_fraction`` (the sensor has reached
its steady internal temperature there).  dA_j = A_j - A_s is fitted with a polynomial in
dtau = tau - tau_ref of degree 1..4, a constant free (A_s has noise); the degree by the std
reduction, as the thesis chose its 4th order, judged by Akaike's criterion n ln(RSS / n) + 2 k
(a term is kept when it lowers the residual variance by more than ~2/n: with thousands of
samples a 1 %-of-std rule would drop terms of a few uV, well above the fit's own uncertainty).  The firmware subtracts dA(tau) = F(tau) - F(tau_ref), so the constant
drops out; ``poly_abs`` gives F in powers of tau (highest first, 5 coefficients) for the unit's
parameters file -- the firmware re-expands it around tau_ref in double (``mcu_twin.dsp.tempcomp``).
Uncertainties: the least-squares covariance of the dtau coefficients, and of the correction
curve at any tau (``curve_sigma``).
"""
import numpy as np

MAX_DEGREE = 4


class TempFitError(ValueError):
    """Data the temperature fit cannot use; one line."""


def _design(dtau, degree):
    return np.column_stack([dtau ** k for k in range(degree + 1)])      # 1, dtau, dtau^2, ...


def fit_axis(A, tau, steady_fraction=0.1):
    A, tau = np.asarray(A, dtype=float), np.asarray(tau, dtype=float)
    if len(A) < 20 or len(A) != len(tau):
        raise TempFitError(f"{len(A)} samples: the temperature fit needs at least 20, equal in both channels")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(tau))):
        raise TempFitError("values that are not finite (NaN or inf)")
    k = max(10, int(len(A) * steady_fraction))
    A_s, tau_ref = float(A[-k:].mean()), float(tau[-k:].mean())
    dA, dtau = A - A_s, tau - tau_ref
    span = float(np.ptp(tau))
    if span < 1e-4:
        raise TempFitError(f"the temperature channel spans {span * 1e3:.3f} mK-equivalent volts: a record "
                           f"through a warm-up or a temperature sweep is needed")
    fits = []
    for d in range(1, MAX_DEGREE + 1):
        X = _design(dtau / span, d)                       # scaled: a well-conditioned solve
        c, *_ = np.linalg.lstsq(X, dA, rcond=None)
        r = dA - X @ c
        rss = float(np.dot(r, r))
        fits.append((d, c, float(np.std(r)), X, len(A) * np.log(rss / len(A)) + 2.0 * (d + 1)))
    d, c, std_after, X, _ = min(fits, key=lambda f: f[4])
    dof = len(A) - (d + 1)
    s2 = float(np.sum((dA - X @ c) ** 2) / dof)
    cov = s2 * np.linalg.inv(X.T @ X)
    scale = span ** -np.arange(d + 1)                     # back to powers of dtau [V]
    coef = c * scale
    cov = cov * np.outer(scale, scale)
    return {"degree": d, "coef": coef.tolist(), "cov": cov.tolist(), "A_s": A_s, "tau_ref": tau_ref,
            "std_before": float(np.std(dA)), "std_after": std_after, "tau_span": span,
            "std_by_degree": [f[2] for f in fits]}


def correction(r, tau):
    """The firmware's correction dA(tau) = F(tau) - F(tau_ref) [V] of a fit ``r``."""
    c = np.asarray(r["coef"])
    dtau = np.asarray(tau, dtype=float) - r["tau_ref"]
    return _design(dtau, r["degree"])[:, 1:] @ c[1:]


def curve_sigma(r, tau):
    """1-sigma of ``correction`` at ``tau`` [V] from the coefficients' covariance."""
    dtau = np.asarray(tau, dtype=float) - r["tau_ref"]
    X = _design(dtau, r["degree"])[:, 1:]
    cov = np.asarray(r["cov"])[1:, 1:]
    return np.sqrt(np.einsum("ij,jk,ik->i", X, cov, X))


def poly_abs(r):
    """F in powers of tau, highest first, 5 coefficients (its constant is F(tau_ref) = 0)."""
    c = np.zeros(MAX_DEGREE + 1)
    c[1:r["degree"] + 1] = r["coef"][1:]                # sum c_k (tau - tau_ref)^k, k >= 1
    out = np.zeros(MAX_DEGREE + 1)                       # lowest first
    t0 = r["tau_ref"]
    from math import comb
    for k in range(1, MAX_DEGREE + 1):
        for j in range(k + 1):
            out[j] += c[k] * comb(k, j) * (-t0) ** (k - j)
    return out[::-1].tolist()
