"""Accelerometer temperature compensation (SPEC.md 4.1, thesis Tab. 7).

F(tau) is a 4th-order polynomial in the temperature-channel voltage tau [V]
giving the acceleration-channel voltage deviation [V].  The printed thesis
coefficients are ill-conditioned (terms ~ +-100 cancel to ~0.01), so the
correction is dA(tau) = F(tau) - F(tau_ref): zero at the reference
temperature, subtracted from the acceleration voltage before HSCA.  It is
evaluated re-expanded around tau_ref, by Horner in dtau = tau - tau_ref,
with the coefficients converted once in double: direct float32 evaluation
loses ~1e-5 V (~30 ug) to cancellation.
"""

# Thesis Tab. 7, highest power first: F(tau) = c4 tau^4 + c3 tau^3 + c2 tau^2 + c1 tau + c0
THESIS_POLY = (
    (-1098.0, 1401.0, -669.1, 141.8, -11.25),    # X
    (-8884.0, 11610.0, -5688.0, 1237.0, -100.9),  # Y
    (-4831.0, 6320.0, -3098.0, 674.6, -55.06),    # Z
)
TAU_REF_DEFAULT = 0.313   # [V] temperature-channel voltage at 40 degC (313.15 K * 1 mV/K)

# reexpand(THESIS_POLY[i], TAU_REF_DEFAULT), computed in double on a host and written out: a board
# computes in float32, where the expansion's cancellation (terms ~1e4 summing to ~1) costs up to
# 13 ug on y over a warm-up (measured in the float32 Cortex-M4F build, issue 17) -- so the firmware
# takes re-expanded coefficients, never expands on the chip (a test keeps these equal to the expansion)
THESIS_D = (
    (-1098.0, 26.304000000000087, 1.0192279999999982, 0.02951457599999685),
    (-8884.0, 487.23199999999997, -8.349575999998706, -1.1141881919998013),
    (-4831.0, 271.58799999999974, -3.249434000000292, 0.18736477200002355),
)


def reexpand(poly, tau_ref):
    """Coefficients (d4, d3, d2, d1) of F(tau_ref + x) - F(tau_ref), highest first.

    Taylor expansion in double: d_k = F^(k)(tau_ref) / k! -- a host's job (``THESIS_D``, the
    parameters files of ``tools/twin_params``): in float32 it loses ~1e-5 V.
    """
    n = len(poly) - 1
    # coefficients lowest first
    c = [float(poly[n - i]) for i in range(n + 1)]
    d = []
    for k in range(1, n + 1):
        s = 0.0
        for i in range(k, n + 1):
            s += c[i] * _binom(i, k) * tau_ref ** (i - k)
        d.append(s)
    d.reverse()   # highest first: d_n .. d_1
    return tuple(d)


def _binom(n, k):
    r = 1
    for i in range(k):
        r = r * (n - i) // (i + 1)
    return r


def delta_a(d, dtau):
    """dA [V] at dtau = tau - tau_ref [V] from re-expanded coefficients ``d``."""
    acc = 0.0
    for c in d:
        acc = (acc + c) * dtau
    return acc
