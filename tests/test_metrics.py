"""The NEES and the tuning bound (estimator/metrics.py, estimator/tuning_bound.py) on errors of known statistics."""
import math

import numpy as np

from estimator import metrics, tuning_bound
from mcu_twin.nav import earth

LAT, LON, H = math.radians(50.087), math.radians(14.421), 300.0


def _truth(n):
    t = np.arange(n, dtype=float) + 100.0
    return {"t": t, "lat_deg": np.full(n, math.degrees(LAT)), "lon_deg": np.full(n, math.degrees(LON)),
            "alt_m": np.full(n, H), "vel_ned_mps": np.zeros((n, 3)), "roll_deg": np.zeros(n),
            "pitch_deg": np.zeros(n), "yaw_deg": np.full(n, 30.0)}


def _est(truth, dn, P):
    """Estimates 'dn' [m] south of the truth (the error truth - estimate is +dn north)."""
    n = len(truth["t"])
    rm, _ = earth.radii(LAT)
    q = [math.cos(math.radians(15.0)), 0.0, 0.0, math.sin(math.radians(15.0))]     # yaw 30 deg
    return {"t": truth["t"], "lat": np.full(n, LAT - dn / (rm + H)), "lon": np.full(n, LON), "h": np.full(n, H),
            "vel_ned": np.zeros((n, 3)), "q_nb": np.tile(q, (n, 1)), "P": np.tile(P, (n, 1, 1))}


def test_error_vectors_and_nees_of_a_known_error():
    tr = _truth(20)
    P = np.diag([4.0] + [1.0] * 8)
    t, err, cov = metrics.nav_error_vectors(_est(tr, 1.5, P), tr, t_from=105.0)
    assert len(t) == 15 and t[0] == 105.0
    np.testing.assert_allclose(err[:, 0], 1.5, atol=1e-6)
    np.testing.assert_allclose(err[:, 1:], 0.0, atol=1e-7)
    vals, frac, band = metrics.nees(_est(tr, 1.5, P), tr, t_from=105.0)
    np.testing.assert_allclose(vals, 1.5 ** 2 / 4.0, rtol=1e-6)
    assert frac == 0.0 and band[0] < 9.0 < band[1]            # 0.56 is below the 9-dof band
    # a covariance claimed with every sigma halved: 4x the NEES
    np.testing.assert_allclose(metrics.nees_of(err, cov, [0.5] * 9), 4 * 1.5 ** 2 / 4.0, rtol=1e-6)


def _unit(rng, n, true_sigma, claimed_sigma):
    err = rng.normal(0.0, 1.0, (n, 9)) * np.asarray(true_sigma)
    return err, np.tile(np.diag(np.asarray(claimed_sigma, dtype=float) ** 2), (n, 1, 1))


def test_a_consistent_unit_is_in_band_about_95_percent():
    rng = np.random.default_rng(3)
    err, P = _unit(rng, 4000, [1.0] * 9, [1.0] * 9)
    f = tuning_bound.in_band([(err, P)], [1.0] * 6)[0]
    assert 0.93 < f < 0.97


def test_the_bound_finds_a_cautious_unit_s_factor_and_the_conflict_of_two_units():
    rng = np.random.default_rng(4)
    cautious = _unit(rng, 400, [0.5] * 9, [1.0] * 9)         # claims twice its errors
    bold = _unit(rng, 400, [1.0] * 9, [0.5] * 9)             # claims half of them
    assert tuning_bound.in_band([cautious], [1.0] * 6)[0] < 0.5
    f, sc = tuning_bound.best_scales([cautious], maxiter=15, popsize=8)
    # found: its sigmas ~0.5x (over the nine components: a one-dof block barely moves the NEES)
    assert f > 0.9 and 0.35 < np.exp(np.mean(np.log(sc[list(tuning_bound.BLOCK_OF)]))) < 0.75, sc
    # no one set of factors serves a unit claiming 2x and one claiming 0.5x its errors
    worst, sc2 = tuning_bound.best_scales([cautious, bold], maxiter=15, popsize=8)
    assert worst < 0.5, (worst, sc2)
