"""Navigation errors against truth: RMSE, maxima, NEES (the keys of DESIGN.md 4).

Errors are computed over t >= ``t_from`` (90 s: the filter starts at 60 s, 30 s to settle).
``log`` is a dict of arrays keyed by the info-message field names (time[ms], LAT[deg], ...);
``truth`` the dict of truth.mat.
"""
import math

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from mcu_twin.nav import earth

T_FROM = 90.0           # [s] errors are scored from here (the filter starts at 60 s, 30 s to settle)


def _interp(truth, key, t):
    return np.interp(t, truth["t"], truth[key])


def nav_errors(log, truth):
    """Per-sample errors: t, north/east/down [m], velocity NED [m/s], roll/pitch/yaw [deg]."""
    t = np.asarray(log["time[ms]"], dtype=float) / 1000.0
    lat0 = math.radians(float(np.mean(truth["lat_deg"])))
    rm, rn = earth.radii(lat0)
    dn = np.radians(np.asarray(log["LAT[deg]"]) - _interp(truth, "lat_deg", t)) * rm
    de = np.radians(np.asarray(log["LON[deg]"]) - _interp(truth, "lon_deg", t)) * rn * math.cos(lat0)
    dd = -(np.asarray(log["ALT[m]"]) - _interp(truth, "alt_m", t))
    vt = np.stack([np.interp(t, truth["t"], truth["vel_ned_mps"][:, k]) for k in range(3)], axis=1)
    dv = np.stack([log["SPEEDx[m/s]"], log["SPEEDy[m/s]"], log["SPEEDz[m/s]"]], axis=1) - vt
    att = {}
    for name, key in (("roll", "roll_deg"), ("pitch", "pitch_deg"), ("yaw", "yaw_deg")):
        ref = np.degrees(np.interp(t, truth["t"], np.unwrap(np.radians(truth[key]))))
        att[name] = (np.asarray(log[name.upper() + "[deg]"]) - ref + 180.0) % 360.0 - 180.0
    return {"t": t, "n": dn, "e": de, "d": dd, "v": dv, **att}


def report(log, truth, t_from=T_FROM, errors=None):
    """The DESIGN.md 4 metrics (``errors``: ``nav_errors(log, truth)`` if already computed)."""
    e = errors if errors is not None else nav_errors(log, truth)
    s = e["t"] >= t_from
    rms = lambda x: float(np.sqrt(np.mean(np.square(x[s]))))     # noqa: E731
    h = np.hypot(e["n"], e["e"])
    return {"pos_h_rmse_m": rms(h), "pos_v_rmse_m": rms(e["d"]),
            "vel_rmse_mps": float(np.sqrt(np.mean(np.sum(e["v"][s] ** 2, axis=1)))),
            "roll_rmse_deg": rms(e["roll"]), "pitch_rmse_deg": rms(e["pitch"]), "yaw_rmse_deg": rms(e["yaw"]),
            "pos_h_max_m": float(h[s].max())}


def raw_gps(fix_errors, t_from=T_FROM):
    """The receiver's own accuracy: RMSE of its fixes against the antenna's true position, from the
    (t, dN, dE, dD) errors the world logged (outages excluded: no fix there)."""
    e = np.asarray(fix_errors, dtype=float).reshape(-1, 4)
    e = e[e[:, 0] >= t_from]
    if not len(e):
        return {}
    return {"gps_raw_h_rmse_m": float(np.sqrt(np.mean(e[:, 1] ** 2 + e[:, 2] ** 2))),
            "gps_raw_v_rmse_m": float(np.sqrt(np.mean(e[:, 3] ** 2))), "gps_raw_fixes": int(len(e))}


def aiding_report(log, truth, windows, t_from=T_FROM, errors=None):
    """Beside the navigation: the magnetometer-only heading error (its tilt-compensated heading +
    the unit's declination, MAG_HEADING, against the true yaw), and what a GPS-free window
    (``windows["tunnel"]`` = (t0, duration)) added: the largest horizontal drift over it from the
    error at its start, |e(t) - e(t0)|, up to 5 s after it."""
    out = {}
    e = errors if errors is not None else nav_errors(log, truth)
    s = e["t"] >= t_from
    if "MAG_HEADING[deg]" in log:
        t = e["t"]
        ref = np.degrees(np.interp(t, truth["t"], np.unwrap(np.radians(truth["yaw_deg"]))))
        d = (np.asarray(log["MAG_HEADING[deg]"]) - ref + 180.0) % 360.0 - 180.0
        out["mag_heading_rmse_deg"] = float(np.sqrt(np.mean(d[s] ** 2)))
    if windows and "tunnel" in windows:
        t0, dur = windows["tunnel"]
        w = (e["t"] >= t0) & (e["t"] <= t0 + dur + 5.0)
        if w.any() and e["t"][-1] > t0 + dur:
            i0 = int(np.argmax(w))
            dn, de = e["n"][w] - e["n"][i0], e["e"][w] - e["e"][i0]
            out["tunnel_drift_m"] = float(np.hypot(dn, de).max())
            out["tunnel_entry_error_m"] = float(np.hypot(e["n"][i0], e["e"][i0]))
    return out


