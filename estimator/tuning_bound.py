"""How far any fixed tuning could take a filter's NEES on given units (issue 12's bar).

A unit's drive gives its EKF's errors and the covariances the EKF claimed.  Rescaling the
covariance's sigmas -- uniformly, or per block (horizontal / vertical position, velocity,
roll-pitch / yaw) -- shows what a filter retuned to claim those sigmas would score on the same
errors.  (A proxy: a retuned filter also weighs its measurements differently, which moves the
errors a little; the covariance's scale is what moves the NEES.)  ``best_scales`` searches the
block factors that give the worst of several units its best in-band fraction: if even that stays
below a bar, no single configuration meets the bar on every one of them.
"""
import numpy as np

from estimator import metrics

BLOCKS = ("horizontal position", "vertical position", "horizontal velocity", "vertical velocity",
          "roll/pitch", "yaw")
BLOCK_OF = (0, 0, 1, 2, 2, 3, 4, 4, 5)     # the 9 error components' (metrics.nav_error_vectors) blocks


def in_band(units, block_scale):
    """Each unit's fraction of epochs in the NEES band with every block's sigma times
    ``block_scale`` (6); ``units``: (err n x 9, P n x 9 x 9) per unit."""
    s = np.asarray(block_scale, dtype=float)[list(BLOCK_OF)]
    band = metrics.nees_band()
    return np.array([metrics.in_band_frac(metrics.nees_of(e, P, s), band) for e, P in units])


LIMITS = (0.25, 4.0)        # the sigma factors searched


def best_scales(units, seed=1, maxiter=100, popsize=25):
    """The block sigma factors (within ``LIMITS``) that maximise the worst unit's in-band fraction
    (differential evolution, deterministic; a search, so a lower bound of the best): (that
    fraction, the factors)."""
    from scipy.optimize import differential_evolution
    r = differential_evolution(lambda ls: -in_band(units, np.exp(ls)).min(), [(np.log(LIMITS[0]), np.log(LIMITS[1]))] * len(BLOCKS),
                               seed=seed, maxiter=maxiter, popsize=popsize, tol=1e-9, polish=False)
    return -r.fun, np.exp(r.x)
