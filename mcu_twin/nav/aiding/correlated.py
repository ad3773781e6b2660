"""A measurement error correlated in time, taken at a fixed cadence: how much less each sample weighs.

A first-order Markov error of time constant ``tc_s`` sampled every ``step_s`` is averaged by the
filter as if each sample's variance were ``(1 + rho) / (1 - rho)`` times larger, ``rho =
exp(-step_s / tc_s)`` (docs/ekf.md: the GPS fix's fast error, the car's constraint, the
standstill)."""
import math


def variance_factor(step_s, tc_s):
    """(1 + rho) / (1 - rho), rho = exp(-step_s / tc_s); 1 for ``tc_s`` <= 0 (a white error)."""
    rho = math.exp(-step_s / tc_s) if tc_s > 0 else 0.0
    return (1.0 + rho) / (1.0 - rho)
