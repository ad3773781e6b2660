"""The EKF's covariance products on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``); ``covariance.propagate`` and ``scalar_update`` run
these there and their bytecode elsewhere.  Each sum is the bytecode's: the same terms in the same
order, VMUL.F32 and VADD/VSUB.F32 rounded as the bytecode's float32 operations (no fused
multiply-add), so the board's covariance is bit-identical to its bytecode's.

``csr`` (int32) describes the transition's sparsity (``covariance.pattern_csr``): words [0] n*4,
[1] n, [2..7] the kernels' scratch, [8..8+n] per row the byte offset in ``csr`` of its first
entry (and of the end), then per non-zero the pair (k*4, k*n*4).
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402

from mcu_twin.dsp.scale_thumb import table  # noqa: E402,F401  (``accumulate``'s argument table)


@micropython.asm_thumb
def phi_p(r0, r1, r2, r3):
    """M = Phi P: M[i][j] = sum over k of row i's pattern of Phi[i][k] P[k][j].
    r0: Phi (n*n float32), r1: P, r2: M, r3: ``csr``."""
    ldr(r6, [r3, 4])
    str(r6, [r3, 8])            # rows left
    mov(r6, 32)
    str(r6, [r3, 12])           # the row's entry in the row table [bytes]
    label(ROW)
    ldr(r6, [r3, 12])
    add(r6, r3, r6)
    ldr(r7, [r6, 0])
    str(r7, [r3, 20])           # its first pair [bytes in csr]
    ldr(r7, [r6, 4])
    str(r7, [r3, 16])           # its end
    mov(r4, 0)                  # j [bytes]
    label(COL)
    ldr(r5, [r3, 20])
    add(r5, r3, r5)             # the pair
    mov(r6, 0)
    vmov(s0, r6)                # s = 0.0
    label(K)
    ldr(r6, [r3, 16])
    add(r6, r3, r6)
    cmp(r5, r6)
    bge(KDONE)
    ldr(r6, [r5, 0])            # k*4
    add(r6, r0, r6)
    vldr(s1, [r6, 0])           # Phi[i][k]
    ldr(r6, [r5, 4])            # k*n*4
    add(r6, r6, r4)
    add(r6, r1, r6)
    vldr(s2, [r6, 0])           # P[k][j]
    vmul(s1, s1, s2)
    vadd(s0, s0, s1)
    add(r5, 8)
    b(K)
    label(KDONE)
    add(r6, r2, r4)
    vstr(s0, [r6, 0])           # M[i][j]
    add(r4, r4, 4)
    ldr(r6, [r3, 0])
    cmp(r4, r6)
    blt(COL)
    ldr(r6, [r3, 0])
    add(r0, r0, r6)             # the next row of Phi and of M
    add(r2, r2, r6)
    ldr(r6, [r3, 12])
    add(r6, r6, 4)
    str(r6, [r3, 12])
    ldr(r6, [r3, 8])
    sub(r6, r6, 1)
    str(r6, [r3, 8])
    cmp(r6, 0)
    bgt(ROW)


@micropython.asm_thumb
def m_phit(r0, r1, r2, r3):
    """P = M Phi^T, the upper triangle mirrored: P[i][j] = P[j][i] = sum over k of row j's pattern
    of M[i][k] Phi[j][k], j >= i.  r0: Phi, r1: P, r2: M, r3: ``csr``."""
    mov(r6, 0)
    str(r6, [r3, 8])            # i*4
    str(r6, [r3, 12])           # i*n*4
    label(ROW)
    ldr(r6, [r3, 8])
    str(r6, [r3, 16])           # j*4 = i*4
    ldr(r6, [r3, 12])
    str(r6, [r3, 20])           # j*n*4 = i*n*4
    label(COL)
    ldr(r6, [r3, 16])
    add(r6, r3, r6)
    ldr(r5, [r6, 32])
    add(r5, r3, r5)             # row j's first pair
    ldr(r4, [r6, 36])
    add(r4, r3, r4)
    str(r4, [r3, 24])           # its end
    ldr(r6, [r3, 20])
    add(r6, r0, r6)
    vmov(s4, r6)                # &Phi[j][0]
    mov(r6, 0)
    vmov(s0, r6)                # s = 0.0
    ldr(r7, [r3, 12])
    add(r7, r2, r7)             # &M[i][0]
    label(K)
    ldr(r6, [r3, 24])
    cmp(r5, r6)
    bge(KDONE)
    ldr(r4, [r5, 0])            # k*4
    add(r6, r7, r4)
    vldr(s1, [r6, 0])           # M[i][k]
    vmov(r6, s4)
    add(r6, r6, r4)
    vldr(s2, [r6, 0])           # Phi[j][k]
    vmul(s1, s1, s2)
    vadd(s0, s0, s1)
    add(r5, 8)
    b(K)
    label(KDONE)
    ldr(r6, [r3, 12])
    ldr(r4, [r3, 16])
    add(r6, r6, r4)
    add(r6, r1, r6)
    vstr(s0, [r6, 0])           # P[i][j]
    ldr(r6, [r3, 20])
    ldr(r4, [r3, 8])
    add(r6, r6, r4)
    add(r6, r1, r6)
    vstr(s0, [r6, 0])           # P[j][i]
    ldr(r6, [r3, 16])
    add(r6, r6, 4)
    str(r6, [r3, 16])
    ldr(r6, [r3, 20])
    ldr(r4, [r3, 0])
    add(r6, r6, r4)
    str(r6, [r3, 20])
    ldr(r6, [r3, 16])
    cmp(r6, r4)
    blt(COL)
    ldr(r6, [r3, 8])
    add(r6, r6, 4)
    str(r6, [r3, 8])
    ldr(r6, [r3, 12])
    add(r6, r6, r4)
    str(r6, [r3, 12])
    ldr(r6, [r3, 8])
    cmp(r6, r4)
    blt(ROW)


@micropython.asm_thumb
def joseph(r0, r1, r2, r3):
    """The scalar update's P - K PH^T - PH K^T + S K K^T, upper triangle mirrored:
    P[i][j] = ((P[i][j] - k_i ph_j) - ph_i k_j) + (S k_i) k_j.
    r0: P (n*n float32), r1: ph (n), r2: k (n), r3: float32 [n, S, ...] (``covariance._uctl``)."""
    vldr(s7, [r3, 0])
    vcvt_s32_f32(s7, s7)
    vmov(r5, s7)
    add(r5, r5, r5)
    add(r5, r5, r5)
    vmov(s8, r5)                # n*4
    vldr(s9, [r3, 4])           # S
    mov(r7, 0)                  # i*4
    mov(r6, 0)
    vmov(s10, r6)               # i*n*4
    label(ROW)
    add(r6, r2, r7)
    vldr(s1, [r6, 0])           # k_i
    add(r6, r1, r7)
    vldr(s2, [r6, 0])           # ph_i
    vmul(s3, s9, s1)            # S k_i
    mov(r4, r7)                 # j*4 = i*4
    vmov(r6, s10)
    vmov(s11, r6)               # j*n*4 = i*n*4
    label(COL)
    vmov(r5, s10)
    add(r5, r5, r4)
    add(r5, r0, r5)             # &P[i][j]
    vldr(s4, [r5, 0])
    add(r6, r1, r4)
    vldr(s5, [r6, 0])           # ph_j
    vmul(s5, s1, s5)
    vsub(s4, s4, s5)
    add(r6, r2, r4)
    vldr(s6, [r6, 0])           # k_j
    vmul(s5, s2, s6)
    vsub(s4, s4, s5)
    vmul(s6, s3, s6)
    vadd(s4, s4, s6)
    vstr(s4, [r5, 0])           # P[i][j]
    vmov(r6, s11)
    add(r6, r6, r7)
    add(r6, r0, r6)
    vstr(s4, [r6, 0])           # P[j][i]
    add(r4, r4, 4)
    vmov(r6, s11)
    vmov(r5, s8)
    add(r6, r6, r5)
    vmov(s11, r6)
    cmp(r4, r5)
    blt(COL)
    add(r7, r7, 4)
    vmov(r6, s10)
    add(r6, r6, r5)
    vmov(s10, r6)
    cmp(r7, r5)
    blt(ROW)


@micropython.asm_thumb
def scale(r0, r1):
    """x[i] = x[i] * t for i < count.  r0: x (float32), r1: float32 [count, t]."""
    vldr(s0, [r1, 0])
    vcvt_s32_f32(s0, s0)
    vmov(r2, s0)
    vldr(s1, [r1, 4])
    label(L)
    vldr(s2, [r0, 0])
    vmul(s2, s2, s1)
    vstr(s2, [r0, 0])
    add(r0, r0, 4)
    sub(r2, r2, 1)
    cmp(r2, 0)
    bgt(L)


@micropython.asm_thumb
def phi_of(r0, r1, r2, r3):
    """Phi = I + A + A^2/2 on the pattern: Phi[i][j] = (A[i][j] + 0.5 s) + (1 if i == j else 0),
    s = the sum over k of row i's pattern, skipping A[i][k] == 0, of A[i][k] A[k][j].
    r0: A (n*n float32), r1: Phi, r2: unused, r3: ``csr``."""
    movw(r6, 0)
    movt(r6, 0x3F80)
    vmov(s13, r6)               # 1.0
    movw(r6, 0)
    movt(r6, 0x3F00)
    vmov(s14, r6)               # 0.5
    mov(r6, 0)
    vmov(s15, r6)               # 0.0
    mov(r2, 0)                  # i*n*4
    str(r6, [r3, 8])            # i*4
    label(ROW)
    ldr(r6, [r3, 8])
    add(r6, r3, r6)
    ldr(r7, [r6, 32])
    add(r7, r3, r7)
    str(r7, [r3, 20])           # the row's first pair
    ldr(r7, [r6, 36])
    add(r7, r3, r7)
    str(r7, [r3, 16])           # its end
    ldr(r4, [r3, 20])           # the pair of j
    label(JL)
    ldr(r6, [r3, 16])
    cmp(r4, r6)
    bge(JDONE)
    mov(r6, 0)
    vmov(s0, r6)                # s = 0.0
    ldr(r5, [r3, 20])           # the pair of k
    label(KL)
    ldr(r6, [r3, 16])
    cmp(r5, r6)
    bge(KDONE)
    ldr(r6, [r5, 0])
    add(r6, r6, r2)
    add(r6, r0, r6)
    vldr(s1, [r6, 0])           # a = A[i][k]
    vcmp(s1, s15)
    vmrs(APSR_nzcv, FPSCR)
    beq(SKIP)                   # a == 0 (a NaN is not: the bytecode's a != 0.0)
    ldr(r6, [r5, 4])
    ldr(r7, [r4, 0])
    add(r6, r6, r7)
    add(r6, r0, r6)
    vldr(s2, [r6, 0])           # A[k][j]
    vmul(s1, s1, s2)
    vadd(s0, s0, s1)
    label(SKIP)
    add(r5, 8)
    b(KL)
    label(KDONE)
    ldr(r7, [r4, 0])            # j*4
    add(r6, r7, r2)
    add(r6, r0, r6)
    vldr(s3, [r6, 0])           # A[i][j]
    vmul(s4, s14, s0)
    vadd(s3, s3, s4)
    ldr(r6, [r3, 8])
    cmp(r7, r6)
    bne(OFF)
    vadd(s3, s3, s13)           # + 1.0 on the diagonal
    b(STORE)
    label(OFF)
    vadd(s3, s3, s15)           # + 0.0 off it (as the bytecode adds)
    label(STORE)
    add(r6, r7, r2)
    add(r6, r1, r6)
    vstr(s3, [r6, 0])
    add(r4, 8)
    b(JL)
    label(JDONE)
    ldr(r6, [r3, 0])
    add(r2, r2, r6)
    ldr(r6, [r3, 8])
    add(r6, r6, 4)
    str(r6, [r3, 8])
    ldr(r7, [r3, 0])
    cmp(r6, r7)
    blt(ROW)


@micropython.asm_thumb
def p_ht(r0, r1, r2, r3):
    """ph = P H^T for a sparse row H: ph[i] = sum over m of P[i][hidx[m]] hval[m].
    r0: P (n*n float32), r1: int32 [nh*4, n*4, n, hidx[0]*4, ...], r2: float32 u (hval from word 6,
    ``covariance._uctl``), r3: ph."""
    ldr(r7, [r1, 8])            # rows left
    label(ROW)
    mov(r6, 0)
    vmov(s0, r6)                # s = 0.0
    mov(r4, 0)                  # m*4
    label(M)
    ldr(r6, [r1, 0])
    cmp(r4, r6)
    bge(MDONE)
    add(r5, r1, r4)
    ldr(r5, [r5, 12])           # hidx[m]*4
    add(r5, r0, r5)
    vldr(s1, [r5, 0])           # P[i][hidx[m]]
    add(r5, r2, r4)
    vldr(s2, [r5, 24])          # hval[m]
    vmul(s1, s1, s2)
    vadd(s0, s0, s1)
    add(r4, r4, 4)
    b(M)
    label(MDONE)
    vstr(s0, [r3, 0])
    add(r3, r3, 4)
    ldr(r6, [r1, 4])
    add(r0, r0, r6)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(ROW)


@micropython.asm_thumb
def innovation(r0, r1, r2, r3):
    """The scalar update's innovation and its gate, the bytecode's sums in its order:
        hph = sum over m of hval[m] ph[hidx[m]],  hx = sum over m of hval[m] x[hidx[m]]  (from +0.0)
        S = hph + r,  innov = z - hx  (into u[1], u[2]);  returns 0 if innov^2 > gate2 S, else 1
    (a NaN is never "greater", as in the bytecode).  r0: ph, r1: x (float32, n), r2: int32
    [nh*4, n*4, n, hidx[0]*4, ...], r3: float32 u = [n, S, innov, z, r, gate2, hval ...]."""
    mov(r6, 0)
    vmov(s0, r6)                # hph = 0.0
    vmov(s1, r6)                # hx = 0.0
    mov(r4, 0)                  # m*4
    label(M)
    ldr(r6, [r2, 0])
    cmp(r4, r6)
    bge(MDONE)
    add(r5, r2, r4)
    ldr(r5, [r5, 12])           # hidx[m]*4
    add(r6, r3, r4)
    vldr(s2, [r6, 24])          # hval[m]
    add(r6, r0, r5)
    vldr(s3, [r6, 0])
    vmul(s3, s2, s3)
    vadd(s0, s0, s3)            # hph += hval[m] ph[hidx[m]]
    add(r6, r1, r5)
    vldr(s3, [r6, 0])
    vmul(s3, s2, s3)
    vadd(s1, s1, s3)            # hx += hval[m] x[hidx[m]]
    add(r4, r4, 4)
    b(M)
    label(MDONE)
    vldr(s2, [r3, 16])
    vadd(s0, s0, s2)            # S = hph + r
    vstr(s0, [r3, 4])
    vldr(s2, [r3, 12])
    vsub(s1, s2, s1)            # innov = z - hx
    vstr(s1, [r3, 8])
    vmul(s1, s1, s1)
    vldr(s2, [r3, 20])
    vmul(s2, s2, s0)            # gate2 S
    mov(r0, 1)
    vcmp(s1, s2)
    vmrs(APSR_nzcv, FPSCR)
    ble(KEEP)                   # not greater: LE holds for less, equal and unordered (a NaN)
    mov(r0, 0)
    label(KEEP)


@micropython.asm_thumb
def gain_and_state(r0, r1, r2, r3):
    """k[i] = ph[i] / S; x[i] = x[i] + k[i] innov.  r0: ph, r1: k, r2: x (float32, n),
    r3: float32 [n, S, innov, ...] (``covariance._uctl``)."""
    vldr(s0, [r3, 0])
    vcvt_s32_f32(s0, s0)
    vmov(r7, s0)
    vldr(s1, [r3, 4])
    vldr(s2, [r3, 8])
    label(L)
    vldr(s3, [r0, 0])
    vdiv(s3, s3, s1)
    vstr(s3, [r1, 0])           # k[i] = ph[i] / S
    vmul(s4, s3, s2)
    vldr(s5, [r2, 0])
    vadd(s5, s5, s4)
    vstr(s5, [r2, 0])           # x[i] += k[i] innov
    add(r0, r0, 4)
    add(r1, r1, 4)
    add(r2, r2, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(L)


@micropython.asm_thumb
def accumulate(r0):
    """The covariance interval's sums after a strapdown step (``Ekf.predict``), dt = st[0]:
    acc[k] += c[k] dt (9), acc[9 + i] += fn[i] dt, rot[i] += w[i] dt (3), acc[12] += dt.
    r0: ``scale_thumb.table(acc, c, fn, rot, w, st)`` (float32)."""
    ldr(r1, [r0, 20])
    vldr(s15, [r1, 0])          # dt
    ldr(r1, [r0, 0])            # acc
    ldr(r2, [r0, 4])            # c
    mov(r3, 9)
    bl(AXPY)
    ldr(r2, [r0, 8])            # fn
    mov(r3, 3)
    bl(AXPY)
    vldr(s1, [r1, 0])
    vadd(s1, s1, s15)
    vstr(s1, [r1, 0])           # acc[12] += dt
    ldr(r1, [r0, 12])           # rot
    ldr(r2, [r0, 16])           # w
    mov(r3, 3)
    bl(AXPY)
    b(END)
    # -- r1[i] += r2[i] dt for r3 entries; r1, r2 left past them
    label(AXPY)
    vldr(s0, [r2, 0])
    vmul(s0, s0, s15)
    vldr(s1, [r1, 0])
    vadd(s1, s1, s0)
    vstr(s1, [r1, 0])
    add(r1, r1, 4)
    add(r2, r2, 4)
    sub(r3, r3, 1)
    cmp(r3, 0)
    bgt(AXPY)
    bx(lr)
    label(END)


@micropython.asm_thumb
def add_scaled(r0, r1, r2, r3):
    """P[idx[1 + k]] += rate[k] * T for k < idx[0]: the bytecode's float32 product and sum, no float
    object (``process_noise.StepNoise``: its walks, and with T = 1 -- a product that is exact -- its
    Gauss-Markov increments).  r0: P (float32), r1: idx (uint16: the count,
    then word indices), r2: rate (float32), r3: T (float32, [0])."""
    vldr(s2, [r3, 0])
    ldrh(r3, [r1, 0])
    add(r1, 2)
    label(LOOP)
    cmp(r3, 0)
    beq(DONE)
    ldrh(r4, [r1, 0])
    lsl(r4, r4, 2)
    add(r4, r0, r4)
    vldr(s1, [r2, 0])
    vmul(s1, s1, s2)
    vldr(s0, [r4, 0])
    vadd(s0, s0, s1)
    vstr(s0, [r4, 0])
    add(r1, 2)
    add(r2, 4)
    sub(r3, 1)
    b(LOOP)
    label(DONE)


@micropython.asm_thumb
def means(r0, r1):
    """``covariance.interval_means``: inv = 1 / acc[12] into m[19] (M_INV; the 1 from m[20], M_ONE),
    m[k] = acc[k] inv for k < 12, acc[0..12] = 0 -- the bytecode's float32 division and products, no
    float object.  r0: acc (float32, 13), r1: m (float32, ``covariance.interval_array``)."""
    vldr(s1, [r1, 80])
    vldr(s2, [r0, 48])
    vdiv(s1, s1, s2)
    vstr(s1, [r1, 76])
    mov(r3, 0)
    vmov(s3, r3)                # +0.0
    mov(r2, 12)
    label(LOOP)
    vldr(s0, [r0, 0])
    vmul(s0, s0, s1)
    vstr(s0, [r1, 0])
    vstr(s3, [r0, 0])
    add(r0, 4)
    add(r1, 4)
    sub(r2, 1)
    cmp(r2, 0)
    bgt(LOOP)
    vstr(s3, [r0, 0])           # acc[12], the interval's length


@micropython.asm_thumb
def dynamics(r0, r1, r2):
    """``covariance.error_dynamics``: for each entry of the table, F[word] = m[j], -m[j] or
    -(m[j] w_z) (op 0, 1, 2; w_z = m[18], M_WZ) -- the bytecode's copies, negations and float32
    products, no float object.  r0: F (float32), r1: table (uint16: the count, then (word,
    j | op << 8) pairs, ``covariance.DYNAMICS``), r2: m (float32)."""
    vldr(s2, [r2, 72])          # w_z
    ldrh(r3, [r1, 0])
    add(r1, 2)
    label(LOOP)
    cmp(r3, 0)
    beq(DONE)
    ldrh(r4, [r1, 2])
    mov(r5, 0xFF)
    and_(r5, r4)
    lsl(r5, r5, 2)
    add(r5, r2, r5)
    vldr(s0, [r5, 0])
    lsr(r4, r4, 8)
    cmp(r4, 0)
    beq(STORE)
    cmp(r4, 1)
    beq(NEGATE)
    vmul(s0, s0, s2)
    label(NEGATE)
    vneg(s0, s0)
    label(STORE)
    ldrh(r5, [r1, 0])
    lsl(r5, r5, 2)
    add(r5, r0, r5)
    vstr(s0, [r5, 0])
    add(r1, 4)
    sub(r3, 1)
    b(LOOP)
    label(DONE)


@micropython.asm_thumb
def turn(r0, r1):
    """``TurnMisalignment``'s float32 arithmetic, its bytecode's operations, no float object.
    r0: the addresses (``scale_thumb.table``) of rot (the body's summed rotation, float32 4), m
    (``covariance.interval_array``), z (float32: the sum at the last covariance step, the interval's
    turn [rad]), x (the error state) and the misalignment's estimate (2: the filter's slow states).
    r1 0: z[1] = rot[2] - z[0], m[M_WZ] = z[1] m[M_INV].  r1 1: z[0] = rot[2]; if the estimate is not
    zero, x[IA + i] = -(c[3 i] m_x + c[3 i + 1] m_y) z[1] for i < 3 (c: m's mean C_nb) and 1 returned."""
    ldr(r2, [r0, 0])
    vldr(s0, [r2, 8])           # rot[2]
    ldr(r3, [r0, 8])            # z
    cmp(r1, 0)
    bne(COMPENSATE)
    vldr(s1, [r3, 0])
    vsub(s1, s0, s1)
    vstr(s1, [r3, 4])           # the turn
    ldr(r2, [r0, 4])
    vldr(s2, [r2, 76])          # 1 / T
    vmul(s1, s1, s2)
    vstr(s1, [r2, 72])          # its rate
    mov(r0, 0)
    b(END)
    label(COMPENSATE)
    vstr(s0, [r3, 0])
    ldr(r4, [r0, 16])
    vldr(s1, [r4, 0])           # m_x
    vldr(s2, [r4, 4])           # m_y
    mov(r5, 0)
    vmov(s3, r5)
    vcmp(s1, s3)
    vmrs(APSR_nzcv, FPSCR)
    bne(ESTIMATE)
    vcmp(s2, s3)
    vmrs(APSR_nzcv, FPSCR)
    bne(ESTIMATE)
    mov(r0, 0)
    b(END)
    label(ESTIMATE)
    vldr(s4, [r3, 4])           # the turn
    ldr(r2, [r0, 4])            # c = m[0..8]
    ldr(r4, [r0, 12])
    add(r4, 24)                 # &x[IA]
    mov(r5, 3)
    label(ROW)
    vldr(s5, [r2, 0])
    vmul(s5, s5, s1)
    vldr(s6, [r2, 4])
    vmul(s6, s6, s2)
    vadd(s5, s5, s6)
    vneg(s5, s5)
    vmul(s5, s5, s4)
    vstr(s5, [r4, 0])
    add(r2, 12)
    add(r4, 4)
    sub(r5, 1)
    bne(ROW)
    mov(r0, 1)
    label(END)
