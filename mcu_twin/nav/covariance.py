"""The EKF's covariance maths as functions of plain float32 arrays (docs/ekf.md).

Matrices are flat ``array('f')`` of n*n, row-major; nothing here allocates a matrix, so the
same functions run on a board (its products in ``covariance_thumb``; on CPython in
``covariance_numpy``, bit-identical to the loops here).  The error state of the navigation unit is 27 long
(``mcu_twin.nav.ekf``): 15 navigation errors, 3 of the GPS receiver, 1 of the magnetometer, 2
of the mounting, 1 of the GPS latency, 3 of the accelerometers' thermal residual, 2 of the
x and y gyros' misalignment to the z axis;
only ``error_dynamics`` (its table, ``DYNAMICS``), ``transition_pattern`` and ``thermal_shear`` know its blocks.
"""
from array import array

from mcu_twin.compat import const, float_array, np
from mcu_twin.nav.mechanisation import ET_COR, ET_ROT, IA, IBA, IBG, IP, IV

try:                                    # a Cortex-M4F board: the products on its FPU (covariance_thumb)
    from mcu_twin.nav import covariance_thumb as _thumb
    from mcu_twin.dsp.scale_thumb import copy_pairs as _copy_pairs
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _thumb = _copy_pairs = None
if np is not None:                      # CPython: the same sums vectorised (covariance_numpy)
    from mcu_twin.nav import covariance_numpy as _vec
else:                                   # a MicroPython: not even looked for
    _vec = None


def thumb_table(*bufs):
    """A board's argument table of ``bufs`` for ``accumulate``."""
    return _thumb.table(*bufs) if _thumb else None


def accumulate(acc, c, fn, rot, w_b, dt, table):
    """The covariance interval's sums after a strapdown step of ``dt`` [s] (``Ekf.predict``):
    ``acc`` += C_nb dt (9, ``c`` row-major), f_n dt (3), dt; ``rot`` += ``w_b`` dt (the body's
    rotation).  A board: ``covariance_thumb.accumulate`` of ``table`` (``thumb_table(acc, c, fn,
    rot, w, st)``, the step's w and dt in ``Mechanisation.w_in``, ``st``), the same operations."""
    if table is not None:
        _thumb.accumulate(table)
        return
    for k in range(9):
        acc[k] += c[k] * dt
    acc[9] += fn[0] * dt
    acc[10] += fn[1] * dt
    acc[11] += fn[2] * dt
    acc[12] += dt
    rot[0] += w_b[0] * dt
    rot[1] += w_b[1] * dt
    rot[2] += w_b[2] * dt


IE = const(15)     # the GPS receiver's correlated position error (after the 15 navigation errors)
IM = const(18)     # the magnetometer's heading error (residual iron, mounting, declination model)
IBM = const(19)    # the IMU-to-vehicle mounting: pitch, yaw (constants; the car's constraint observes them)
IL = const(21)     # the GPS receiver's latency, fix epoch to its first NMEA byte (a constant; motion observes it)
IT = const(22)     # the accelerometers' thermal residual: its slope per kelvin (constants; the bias moves by it)
# the x and y gyros' sensitivity to the rate about z [rad]: their axes' misalignment residual towards
# z (constants).  A car turns about z: these two tilt its attitude by the angle turned, a turn's worth
# at a time -- as states the drive's turns and its GPS velocity observe them (the other four
# misalignments and the scale factors, excited by the small roll and pitch rates, stay process noise)
IMS = const(25)
N = const(27)


# the error dynamics' inputs in one float array (``interval_array``): the covariance interval's mean
# C_nb (row-major) and f_n [m/s^2], w_in = w_ie + w_en and w_cor = 2 w_ie + w_en [rad/s], the body's
# rate about z [rad/s], 1 / T [1/s], and the constants F holds: 1, -1 / tc_e, -1 / tc_m [1/s]
M_C = const(0)
M_FN = const(9)
M_WIN = const(12)
M_WCOR = const(15)
M_WZ = const(18)
M_INV = const(19)
M_ONE = const(20)
M_GM_E = const(21)
M_GM_M = const(22)
M_LEN = const(23)
# the Earth's terms into it (``interval_rates``: count, then (m's index, the terms' index) pairs)
PAIRS_RATES = bytes([6] + [k for i in range(3) for k in (M_WIN + i, ET_ROT + i, M_WCOR + i, ET_COR + i)])


def interval_array(tc_e, tc_m):
    """The error dynamics' input array, its constants set: ``tc_e``, ``tc_m`` the time constants [s]
    of the GPS and magnetometer errors (first-order Gauss-Markov)."""
    m = float_array(M_LEN)
    m[M_ONE] = 1.0
    m[M_GM_E] = -1.0 / tc_e
    m[M_GM_M] = -1.0 / tc_m
    return m