def nav_error_vectors(est, truth, t_from=T_FROM):
    """The (position, velocity, attitude) error of each estimate at t >= ``t_from`` and its 9x9
    covariance: ``t`` (n) [s], ``err`` (n x 9: position NED [m], velocity NED [m/s], attitude error
    [rad]), ``P`` (n x 9 x 9).

    ``est``: arrays ``t`` [s], ``lat``, ``lon`` [rad], ``h`` [m], ``vel_ned`` (n x 3), ``q_nb``
    (n x 4, w x y z), ``P`` (n x 9 x 9, the same layout); attitude error phi with
    C_true = (I + [phi x]) C_est (docs/ekf.md).  The error is truth - estimate.
    """
    ts, errs, covs = [], [], []
    unwrapped = {k: np.unwrap(np.radians(truth[k])) for k in ("yaw_deg", "pitch_deg", "roll_deg")}   # once, not per sample
    for i in range(len(est["t"])):
        t, lat, lon, h = (float(est[k][i]) for k in ("t", "lat", "lon", "h"))
        if t < t_from:
            continue
        v, q = est["vel_ned"][i], est["q_nb"][i]
        rm, rn = earth.radii(lat)
        dp = [(math.radians(_interp(truth, "lat_deg", t)) - lat) * (rm + h),
              (math.radians(_interp(truth, "lon_deg", t)) - lon) * (rn + h) * math.cos(lat),
              -(_interp(truth, "alt_m", t) - h)]
        dv = [np.interp(t, truth["t"], truth["vel_ned_mps"][:, k]) - v[k] for k in range(3)]
        eul = [np.interp(t, truth["t"], unwrapped[k]) for k in ("yaw_deg", "pitch_deg", "roll_deg")]
        c_t = Rotation.from_euler("ZYX", eul).as_matrix()
        c_e = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        phi = Rotation.from_matrix(c_t @ c_e.T).as_rotvec()
        ts.append(t)
        errs.append(dp + dv + list(phi))
        covs.append(est["P"][i])
    return (np.array(ts, dtype=float), np.array(errs, dtype=float).reshape(-1, 9),
            np.array(covs, dtype=float).reshape(-1, 9, 9))


def nees_band(dof=9, prob=0.95):
    """The two-sided ``prob`` chi-square band of a NEES with ``dof`` degrees of freedom."""
    return float(chi2.ppf((1 - prob) / 2, dof)), float(chi2.ppf(1 - (1 - prob) / 2, dof))


def nees_of(err, P, sigma_scale=None):
    """NEES of each error vector (n x 9) under its covariance (n x 9 x 9); ``sigma_scale`` (9):
    the covariance as if each component's sigma were that factor times the estimator's
    (P_ij s_i s_j) -- what a retuned filter of the same errors would claim."""
    if sigma_scale is not None:
        s = np.asarray(sigma_scale, dtype=float)
        P = P * np.outer(s, s)[None, :, :]
    if not len(err):
        return np.zeros(0)
    return np.einsum("ni,ni->n", err, np.linalg.solve(P, err[..., None])[..., 0])


def nees(est, truth, t_from=T_FROM, prob=0.95):
    """NEES of (position, velocity, attitude) errors under the estimator's own 9x9 covariance
    (``nav_error_vectors``).  Returns the values and the fraction inside the two-sided ``prob``
    chi-square band with 9 degrees of freedom, and the band."""
    _, err, P = nav_error_vectors(est, truth, t_from)
    vals = nees_of(err, P)
    band = nees_band(9, prob)
    return vals, in_band_frac(vals, band), band


def in_band_frac(vals, band):
    """The fraction of NEES values inside ``band`` (lo, hi); NaN for none."""
    vals = np.asarray(vals)
    return float(np.mean((vals >= band[0]) & (vals <= band[1]))) if len(vals) else float("nan")


def load_truth(path):
    """truth.mat (DESIGN.md 4) -> dict of arrays: ``t`` [s], ``lat_deg``, ``lon_deg``, ``alt_m``,
    ``vel_ned_mps`` (n x 3), ``roll_deg``, ``pitch_deg``, ``yaw_deg``."""
    import scipy.io
    m = scipy.io.loadmat(path)
    out = {}
    for k in ("t", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg"):
        if k not in m:
            raise ValueError("%s: not a truth file (no %r)" % (path, k))
        out[k] = np.asarray(m[k], dtype=float).ravel()
    out["vel_ned_mps"] = np.asarray(m["vel_ned_mps"], dtype=float).reshape(-1, 3)
    return out


def as_truth(log):
    """A log (its time, position, velocity, attitude fields) in truth.mat's keys: to score one
    estimate against another (no truth: the EKF against the smoother)."""
    return {"t": np.asarray(log["time[ms]"], dtype=float) / 1000.0, "lat_deg": np.asarray(log["LAT[deg]"]),
            "lon_deg": np.asarray(log["LON[deg]"]), "alt_m": np.asarray(log["ALT[m]"]),
            "vel_ned_mps": np.stack([np.asarray(log[k]) for k in ("SPEEDx[m/s]", "SPEEDy[m/s]", "SPEEDz[m/s]")], axis=1),
            "roll_deg": np.asarray(log["ROLL[deg]"]), "pitch_deg": np.asarray(log["PITCH[deg]"]),
            "yaw_deg": np.asarray(log["YAW[deg]"])}
