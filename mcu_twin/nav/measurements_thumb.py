"""The measurement models' rows on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``): ``measurements.NhcRows`` runs ``nhc_row`` there,
``measurements.nhc`` elsewhere.  The bytecode's operations in its order, float32 as it rounds them
(VMUL then VADD/VSUB, never fused; the products by 1 and 0 kept), so the row is the bytecode's
word for word -- and it goes straight into the scalar update's control array
(``covariance.staged_row``): no float object.
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def nhc_row(r0, r1, r2, r3):
    """The car's constraint's row ``k`` (1: across, 2: up) as ``measurements.nhc`` and its variance
    sig_k^2 into u: u[3] = z, u[4] = r, u[6..13] = H's values on (dv, phi, the mounting's pitch and
    yaw).  r0: the addresses (``scale_thumb.table``) of q (unread), u (``covariance.staged_row``),
    v (the velocity, float32 3) and the filter's slow states (``Ekf.est``: the mounting at [4],
    [5]); r1: the work array with C_nb at word 9 (``angles_thumb.angles`` MODE_DCM); r2: the
    sigmas (float32: across, up); r3: k."""
    vldr(s16, [r1, 36])         # C_nb row-major: s16 + 3 i + j
    vldr(s17, [r1, 40])
    vldr(s18, [r1, 44])
    vldr(s19, [r1, 48])
    vldr(s20, [r1, 52])
    vldr(s21, [r1, 56])
    vldr(s22, [r1, 60])
    vldr(s23, [r1, 64])
    vldr(s24, [r1, 68])
    ldr(r4, [r0, 8])
    vldr(s25, [r4, 0])          # v
    vldr(s26, [r4, 4])
    vldr(s27, [r4, 8])
    ldr(r5, [r0, 12])
    mov(r6, 0)
    vmov(s31, r6)               # 0.0
    movwt(r6, 0x3F800000)       # 1.0's bits
    # row k of M = I - [mu x], mu = (0, pitch, yaw): 1: (-yaw, 1, 0), 2: (pitch, 0, 1)
    cmp(r3, 1)
    bne(ROW2)
    vldr(s28, [r5, 20])
    vneg(s28, s28)
    vmov(s29, r6)
    mov(r6, 0)
    vmov(s30, r6)
    b(M_DONE)
    label(ROW2)
    vldr(s28, [r5, 16])
    vmov(s30, r6)
    mov(r6, 0)
    vmov(s29, r6)
    label(M_DONE)
    # v_b = C_bn v: column i of C_nb . v
    vmul(s0, s16, s25)
    vmul(s3, s19, s26)
    vadd(s0, s0, s3)
    vmul(s3, s22, s27)
    vadd(s0, s0, s3)
    vmul(s1, s17, s25)
    vmul(s3, s20, s26)
    vadd(s1, s1, s3)
    vmul(s3, s23, s27)
    vadd(s1, s1, s3)
    vmul(s2, s18, s25)
    vmul(s3, s21, s26)
    vadd(s2, s2, s3)
    vmul(s3, s24, s27)
    vadd(s2, s2, s3)
    # z = -(m . v_b), r = sig_k^2
    vmul(s3, s28, s0)
    vmul(s4, s29, s1)
    vadd(s3, s3, s4)
    vmul(s4, s30, s2)
    vadd(s3, s3, s4)
    vneg(s3, s3)
    ldr(r7, [r0, 4])            # u
    vstr(s3, [r7, 12])
    mov(r6, r3)
    sub(r6, 1)
    lsl(r6, r6, 2)
    add(r6, r2, r6)
    vldr(s3, [r6, 0])
    vmul(s3, s3, s3)
    vstr(s3, [r7, 16])
    # H on dv: row k of M C_bn -- cb_i = m . (row i of C_nb); on phi: cb x v
    vmul(s4, s28, s16)
    vmul(s7, s29, s17)
    vadd(s4, s4, s7)
    vmul(s7, s30, s18)
    vadd(s4, s4, s7)
    vmul(s5, s28, s19)
    vmul(s7, s29, s20)
    vadd(s5, s5, s7)
    vmul(s7, s30, s21)
    vadd(s5, s5, s7)
    vmul(s6, s28, s22)
    vmul(s7, s29, s23)
    vadd(s6, s6, s7)
    vmul(s7, s30, s24)
    vadd(s6, s6, s7)
    vstr(s4, [r7, 24])
    vstr(s5, [r7, 28])
    vstr(s6, [r7, 32])
    vmul(s7, s5, s27)
    vmul(s8, s6, s26)
    vsub(s7, s7, s8)
    vstr(s7, [r7, 36])
    vmul(s7, s6, s25)
    vmul(s8, s4, s27)
    vsub(s7, s7, s8)
    vstr(s7, [r7, 40])
    vmul(s7, s4, s26)
    vmul(s8, s5, s25)
    vsub(s7, s7, s8)
    vstr(s7, [r7, 44])
    # on the mounting: row 1 (0, -v_b1), row 2 (v_b1, 0) ([v_b x]'s, v_b1 the forward one)
    cmp(r3, 1)
    bne(HM2)
    vstr(s31, [r7, 48])
    vneg(s0, s0)
    vstr(s0, [r7, 52])
    b(END)
    label(HM2)
    vstr(s0, [r7, 48])
    vstr(s31, [r7, 52])
    label(END)
