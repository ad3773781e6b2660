"""Measurement models of the EKF that need more than a line: the predicted value and H (docs/ekf.md).

Each takes the nominal state (``mechanisation.Mechanisation``) and returns the innovation z and
the sparse row of H (indices into the error state of ``nav.covariance``, values); the filter
(``nav.ekf``) does the update.
"""
import math
from array import array

from mcu_twin.nav import covariance
from mcu_twin.nav.attitude import level, quat_to_dcm
from mcu_twin.nav.covariance import IBM
from mcu_twin.nav.mechanisation import IA, IV

try:                                    # a Cortex-M4F board: the rows on its FPU (measurements_thumb)
    from mcu_twin.nav.measurements_thumb import nhc_row as _nhc_row
    from mcu_twin.nav.angles_thumb import MODE_DCM, W_LEN, angles as _angles
    from mcu_twin.dsp.scale_thumb import table as _table
    from mcu_twin.nav.output import EULER_K_WORDS
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _nhc_row = None

NHC_H = (IV, IV + 1, IV + 2, IA, IA + 1, IA + 2, IBM, IBM + 1)     # the car's constraint's row: dv, phi, the mounting


def mag_heading(nav, m_b, declination):
    """The heading of the field ``m_b`` (body) through the *estimated* tilt, + ``declination``
    [rad], less the estimated yaw: (z, H on the three attitude errors).

    z = psi_m(m_b, C) - psi(C).  Tilt errors reach psi_m amplified by ~tan(inclination), so H is
    the derivative of z with respect to all three attitude errors -- analytic (docs/ekf.md): with
    the field in NED taken from the measurement (m_n = C m_b), the body field the true attitude
    implies is m_b(phi) = C^T (I - [phi x]) m_n = m_b + C^T [m_n x] phi, so with g = d psi_m / d m_b
    (the heading of the levelled field, ``attitude.level``) H = g C^T [m_n x] = (C g) x m_n.  (Until issue 17
    central differences over six headings: 5.8 KB of float objects and ~155 k instructions on the
    float32 board, whose 1e-5 rad steps its float32 headings resolved to ~0.3 %.)"""
    c = quat_to_dcm(nav.q)
    r, p_, y = nav.euler()
    sr, cr, sp, cp = math.sin(r), math.cos(r), math.sin(p_), math.cos(p_)
    x0, x1, x2 = m_b[0], m_b[1], m_b[2]
    n, e = level(m_b, sr, cr, sp, cp)           # the levelled field: forward, right
    z0 = math.atan2(-e, n) + declination - y
    z0 = math.atan2(math.sin(z0), math.cos(z0))
    # g = d atan2(-e, n) / d m_b = (e dn - n de) / (n^2 + e^2); dn = (cp, sr sp, cr sp), de = (0, cr, -sr)
    k = 1.0 / (n * n + e * e)
    g0, g1, g2 = e * cp * k, (e * sr * sp - n * cr) * k, (e * cr * sp + n * sr) * k
    u0 = c[0][0] * g0 + c[0][1] * g1 + c[0][2] * g2         # C g
    u1 = c[1][0] * g0 + c[1][1] * g1 + c[1][2] * g2
    u2 = c[2][0] * g0 + c[2][1] * g1 + c[2][2] * g2
    m0 = c[0][0] * x0 + c[0][1] * x1 + c[0][2] * x2         # m_n = C m_b
    m1 = c[1][0] * x0 + c[1][1] * x1 + c[1][2] * x2
    m2 = c[2][0] * x0 + c[2][1] * x1 + c[2][2] * x2
    return z0, [u1 * m2 - u2 * m1, u2 * m0 - u0 * m2, u0 * m1 - u1 * m0]