def interval_means(acc, m):
    """The covariance interval's means from its sums (``accumulate``; ``acc[12]`` its length T > 0):
    C_nb and f_n into ``m`` (``interval_array``), 1 / T into m[M_INV]; the sums cleared.  A board:
    ``covariance_thumb.means``, the same operations."""
    if _thumb is not None:
        _thumb.means(acc, m)
        return
    inv = m[M_INV] = 1.0 / acc[12]
    for k in range(12):
        m[k] = acc[k] * inv
    for k in range(13):
        acc[k] = 0.0


def _dynamics_table():
    """``error_dynamics``' entries, its count first, then (F's word, m's index | op << 8) each: op 0
    F = m, 1 F = -m, 2 F = -(m w_z) -- docs/ekf.md's model, block by block."""
    t = []

    def put(r, c, j, op):
        t.extend((r * N + c, j | op << 8))
    for i in range(3):
        put(IP + i, IV + i, M_ONE, 0)
        put(IE + i, IE + i, M_GM_E, 0)
    put(IM, IM, M_GM_M, 0)
    # -[v x]: -[f_n x] on the attitude, -(2 w_ie + w_en) x on the velocity, -[w_in x]
    for r0, c0, v in ((IV, IA, M_FN), (IV, IV, M_WCOR), (IA, IA, M_WIN)):
        put(r0, c0 + 1, v + 2, 0)
        put(r0, c0 + 2, v + 1, 1)
        put(r0 + 1, c0, v + 2, 1)
        put(r0 + 1, c0 + 2, v, 0)
        put(r0 + 2, c0, v + 1, 0)
        put(r0 + 2, c0 + 1, v, 1)
    for r0, c0 in ((IV, IBA), (IA, IBG)):      # -C_nb on the accelerometer and gyro biases
        for i in range(3):
            for j in range(3):
                put(r0 + i, c0 + j, M_C + 3 * i + j, 1)
    for i in range(3):                          # -C_nb [e_x e_y] w_z: the misalignment states
        put(IA + i, IMS, M_C + 3 * i, 2)
        put(IA + i, IMS + 1, M_C + 3 * i + 1, 2)
    return array("H", [len(t) // 2] + t)


DYNAMICS = _dynamics_table()


def error_dynamics(F, m):
    """Fill the continuous error-dynamics matrix F (N x N flat) -- docs/ekf.md -- from ``m``
    (``interval_array``: the interval's mean C_nb and f_n, w_in, w_cor, the body's rate about z,
    which drives the misalignment states, and the Gauss-Markov states' -1 / tc).
    Every entry of the model's pattern is written each call and no other: F's others must be
    zero, as allocated -- ``propagate`` only scales F, so they stay so (clearing the 625 of 25 states took
    ~0.3 M instructions of a board's covariance step, issue 17).  A board: ``covariance_thumb.dynamics``
    of the same table, the same values (copies, negations, the products' float32 rounding).
    """
    if _thumb is not None:
        _thumb.dynamics(F, DYNAMICS, m)
        return
    t = DYNAMICS
    wz = m[M_WZ]
    for k in range(1, 2 * t[0] + 1, 2):
        j = t[k + 1]
        v = m[j & 0xFF]
        op = j >> 8
        F[t[k]] = v if op == 0 else (-v if op == 1 else -(v * wz))


def alignment_correlations(P, c, sig_ba, g, mag_share, sig_m):
    """What a static alignment correlates, into P: the levelling takes the accelerometer bias for
    tilt (at rest phi_N = (C b)_E / g, phi_E = -(C b)_N / g, ``c`` = C_nb as rows, ``sig_ba`` the
    bias sigmas per body axis [m/s^2]) -- and with it the part of the bias the thermal slope
    makes (P[IBA, IT], set before) -- and the magnetic yaw, ``mag_share`` of the heading,
    carries the magnetometer's error (phi_D = -share e_mag, ``sig_m`` [rad])."""
    rows = ((IA, 1, 1.0), (IA + 1, 0, -1.0))
    for r, k, sg in rows:
        for j in range(3):
            v = sg * c[k][j] * sig_ba[j] * sig_ba[j] / g
            P[r * N + IBA + j] = v
            P[(IBA + j) * N + r] = v
            v = sg * c[k][j] * P[(IBA + j) * N + IT + j] / g
            P[r * N + IT + j] = v
            P[(IT + j) * N + r] = v
    for r, k, sg in rows:
        for r2, k2, sg2 in rows:
            s = 0.0
            for j in range(3):
                s += c[k][j] * c[k2][j] * sig_ba[j] * sig_ba[j]
            P[r * N + r2] += sg * sg2 * s / (g * g)
    P[IM * N + IM] = sig_m * sig_m
    P[(IA + 2) * N + IA + 2] += (mag_share * sig_m) ** 2
    P[(IA + 2) * N + IM] = P[IM * N + IA + 2] = -mag_share * sig_m * sig_m


def transition_pattern():
    """Column indices of the non-zeros of Phi = I + A + A^2/2 per row (fixed by the model)."""
    nz = [[False] * N for _ in range(N)]
    for i in range(N):
        nz[i][i] = True
    blocks = ((IP, IV), (IV, IV), (IV, IA), (IV, IBA), (IA, IA), (IA, IBG), (IE, IE))
    a = [[False] * N for _ in range(N)]
    for r0, c0 in blocks:
        for i in range(3):
            for j in range(3):
                a[r0 + i][c0 + j] = True
    a[IM][IM] = True
    for i in range(3):
        a[IA + i][IMS] = a[IA + i][IMS + 1] = True
    for i in range(N):
        for j in range(N):
            if a[i][j]:
                nz[i][j] = True
            else:
                for k in range(N):
                    if a[i][k] and a[k][j]:
                        nz[i][j] = True
                        break
    return [tuple(j for j in range(N) if nz[i][j]) for i in range(N)]


def thermal_shear(P, i, d):
    """Accelerometer ``i``'s temperature moved by ``d`` [K]: its bias error moves by the thermal
    slope's error times d, db_a += d s -- P <- Phi P Phi^T with Phi = I + d e_(IBA+i) e_(IT+i)^T,
    in place (one row and one column)."""
    r, c = IBA + i, IT + i
    for j in range(N):
        P[r * N + j] += d * P[c * N + j]
    for j in range(N):
        P[j * N + r] += d * P[j * N + c]


def pattern_csr(nzr):
    """The sparsity ``nzr`` (``transition_pattern``) as ``covariance_thumb``'s int32 table."""
    n = len(nzr)
    head = 8 + n + 1
    csr = array("i", [0] * (head + 2 * sum(len(r) for r in nzr)))
    csr[0] = n * 4
    csr[1] = n
    w = head
    for i in range(n):
        csr[8 + i] = w * 4
        for k in nzr[i]:
            csr[w] = k * 4
            csr[w + 1] = k * n * 4
            w += 2
    csr[8 + n] = w * 4
    return csr


_csr = [None, None]                     # the pattern of the last call and its table (one per unit)
_sctl = array("f", [N * N, 0.0])        # scale's [count, t]
MAX_H = const(8)                        # non-zeros of a measurement row (the car's constraint: 8)
_hint = array("i", [0, N * 4, N] + [0] * MAX_H)     # p_ht's and innovation's [nh*4, n*4, n, hidx*4 ...]
# the scalar update's kernels' [n, S, innov, z, r, gate2, hval ...]
_uctl = array("f", [N, 0.0, 0.0, 0.0, 0.0, 0.0] + [0.0] * MAX_H)
U_Z = const(3)                          # its z, r and first H value
U_R = const(4)
U_H = const(6)


def _csr_of(nzr):
    if _csr[0] is not nzr:
        _csr[0], _csr[1] = nzr, pattern_csr(nzr)
    return _csr[1]


def propagate(P, F, A2, M, nzr, T):
    """P <- Phi P Phi^T over ``T`` [s] with Phi = I + A + A^2/2, A = F T (sparse by ``nzr``);
    F is scaled in place, A2 receives Phi, M is scratch.  The process noise is the caller's."""
    n = N
    if _thumb is not None:              # the same sums on the FPU
        csr = _csr_of(nzr)
        _sctl[1] = T
        _thumb.scale(F, _sctl)
        _thumb.phi_of(F, A2, None, csr)
        _thumb.phi_p(A2, P, M, csr)
        _thumb.m_phit(A2, P, M, csr)
        return
    if _vec is not None:                # the same sums in numpy
        _vec.propagate(P, F, A2, M, n, T)
        return
    for i in range(n * n):
        F[i] *= T
    for i in range(n):
        ri = i * n
        for j in nzr[i]:
            s = 0.0
            for k in nzr[i]:
                a = F[ri + k]
                if a != 0.0:
                    s += a * F[k * n + j]
            A2[ri + j] = F[ri + j] + 0.5 * s + (1.0 if i == j else 0.0)
    # M = Phi P
    for i in range(n):
        ri = i * n
        row = nzr[i]
        for j in range(n):
            s = 0.0
            for k in row:
                s += A2[ri + k] * P[k * n + j]
            M[ri + j] = s
    # P = M Phi^T (upper triangle, mirrored)
    for i in range(n):
        ri = i * n
        for j in range(i, n):
            s = 0.0
            rj = j * n
            for k in nzr[j]:
                s += M[ri + k] * A2[rj + k]
            P[ri + j] = s
            P[rj + i] = s


def interval_rates(m, et):
    """The frame's rotation w_in = w_ie + w_en and the Coriolis term's 2 w_ie + w_en [rad/s] into ``m``
    (``interval_array``) from the Earth's terms ``et`` (``Mechanisation.earth_terms``' layout): on a
    board copied without a float object (``scale_thumb.copy_pairs``)."""
    if _copy_pairs is not None:
        _copy_pairs(m, et, PAIRS_RATES)
        return
    for i in range(3):
        m[M_WIN + i] = et[ET_ROT + i]
        m[M_WCOR + i] = et[ET_COR + i]


def block_variances(P, sigmas):
    """The diagonal of P's first six 3-blocks (position, velocity, attitude, the biases, the GPS's
    error: ``Ekf.init``) from ``sigmas``: a standard deviation per block, or a sequence of one per axis."""
    for b in range(6):
        for i in range(3):
            s = sigmas[b][i] if isinstance(sigmas[b], (tuple, list)) else sigmas[b]
            P[(3 * b + i) * N + 3 * b + i] = s * s


def staged_row():
    """A board's row of the scalar update (float32; None elsewhere), where a kernel that computes a
    measurement's z, r and H's values writes them (``U_Z``, ``U_R``, ``U_H`` + m) for
    ``scalar_update`` with ``hval`` None: no float object between them (issue 17)."""
    return _uctl if _thumb is not None else None


def _staged_update(P, x, ph, k, hidx, gate2):
    """``scalar_update`` on a board with z, r and H's values (on ``hidx``, at most ``MAX_H``) in
    ``staged_row()``."""
    u = _uctl
    hint = _hint
    nh = len(hidx)
    hint[0] = nh * 4
    for m in range(nh):
        hint[3 + m] = hidx[m] * 4
    _thumb.p_ht(P, hint, u, ph)
    u[5] = gate2
    if not _thumb.innovation(ph, x, hint, u):
        return False
    _thumb.gain_and_state(ph, k, x, u)
    _thumb.joseph(P, ph, k, u)
    return True


def scalar_update(P, x, ph, k, z, hidx, hval, r, gate2):
    """One scalar measurement z = H x + noise (variance ``r``; H sparse: indices ``hidx``, values
    ``hval``) into state ``x`` and covariance ``P`` (Joseph form; ``ph``, ``k``: scratch of n).
    Returns False, changing nothing, when it is gated out (innovation^2 > ``gate2`` times its
    variance: ``gate2`` the gate's standard deviations squared).  On a board ``hval`` None (z, r
    unread): the row a kernel wrote into ``staged_row()``."""
    n = N
    nh = len(hidx)
    if _thumb is not None and nh <= MAX_H:      # the same sums on the FPU, and no float object made
        if hval is not None:                    # (None: a kernel staged z, r and the values)
            u = _uctl
            for m in range(nh):
                u[U_H + m] = hval[m]
            u[U_Z] = z
            u[U_R] = r
        return _staged_update(P, x, ph, k, hidx, gate2)
    if _vec is not None:
        _vec.p_ht(P, hidx, hval, ph, n)
    else:
        for i in range(n):
            s = 0.0
            ri = i * n
            for m in range(nh):
                s += P[ri + hidx[m]] * hval[m]
            ph[i] = s
    hph = 0.0
    hx = 0.0
    for m in range(nh):
        hph += hval[m] * ph[hidx[m]]
        hx += hval[m] * x[hidx[m]]
    s_inn = hph + r
    innov = z - hx
    if innov * innov > gate2 * s_inn:
        return False
    if _vec is not None:
        _vec.gain_and_joseph(P, x, ph, k, s_inn, innov, n)
        return True
    if _thumb is not None:              # a board, a row longer than the kernels' (its P H^T above)
        u = _uctl
        u[1] = s_inn
        u[2] = innov
        _thumb.gain_and_state(ph, k, x, u)
        _thumb.joseph(P, ph, k, u)
        return True
    for i in range(n):
        k[i] = ph[i] / s_inn
        x[i] += k[i] * innov
    # Joseph form for a scalar update: P - K PH^T - PH K^T + S K K^T (symmetric by construction)
    for i in range(n):
        ri = i * n
        ki = k[i]
        pi = ph[i]
        for j in range(i, n):
            val = P[ri + j] - ki * ph[j] - pi * k[j] + s_inn * ki * k[j]
            P[ri + j] = val
            P[j * n + i] = val
    return True
