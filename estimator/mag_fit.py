"""The magnetometer's hard- and soft-iron calibration (issue 16): an ellipsoid fit constrained to
the local field magnitude.

Model: raw y = A m + b + n, m the Earth's field in the sensor's axes, b the hard iron [mGauss],
A the soft iron.  Correction m = W (y - b) with W symmetric: a magnitude-only fit determines W
up to a rotation, and the symmetric choice leaves that rotation (the mounting, any
non-symmetric part of A) to the heading-error state of the filter -- with a symmetric A it is
A^-1 exactly.  |W (y_i - b)| = F, F the field magnitude of a magnetic model at the site (WMM):

* start: the algebraic ellipsoid y^T Q y + u^T y = 1 (linear least squares in its 9
  coefficients), centre b = -Q^-1 u / 2, W = F (Q / k)^(1/2) with k = 1 + b^T Q b;
* then Levenberg-Marquardt (scipy ``least_squares``) on r_i = |W (y_i - b)| - F in the nine
  parameters of ``NAMES``; uncertainties s^2 (J^T J)^-1 (``sem_fit.covariance``).

The model's F differs from the site's true field by the model's error and the local anomaly
(~0.1-1 %): that scales W as a whole and moves no heading.  ``heading_errors`` turns the result
into what a navigator needs: the heading error over a level full turn at the site's inclination
of the raw field (the distortion the fit found) and what the fit leaves (its uncertainty and
the residual scatter).
"""
import math

import numpy as np
from scipy.optimize import least_squares

from estimator.sem_fit import FitError, check, covariance
from mcu_twin.nav.attitude import heading_of

NAMES = ("b_x", "b_y", "b_z", "W_xx", "W_yy", "W_zz", "W_xy", "W_xz", "W_yz")
MIN_SAMPLES = 50
OUTLIER_SIGMA = 5.0         # residuals beyond this many robust sigmas are not the unit's field
MAX_SAMPLES = 20000         # evenly thinned to this many (the fit's cost; 20 000 determine it to << 1 mGauss)


def w_matrix(p):
    """The symmetric 3x3 W of parameters ``p``."""
    return np.array([[p[3], p[6], p[7]], [p[6], p[4], p[8]], [p[7], p[8], p[5]]])


def corrected(p, y):
    """W (y - b) (n x 3) of raw ``y`` under parameters ``p``."""
    return (np.asarray(y) - p[0:3]) @ w_matrix(p).T


def ellipsoid_start(y, F):
    """Parameters of the algebraic ellipsoid through ``y``, scaled to radius ``F``."""
    x, yy, z = y[:, 0], y[:, 1], y[:, 2]
    A = np.column_stack([x * x, yy * yy, z * z, 2 * x * yy, 2 * x * z, 2 * yy * z, x, yy, z])
    s = np.abs(y).max()
    scale = np.array([s * s] * 6 + [s] * 3)
    c, *_ = np.linalg.lstsq(A / scale, np.ones(len(y)), rcond=None)
    c = c / scale
    Q = np.array([[c[0], c[3], c[4]], [c[3], c[1], c[5]], [c[4], c[5], c[2]]])
    ev, V = np.linalg.eigh(Q)
    if np.any(ev <= 0):
        raise FitError("the samples do not lie on an ellipsoid (a field that changed during the record, "
                       "or too little turning)")
    b = -np.linalg.solve(Q, c[6:9]) / 2.0
    k = 1.0 + b @ Q @ b
    W = F * (V * np.sqrt(ev / k)) @ V.T
    return np.array([b[0], b[1], b[2], W[0, 0], W[1, 1], W[2, 2], W[0, 1], W[0, 2], W[1, 2]])


def thin(y, n_max=MAX_SAMPLES):
    """At most ``n_max`` rows of ``y``, evenly spread over the record."""
    if len(y) <= n_max:
        return y
    return y[np.linspace(0, len(y) - 1, n_max).round().astype(int)]


def fit(y, F):
    """(parameters, their 1-sigma, covariance, RMSE of |y| - F before, of |W (y - b)| - F after,
    samples used, samples dropped).  Samples off the ellipsoid by more than ``OUTLIER_SIGMA``
    robust sigmas (a passing car, a bridge: the field itself changed) are dropped once and the
    fit repeated."""
    y = thin(check(y, None, MIN_SAMPLES, "samples", " (turn the unit through many orientations)"))
    n_all = len(y)
    p = ellipsoid_start(y, F)
    for attempt in (0, 1):
        def resid(q):
            return np.linalg.norm(corrected(q, y), axis=1) - F
        scale = np.concatenate([np.full(3, F * 0.01), np.full(6, 1e-2)])
        sol = least_squares(resid, p, x_scale=scale, xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=500)
        p = sol.x
        r = resid(p)
        if attempt:
            break
        robust = 1.4826 * float(np.median(np.abs(r - np.median(r))))
        keep = np.abs(r) <= OUTLIER_SIGMA * robust
        if keep.all() or keep.sum() < MIN_SAMPLES:
            break
        y = y[keep]
    cov = covariance(sol.jac, r, "samples")
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
    before = float(np.sqrt(np.mean((np.linalg.norm(y, axis=1) - F) ** 2)))
    after = float(np.sqrt(np.mean(r ** 2)))
    return p, sigma, cov, before, after, len(y), n_all - len(y)


def level_turn_field(F, inclination_deg, n=72):
    """The Earth's field in the body axes of a level unit at ``n`` headings [rad] over a full turn:
    (headings, n x 3 [F's unit])."""
    psi = np.arange(n) * (2.0 * math.pi / n)
    inc = math.radians(inclination_deg)
    H, Z = F * math.cos(inc), F * math.sin(inc)
    return psi, np.column_stack([H * np.cos(psi), -H * np.sin(psi), np.full(n, Z)])


def _wrap_deg(d):
    return (d + 180.0) % 360.0 - 180.0


def heading_errors(p, cov, rmse_after, F, inclination_deg, draws=400, seed=0):
    """Heading errors [deg] over a level full turn: ``before`` (RMS, max) of the raw field under the
    distortion the fit found, ``after`` (RMS, max) of the corrected field -- the fit's uncertainty
    (parameters drawn from ``cov``) and the residual scatter (``rmse_after`` / H) together."""
    psi, m_b = level_turn_field(F, inclination_deg)
    W = w_matrix(p)
    raw = m_b @ np.linalg.inv(W).T + p[0:3]
    head = lambda m: np.array([heading_of(v, 0.0, 0.0) for v in m])          # noqa: E731
    before = _wrap_deg(np.degrees(head(raw) - psi))
    rng = np.random.default_rng(seed)
    L = np.linalg.cholesky(cov + 1e-30 * np.eye(len(p)))
    errs = []
    for _ in range(draws):
        q = p + L @ rng.normal(size=len(p))
        errs.append(_wrap_deg(np.degrees(head(corrected(q, raw)) - psi)))
    errs = np.array(errs)
    H = F * math.cos(math.radians(inclination_deg))
    resid_deg = math.degrees(rmse_after / H)
    rms_after = math.sqrt(float(np.mean(errs ** 2)) + resid_deg ** 2)
    return {"before_rms_deg": float(np.sqrt(np.mean(before ** 2))), "before_max_deg": float(np.abs(before).max()),
            "after_rms_deg": rms_after, "after_max_deg": float(np.abs(errs).max()) + 2.0 * resid_deg}