def lever_velocity(c, l, w_b):
    """The antenna's velocity relative to the IMU, C_nb (w x l), north and east [m/s]: ``c`` C_nb
    (rows), ``l`` the lever arm (body) [m], ``w_b`` the body rate less the bias [rad/s]."""
    wl = (w_b[1] * l[2] - w_b[2] * l[1], w_b[2] * l[0] - w_b[0] * l[2], w_b[0] * l[1] - w_b[1] * l[0])
    return (c[0][0] * wl[0] + c[0][1] * wl[1] + c[0][2] * wl[2],
            c[1][0] * wl[0] + c[1][1] * wl[1] + c[1][2] * wl[2])


def nhc(nav, mount, k):
    """The vehicle's velocity across (``k`` = 1) or up (``k`` = 2) in its own frame is zero:
    (z, H indices, H values).

    v_b = C_bn v_n; the vehicle frame is the body turned by the mounting mu = (0, pitch, yaw)
    (``mount`` [rad], estimated): v_v = v_b - mu x v_b.  With C_true = (I + [phi x]) C and
    mu_true = mu + d_mu: d(v_v) = M C_bn dv + M C_bn [v_n x] phi + [v_b x] d_mu (M = I - [mu x]),
    so H = [(M C_bn) row k on dv, (M C_bn [v_n x]) row k on phi, ([v_b x]) row k on (pitch, yaw)]."""
    c = quat_to_dcm(nav.q)                      # C_nb: C_bn row j is column j of C_nb
    v = nav.v
    vb = [c[0][i] * v[0] + c[1][i] * v[1] + c[2][i] * v[2] for i in range(3)]
    mp, my = mount
    # row k of M = I - [mu x], mu = (0, mp, my): row 1 (-my, 1, 0), row 2 (mp, 0, 1)
    m = (-my, 1.0, 0.0) if k == 1 else (mp, 0.0, 1.0)
    pred = m[0] * vb[0] + m[1] * vb[1] + m[2] * vb[2]
    # H on dv: row k of M C_bn; on phi: row k of M C_bn [v x] = (that row) x v
    cb = [m[0] * c[i][0] + m[1] * c[i][1] + m[2] * c[i][2] for i in range(3)]
    hphi = (cb[1] * v[2] - cb[2] * v[1], cb[2] * v[0] - cb[0] * v[2], cb[0] * v[1] - cb[1] * v[0])
    if k == 1:                                  # [v_b x] row 1 = (v_b3, 0, -v_b1): yaw mounting
        hm = (0.0, -vb[0])
    else:                                       # row 2 = (-v_b2, v_b1, 0): pitch mounting
        hm = (vb[0], 0.0)
    return -pred, NHC_H, (cb[0], cb[1], cb[2], hphi[0], hphi[1], hphi[2], hm[0], hm[1])


class NhcRows:
    """A board's ``nhc`` rows with their variances into ``covariance.staged_row()`` for
    ``scalar_update`` (``Ekf.update_nhc``): C_nb from the attitude by ``angles_thumb``
    (MODE_DCM, ``quat_to_dcm``'s words), the row by ``measurements_thumb.nhc_row`` (``nhc``'s) --
    the bytecode's numbers, no float object.  ``nhc_rows(ekf)``: one for the filter ``ekf``, or
    None where there is no such kernel."""

    def __init__(self, ekf):
        self.w, self.k, self.sig = array("f", [0.0] * W_LEN), EULER_K_WORDS, array("f", [0.0, 0.0])
        self.tab = _table(ekf.nav.q, covariance.staged_row(), ekf.nav.v, ekf.est)

    def stage(self, k, sig_lat, sig_vert):
        """Row ``k`` (1 across, 2 up) staged, its noise ``sig_lat`` / ``sig_vert`` [m/s]."""
        if k == 1:
            self.sig[0], self.sig[1] = sig_lat, sig_vert
            _angles(self.tab, self.w, self.k, MODE_DCM)
        _nhc_row(self.tab, self.w, self.sig, k)


def nhc_rows(ekf):
    return NhcRows(ekf) if _nhc_row is not None and covariance.staged_row() is not None else None
