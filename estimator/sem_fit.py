"""The sensor error model fitted to a multi-position static dataset (SPEC 4.2, thesis Tab. 8/9).

u = T S (y - b), S = diag(S_x, S_y, S_z), T = [[1, 0, 0], [a_xy, 1, 0], [a_zx, a_zy, 1]]: the
calibrated output of raw means ``y`` (one row per orientation).  At rest |u| is the known
magnitude ``G`` (gravity [g] at the site for accelerometers, the Earth rate [deg/s] for gyros),
so the nine parameters minimise sum w (|u_k| - G)^2:

* start: the axis-aligned ellipsoid through the points (a linear least-squares problem in
  S_i^2 and S_i^2 b_i: the "sphere fit"), no cross-axis terms;
* then Levenberg-Marquardt on the magnitude residuals (scipy ``least_squares``), each position
  weighted by the square root of its sample count (its mean's noise falls as 1/sqrt(n));
* uncertainties: the covariance s^2 (J^T W J)^-1 at the solution, s^2 the weighted residual
  variance per degree of freedom (n - 9) -- so they include whatever scatter the data has.

A set that cannot determine the nine (too few positions, directions in a plane, NaNs) raises
``FitError`` saying which.
"""
import numpy as np
from scipy.optimize import least_squares

NAMES = ("S_x", "S_y", "S_z", "b_x", "b_y", "b_z", "a_xy", "a_zx", "a_zy")
MIN_POSITIONS = 12


class FitError(ValueError):
    """Data the fit cannot use; one line."""


def model(p, y):
    """u (n x 3) of raw ``y`` under parameters ``p`` (the nine of ``NAMES``)."""
    S, b, a = p[0:3], p[3:6], p[6:9]
    d = (np.asarray(y) - b) * S
    return np.column_stack([d[:, 0], a[0] * d[:, 0] + d[:, 1], a[1] * d[:, 0] + a[2] * d[:, 1] + d[:, 2]])


def ts_matrix(p):
    """The 3x3 T S of parameters ``p``."""
    S, a = p[0:3], p[6:9]
    T = np.array([[1.0, 0.0, 0.0], [a[0], 1.0, 0.0], [a[1], a[2], 1.0]])
    return T @ np.diag(S)


def check(y, n=None, min_rows=MIN_POSITIONS, what="positions", hint=" (the thesis used 160)"):
    """``y`` as an (n x 3) array, or ``FitError`` for rows that are not three finite numbers, fewer
    than ``min_rows`` of them, or directions near a plane or a line."""
    y = np.asarray(y, dtype=float)
    if y.ndim != 2 or y.shape[1] != 3:
        raise FitError(f"{what} need three axes (x, y, z) per row")
    if not np.all(np.isfinite(y)):
        raise FitError(f"{int(np.sum(~np.isfinite(y).all(axis=1)))} {what} have values that are not finite")
    if len(y) < min_rows:
        raise FitError(f"{len(y)} {what}: the nine parameters need at least {min_rows}{hint}")
    if n is not None and (np.any(~np.isfinite(n)) or np.any(np.asarray(n) <= 0)):
        raise FitError("the sample counts n must be positive numbers")
    u = y - y.mean(axis=0)
    w = np.linalg.svd(u / max(np.abs(u).max(), 1e-300), compute_uv=False)
    if w[-1] < 0.05 * w[0]:
        raise FitError(f"degenerate geometry: the {what}' directions lie near a plane or a line "
                       "(turn the unit through orientations on all three axes)")
    return y


def sphere_start(y, G):
    """Scale and bias of the axis-aligned ellipsoid through ``y`` with radius ``G``."""
    A = np.column_stack([y ** 2, y])
    c, *_ = np.linalg.lstsq(A, np.ones(len(y)), rcond=None)
    a, lin = c[:3], c[3:]
    if np.any(a <= 0):
        raise FitError("degenerate geometry: no ellipsoid fits the positions (are they static means?)")
    b = -lin / (2.0 * a)
    k = 1.0 + np.sum(a * b ** 2)
    return np.sqrt(a / k) * G, b


def covariance(J, r, what):
    """s^2 (J^T J)^-1 of a least-squares solution (Jacobian ``J`` of the weighted residuals ``r``),
    s^2 the residual variance per degree of freedom."""
    dof = J.shape[0] - J.shape[1]
    s2 = float(np.sum(r ** 2) / dof) if dof > 0 else float("nan")
    try:
        return s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        raise FitError(f"degenerate geometry: the parameters are not determined by these {what}")


def fit(y, G, n=None):
    """The nine parameters, their 1-sigma uncertainties, RMSE of |y| - G before and of |u| - G after."""
    y = check(y, n)
    w = np.sqrt(np.asarray(n, dtype=float) / np.mean(n)) if n is not None else np.ones(len(y))
    S0, b0 = sphere_start(y, G)
    p0 = np.concatenate([S0, b0, np.zeros(3)])

    def resid(p):
        return w * (np.linalg.norm(model(p, y), axis=1) - G)
    scale = np.concatenate([np.abs(S0), np.full(3, max(G, 1e-12)), np.full(3, 1e-3)])
    sol = least_squares(resid, p0, x_scale=scale, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    p = sol.x
    r = np.linalg.norm(model(p, y), axis=1) - G
    sigma = np.sqrt(np.maximum(np.diag(covariance(sol.jac, w * r, "positions")), 0.0))
    before = float(np.sqrt(np.mean((np.linalg.norm(y, axis=1) - G) ** 2)))
    after = float(np.sqrt(np.mean(r ** 2)))
    return p, sigma, before, after
