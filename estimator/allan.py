"""Allan deviation and the noise parameters read from it (SPEC 4.3, thesis Tab. 3, IEEE Std 952).

``adev(y, rate)``: the overlapping Allan deviation of rate samples ``y`` (a gyro's [deg/s], an
accelerometer's [g]) at ``rate`` [Hz], from the integrated signal x (x_k = sum y / rate):

    AVAR(tau) = sum_i (x_{i+2m} - 2 x_{i+m} + x_i)^2 / (2 tau^2 (n - 2m)),   tau = m / rate,

at cluster sizes m = 1, 2, 4, ... up to n/9 (SPEC 4.3: the relative error of a point,
1 / sqrt(2 (n/m - 1)), stays < 25 %), with that error as the 1-sigma band of each point.

``noise_parameters(tau, sigma, err)``: the five IEEE 952 terms, which add in variance,

    sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2,

fitted at once (non-negative least squares on the variances, each point weighted by its
error), so each term is read where its slope (-1, -1/2, 0, +1/2, +1) dominates without the
others leaking into it: Q = sigma(sqrt 3) of the -1 line, N = sigma(1) of the -1/2 line, B =
plateau / 0.664, K = sigma(3) of the +1/2 line, R = sigma(sqrt 2) of the +1 line.  ``datasheet``
turns them into the units datasheets use (deg/sqrt(h), deg/h, m/s/sqrt(h), ug ...).
"""
import math

import numpy as np
from scipy.optimize import nnls

B_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)     # 0.664: the flicker plateau over B
G0 = 9.80665
TERMS = ("Q", "N", "B", "K", "R")


class AllanError(ValueError):
    """Data an Allan analysis cannot use (too short, not finite, no rate); one line."""


def adev(y, rate, max_fraction=1.0 / 9.0):
    """``(tau [s], sigma, err)``: overlapping Allan deviation at octave cluster sizes up to
    ``max_fraction`` of the record, and each point's relative 1-sigma error."""
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise AllanError("Allan deviation of one signal at a time")
    if not np.all(np.isfinite(y)):
        raise AllanError(f"{int(np.sum(~np.isfinite(y)))} samples are not finite (NaN or inf)")
    if not rate > 0:
        raise AllanError(f"the sample rate must be > 0 Hz, not {rate}")
    n = len(y)
    if n < 18:
        raise AllanError(f"{n} samples: an Allan deviation needs at least 18 (m <= n/9 for m = 1, 2)")
    x = np.concatenate([[0.0], np.cumsum(y - y.mean())]) / rate     # the integral; the mean out for precision
    ms = []
    m = 1
    while m <= n * max_fraction:
        ms.append(m)
        m *= 2
    tau = np.array(ms, dtype=float) / rate
    sig = np.empty(len(ms))
    for k, m in enumerate(ms):
        d = x[2 * m:] - 2.0 * x[m:-m] + x[:-2 * m]
        sig[k] = math.sqrt(np.dot(d, d) / (2.0 * (m / rate) ** 2 * len(d)))
    err = 1.0 / np.sqrt(2.0 * (n / np.array(ms, dtype=float) - 1.0))
    return tau, sig, err


def _basis(tau):
    return np.column_stack([3.0 / tau ** 2, 1.0 / tau, np.full_like(tau, B_FACTOR ** 2), tau / 3.0, tau ** 2 / 2.0])


def noise_parameters(tau, sigma, err, terms=TERMS):
    """{"Q", "N", "B", "K", "R"} in the input's units (Q [u s], N [u/sqrt(s)], B [u], K [u/sqrt(s)^3]
    i.e. [u/s/sqrt(s)^-1], R [u/s]) fitted at once; a term not in ``terms`` is held at 0."""
    tau, sigma, err = (np.asarray(v, dtype=float) for v in (tau, sigma, err))
    A = _basis(tau)
    use = [TERMS.index(t) for t in terms]
    w = 1.0 / (sigma ** 2 * np.maximum(err, 1e-6))           # each variance by its own uncertainty
    c, _ = nnls(A[:, use] * w[:, None], sigma ** 2 * w)
    coef = np.zeros(5)
    coef[use] = c
    return dict(zip(TERMS, np.sqrt(coef).tolist()))


def model(tau, p):
    """The fitted sigma(tau) of parameters ``p`` (and each term's own line: a dict)."""
    tau = np.asarray(tau, dtype=float)
    parts = _basis(tau) * np.array([p[t] ** 2 for t in TERMS])
    return np.sqrt(parts.sum(axis=1)), {t: np.sqrt(parts[:, i]) for i, t in enumerate(TERMS)}


def datasheet(p, unit):
    """The parameters in datasheet units, keyed with the unit: ``unit`` "deg/s" (a gyro), "g" or
    "m/s^2" (an accelerometer); anything else: SI only."""
    if unit in ("deg/s", "dps"):
        return {"quantization_deg": p["Q"], "arw_deg_sqrt_h": p["N"] * 60.0, "bias_instability_deg_h": p["B"] * 3600.0,
                "rrw_deg_h_sqrt_h": p["K"] * 3600.0 * 60.0, "rate_ramp_deg_h2": p["R"] * 3600.0 ** 2}
    if unit in ("g", "m/s^2"):
        k = 1.0 if unit == "m/s^2" else G0                     # to m/s^2
        return {"quantization_mps": p["Q"] * k, "vrw_mps_sqrt_h": p["N"] * k * 60.0,
                "bias_instability_ug": p["B"] * k / G0 * 1e6, "rrw_mps_h_sqrt_h": p["K"] * k * 3600.0 * 60.0,
                "rate_ramp_mps_h2": p["R"] * k * 3600.0 ** 2}
    return {}


def analyse(y, rate, unit="", tau_min=0.0):
    """One signal: the curve, the parameters fitted on the clusters of ``tau_min`` [s] and up
    (a filtered signal's shortest ones are left out), in its units and in datasheet units."""
    tau, sig, err = adev(y, rate)
    use = tau >= tau_min
    if use.sum() < 3:
        raise AllanError(f"{int(use.sum())} cluster sizes of {tau_min:g} s and up: too short a record to fit")
    p = noise_parameters(tau[use], sig[use], err[use])
    out = dict(p)
    out.update(datasheet(p, unit))
    out.update({"unit": unit, "rate_hz": float(rate), "samples": int(len(y)), "duration_s": len(y) / float(rate),
                "tau_min_s": float(tau_min),
                "tau_s": tau.tolist(), "adev": sig.tolist(), "adev_rel_err": err.tolist()})
    return out
