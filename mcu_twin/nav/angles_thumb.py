"""The attitude's angles on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``).  One kernel, ``angles``, so that its float32 atan2 is
written once: the output's Euler angles (``NavOutput.fill``), and the magnetometer's heading --
for the output and the filter's heading update (``aiding.mag``).  Its own atan2 and asin, within
~2.4 float32 steps of the true angles (libm's on the board: 4.3), not libm's bits; the heading's
tilt from C_nb's entries without sines and cosines (docs/m4_float32.md, "The Euler angles on the
FPU", "The magnetometer's heading on the FPU").
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


# the constants (``output.EULER_K``): their float32 words by index
(EK_ZERO, EK_ONE, EK_TAN_PI8, EK_PI4, EK_PI2, EK_PI, EK_C3, EK_C2, EK_C1, EK_C0, EK_DEG, EK_360,
 EK_PI4_LO, EK_PI2_LO, EK_PI_LO) = range(15)


# the magnetometer's work array (``aiding.mag.MagAiding.w``, float32): the sample's field [mGauss], the
# declination [rad], the sample's epoch and the filter's time [s], the heading's variance [rad^2], the
# age jitter [s], the heading for the output [deg]; then this kernel's scratch (C_nb, sin and cos of
# roll and pitch, the levelled field, C g and C m_b)
(W_M, W_DECL, W_TS, W_TN, W_SIG2, W_AGE, W_HDG, W_C, W_SC, W_U, W_MN, W_LEN) = (0, 3, 4, 5, 6, 7, 8, 9, 18, 24, 27, 30)
MODE_HEADING = 1        # r3 of ``angles``: the magnetic heading for the output
MODE_ROW = 2            # the heading update's row
MODE_DCM = 3            # C_nb from q into the work array only (``measurements_thumb.nhc_row``'s)


@micropython.asm_thumb
def angles(r0, r1, r2, r3):
    """The attitude's angles with a float32 atan2 and asin of this kernel's own (docs/m4_float32.md):
    atan2 by octant reduction and Cephes' atanf polynomial (|z| <= tan(pi/8)), the quadrant from the
    signs' bits (libm's for +-0); asin(c) as atan2(c, sqrt((1 - c)(1 + c))), c clamped to [-1, 1] as
    the bytecode clamps it.  r2: ``EULER_K`` (float32).  No float object.

    r3 a multiple of 4: the output's Euler angles, out[16..18] = roll, pitch, yaw [deg] (the yaw
    0..360) from C_nb's entries c21, c22, c20, c10, c00 at r0 + r3 (bytes): ``euler_from_entries``
    then ``NavOutput._angles`` (r1: out, float32; the bytecode's ~20 float objects a fill).

    r3 ``MODE_HEADING``, ``MODE_ROW``: the magnetometer's (``aiding.mag``), r0 the addresses
    (``scale_thumb.table``) of q (the attitude, float32 4), u (``covariance.staged_row``), the body
    rate [deg/s] (float32 3), the filter's slow states (``Ekf.est``), r1 the work array (``W_*``):
    C_nb from q as ``quat_to_dcm``, the tilt's sines and cosines from C_nb (sin pitch = -c20, cos
    pitch = sqrt((1 - c20)(1 + c20)), roll's over sqrt(c21^2 + c22^2)) and the levelled field (n, e)
    as ``attitude.level``.  ``MODE_HEADING``: w[W_HDG] = (atan2(-e, n) + declination) [deg] % 360,
    ``MagAiding``'s output heading.  ``MODE_ROW``: the heading update's innovation, variance and H
    (``measurements.mag_heading`` and ``MagAiding.fuse``'s yaw-rate terms) into u: z (less the
    magnetometer's error state, wrapped to +-pi before it), r (the variance + the jitter's), H on
    the attitude's three and 1 on the magnetometer's state.  ``MODE_DCM``: C_nb into w[W_C..] only
    (of r0's addresses only q's read), the bytecode's ``quat_to_dcm`` word for word."""
    mov(r4, 3)
    and_(r4, r3)
    cmp(r4, 0)
    bne_w(MAG)
    add(r0, r0, r3)             # &c21
    add(r1, 64)                 # &out[16]
    # roll = atan2(c21, c22)
    vldr(s0, [r0, 0])
    vldr(s1, [r0, 4])
    bl(ATAN2)
    vldr(s8, [r2, 40])          # DEG
    vdiv(s7, s7, s8)
    vstr(s7, [r1, 0])
    # pitch = -asin(max(-1, min(1, c20)))
    vldr(s0, [r0, 8])
    vldr(s2, [r2, 4])           # 1.0
    vcmp(s0, s2)
    vmrs(APSR_nzcv, FPSCR)
    bmi(BELOW_ONE)              # c < 1 (not a NaN)
    vldr(s0, [r2, 4])
    label(BELOW_ONE)
    vneg(s3, s2)                # -1.0
    vcmp(s0, s3)
    vmrs(APSR_nzcv, FPSCR)
    bgt(CLAMPED)                # c > -1
    vneg(s0, s2)
    label(CLAMPED)
    vsub(s4, s2, s0)
    vadd(s5, s2, s0)
    vmul(s1, s4, s5)
    vsqrt(s1, s1)               # cos(pitch) = sqrt((1 - c)(1 + c))
    bl(ATAN2)
    vneg(s7, s7)
    vldr(s8, [r2, 40])
    vdiv(s7, s7, s8)
    vstr(s7, [r1, 4])
    # yaw = atan2(c10, c00) [deg] % 360 as the board's float ``%``: -0 and +0 give +0, a negative + 360
    vldr(s0, [r0, 12])
    vldr(s1, [r0, 16])
    bl(ATAN2)
    vldr(s8, [r2, 40])
    vdiv(s7, s7, s8)
    vldr(s9, [r2, 0])           # 0.0
    vcmp(s7, s9)
    vmrs(APSR_nzcv, FPSCR)
    bgt(YAW)
    bne(YAW_NEG)
    vldr(s7, [r2, 0])           # +0
    b(YAW)
    label(YAW_NEG)
    vldr(s9, [r2, 44])          # 360
    vadd(s7, s7, s9)
    label(YAW)
    vstr(s7, [r1, 8])
    b(END)

    # -- the magnetometer's: C_nb from q into w[W_C..] (``quat_to_dcm``'s expressions)
    label(MAG)
    ldr(r4, [r0, 0])
    vldr(s16, [r4, 0])          # w
    vldr(s17, [r4, 4])          # x
    vldr(s18, [r4, 8])          # y
    vldr(s19, [r4, 12])         # z
    vldr(s20, [r2, 4])          # 1.0
    vadd(s21, s20, s20)         # 2.0
    vmul(s22, s18, s18)         # y y
    vmul(s23, s19, s19)         # z z
    vmul(s24, s17, s17)         # x x
    vadd(s0, s22, s23)
    vmul(s0, s21, s0)
    vsub(s0, s20, s0)
    vstr(s0, [r1, 36])          # c00 = 1 - 2 (y y + z z)
    vadd(s0, s24, s23)
    vmul(s0, s21, s0)
    vsub(s0, s20, s0)
    vstr(s0, [r1, 52])          # c11 = 1 - 2 (x x + z z)
    vadd(s0, s24, s22)
    vmul(s0, s21, s0)
    vsub(s0, s20, s0)
    vstr(s0, [r1, 68])          # c22 = 1 - 2 (x x + y y)
    vmul(s22, s17, s18)         # x y
    vmul(s23, s16, s19)         # w z
    vsub(s0, s22, s23)
    vmul(s0, s21, s0)
    vstr(s0, [r1, 40])          # c01 = 2 (x y - w z)
    vadd(s0, s22, s23)
    vmul(s0, s21, s0)
    vstr(s0, [r1, 48])          # c10 = 2 (x y + w z)
    vmul(s22, s17, s19)         # x z
    vmul(s23, s16, s18)         # w y
    vadd(s0, s22, s23)
    vmul(s0, s21, s0)
    vstr(s0, [r1, 44])          # c02 = 2 (x z + w y)
    vsub(s0, s22, s23)
    vmul(s0, s21, s0)
    vstr(s0, [r1, 60])          # c20 = 2 (x z - w y)
    vmul(s22, s18, s19)         # y z
    vmul(s23, s16, s17)         # w x
    vsub(s0, s22, s23)
    vmul(s0, s21, s0)
    vstr(s0, [r1, 56])          # c12 = 2 (y z - w x)
    vadd(s0, s22, s23)
    vmul(s0, s21, s0)
    vstr(s0, [r1, 64])          # c21 = 2 (y z + w x)
    cmp(r3, 3)
    beq_w(END)                  # MODE_DCM: C_nb only
    # sin and cos of pitch (= -asin(c20), c20 clamped to [-1, 1]) and of roll (= atan2(c21, c22))
    vldr(s0, [r1, 60])
    vcmp(s0, s20)
    vmrs(APSR_nzcv, FPSCR)
    bmi(P_BELOW_ONE)            # c < 1 (not a NaN)
    vmov(r5, s20)
    vmov(s0, r5)
    label(P_BELOW_ONE)
    vneg(s2, s20)
    vcmp(s0, s2)
    vmrs(APSR_nzcv, FPSCR)
    bgt(P_CLAMPED)
    vmov(r5, s2)
    vmov(s0, r5)
    label(P_CLAMPED)
    vneg(s24, s0)               # sp
    vsub(s2, s20, s0)
    vadd(s3, s20, s0)
    vmul(s2, s2, s3)
    vsqrt(s25, s2)              # cp
    vldr(s2, [r1, 64])          # c21
    vldr(s3, [r1, 68])          # c22
    vmul(s4, s2, s2)
    vmul(s5, s3, s3)
    vadd(s4, s4, s5)
    vsqrt(s4, s4)
    vldr(s5, [r2, 0])           # 0.0
    vcmp(s4, s5)
    vmrs(APSR_nzcv, FPSCR)
    bne(ROLL)
    vmov(r5, s5)
    vmov(s22, r5)               # no roll to be had: atan2(0, 0) = 0
    vmov(r5, s20)
    vmov(s23, r5)
    b(ROLL_DONE)
    label(ROLL)
    vdiv(s22, s2, s4)           # sr
    vdiv(s23, s3, s4)           # cr
    label(ROLL_DONE)
    vstr(s22, [r1, 72])
    vstr(s23, [r1, 76])
    vstr(s24, [r1, 80])
    vstr(s25, [r1, 84])
    # the levelled field: n = m0 cp + (m1 sr + m2 cr) sp, e = m1 cr - m2 sr
    vldr(s2, [r1, 0])
    vldr(s3, [r1, 4])
    vldr(s4, [r1, 8])
    vmul(s26, s2, s25)
    vmul(s5, s3, s22)
    vmul(s6, s4, s23)
    vadd(s5, s5, s6)
    vmul(s5, s5, s24)
    vadd(s26, s26, s5)          # n
    vmul(s27, s3, s23)
    vmul(s5, s4, s22)
    vsub(s27, s27, s5)          # e
    vstr(s26, [r1, 88])
    vstr(s27, [r1, 92])
    vneg(s0, s27)
    vmov(r5, s26)
    vmov(s1, r5)
    bl(ATAN2)                   # the magnetic heading atan2(-e, n) [rad]
    vmov(r5, s7)
    vmov(s28, r5)
    vldr(s29, [r1, 12])         # the declination
    cmp(r3, 1)
    bne(ROW)
    # -- MODE_HEADING: (heading + declination) [deg] % 360 as the board's float ``%`` (-0, +0: +0)
    vadd(s7, s28, s29)
    vldr(s8, [r2, 40])
    vdiv(s7, s7, s8)
    vldr(s9, [r2, 0])
    vcmp(s7, s9)
    vmrs(APSR_nzcv, FPSCR)
    bgt(HEADING)
    bne(HEADING_NEG)
    vldr(s7, [r2, 0])
    b(HEADING)
    label(HEADING_NEG)
    vldr(s9, [r2, 44])
    vadd(s7, s7, s9)
    label(HEADING)
    vstr(s7, [r1, 32])
    b(END)
    # -- MODE_ROW: the yaw, the yaw rate's terms, z and r into u
    label(ROW)
    vldr(s0, [r1, 48])          # c10
    vldr(s1, [r1, 36])          # c00
    bl(ATAN2)                   # the yaw [rad]
    ldr(r4, [r0, 8])            # the body rate [deg/s]
    vldr(s2, [r4, 4])
    vmul(s2, s2, s22)
    vldr(s3, [r4, 8])
    vmul(s3, s3, s23)
    vadd(s2, s2, s3)
    vdiv(s2, s2, s25)
    vldr(s3, [r2, 40])
    vmul(s2, s2, s3)            # the yaw rate (w_y sr + w_z cr) / cp x DEG [rad/s]
    vldr(s3, [r1, 28])
    vmul(s3, s2, s3)            # the jitter: rate x the age's
    vldr(s4, [r1, 20])
    vldr(s5, [r1, 16])
    vsub(s4, s4, s5)
    vmul(s4, s2, s4)
    vadd(s29, s29, s4)          # the declination + the yaw turned since the sample's epoch
    ldr(r4, [r0, 4])            # u
    vldr(s4, [r1, 24])
    vmul(s3, s3, s3)
    vadd(s4, s4, s3)
    vstr(s4, [r4, 16])          # u[4] = r = sigma^2 + jitter^2
    vadd(s0, s28, s29)
    vsub(s0, s0, s7)            # z0 = heading + declination - yaw
    vldr(s1, [r2, 20])          # pi's float32
    vldr(s2, [r2, 56])          # and its rest
    vadd(s3, s1, s1)            # 2 pi: the same two, doubled (exact)
    vadd(s4, s2, s2)
    vcmp(s0, s1)
    vmrs(APSR_nzcv, FPSCR)
    ble(NOT_ABOVE)
    vsub(s0, s0, s3)
    vsub(s0, s0, s4)
    b(WRAPPED)
    label(NOT_ABOVE)
    vneg(s1, s1)
    vcmp(s0, s1)
    vmrs(APSR_nzcv, FPSCR)
    bgt(WRAPPED)
    vadd(s0, s0, s3)
    vadd(s0, s0, s4)
    label(WRAPPED)
    ldr(r5, [r0, 12])           # the slow states: [3] the magnetometer's error
    vldr(s1, [r5, 12])
    vsub(s0, s0, s1)
    vstr(s0, [r4, 12])          # u[3] = z
    # H = (C g) x (C m_b), g = d atan2(-e, n) / d m_b: k = 1 / (n^2 + e^2), g = (e cp k,
    # (e sr sp - n cr) k, (e cr sp + n sr) k)
    vmul(s0, s26, s26)
    vmul(s1, s27, s27)
    vadd(s0, s0, s1)
    vdiv(s0, s20, s0)           # k
    vmul(s16, s27, s25)
    vmul(s16, s16, s0)          # g0
    vmul(s17, s27, s22)
    vmul(s17, s17, s24)
    vmul(s1, s26, s23)
    vsub(s17, s17, s1)
    vmul(s17, s17, s0)          # g1
    vmul(s18, s27, s23)
    vmul(s18, s18, s24)
    vmul(s1, s26, s22)
    vadd(s18, s18, s1)
    vmul(s18, s18, s0)          # g2
    vldr(s19, [r1, 0])
    vldr(s20, [r1, 4])
    vldr(s21, [r1, 8])
    mov(r5, r1)
    add(r5, 36)                 # row i of C_nb
    mov(r6, r1)
    add(r6, 96)                 # u_i, then mn_i 12 bytes on
    mov(r7, 3)
    label(ROWS)
    vldr(s1, [r5, 0])
    vldr(s2, [r5, 4])
    vldr(s3, [r5, 8])
    vmul(s4, s1, s16)
    vmul(s5, s2, s17)
    vadd(s4, s4, s5)
    vmul(s5, s3, s18)
    vadd(s4, s4, s5)
    vstr(s4, [r6, 0])           # u_i = c_i0 g0 + c_i1 g1 + c_i2 g2
    vmul(s4, s1, s19)
    vmul(s5, s2, s20)
    vadd(s4, s4, s5)
    vmul(s5, s3, s21)
    vadd(s4, s4, s5)
    vstr(s4, [r6, 12])          # mn_i = c_i0 m0 + c_i1 m1 + c_i2 m2
    add(r5, 12)
    add(r6, 4)
    sub(r7, 1)
    bne(ROWS)
    vldr(s1, [r1, 96])
    vldr(s2, [r1, 100])
    vldr(s3, [r1, 104])         # u = C g
    vldr(s4, [r1, 108])
    vldr(s5, [r1, 112])
    vldr(s6, [r1, 116])         # m_n = C m_b
    vmul(s7, s2, s6)
    vmul(s8, s3, s5)
    vsub(s7, s7, s8)
    vstr(s7, [r4, 24])          # u[6] = u1 mn2 - u2 mn1
    vmul(s7, s3, s4)
    vmul(s8, s1, s6)
    vsub(s7, s7, s8)
    vstr(s7, [r4, 28])          # u[7] = u2 mn0 - u0 mn2
    vmul(s7, s1, s5)
    vmul(s8, s2, s4)
    vsub(s7, s7, s8)
    vstr(s7, [r4, 32])          # u[8] = u0 mn1 - u1 mn0
    vldr(s7, [r2, 4])
    vstr(s7, [r4, 36])          # u[9] = 1: the magnetometer's error state
    b(END)

    # -- s7 = atan2(s0, s1) [rad]; s0, s1 kept; uses s2..s14, r5..r7.  pi/4, pi/2, pi as their
    # float32 and the rest (EK_*_LO), added where the rest is not lost (fdlibm's hi/lo way)
    label(ATAN2)
    vmov(r5, s0)
    lsl(r5, r5, 1)
    lsr(r5, r5, 1)              # |y|'s bits
    vmov(r6, s1)
    lsl(r6, r6, 1)
    lsr(r6, r6, 1)              # |x|'s bits
    mov(r7, 0)
    cmp(r5, r6)                 # as integers: as the magnitudes
    bhi(SWAP)
    vmov(s4, r5)                # num = |y|, den = |x|
    vmov(s5, r6)
    b(REDUCED)
    label(SWAP)
    vmov(s4, r6)                # num = |x|, den = |y|: the angle from pi/2
    vmov(s5, r5)
    mov(r7, 1)
    label(REDUCED)
    vldr(s7, [r2, 0])           # 0.0 (both zero: the angle 0, then the signs' quadrant)
    vcmp(s5, s7)
    vmrs(APSR_nzcv, FPSCR)
    beq(QUADRANT)
    vldr(s8, [r2, 8])           # tan(pi/8)
    vmul(s9, s8, s5)
    vcmp(s4, s9)
    vmrs(APSR_nzcv, FPSCR)
    bgt(UPPER)
    vdiv(s10, s4, s5)           # z = num / den, the base 0
    vldr(s11, [r2, 0])
    b(POLY)
    label(UPPER)
    vsub(s12, s4, s5)
    vadd(s13, s4, s5)
    vdiv(s10, s12, s13)         # z = (num - den) / (num + den), the base pi/4 (its float32 + the rest)
    vldr(s11, [r2, 12])
    vldr(s6, [r2, 48])
    b(POLY_LO)
    label(POLY)
    vldr(s6, [r2, 0])
    label(POLY_LO)
    vmul(s12, s10, s10)         # z^2
    vldr(s13, [r2, 24])
    vldr(s14, [r2, 28])
    vmul(s13, s13, s12)
    vadd(s13, s13, s14)
    vldr(s14, [r2, 32])
    vmul(s13, s13, s12)
    vadd(s13, s13, s14)
    vldr(s14, [r2, 36])
    vmul(s13, s13, s12)
    vadd(s13, s13, s14)         # ((c3 z^2 + c2) z^2 + c1) z^2 + c0
    vmul(s13, s13, s12)
    vmul(s13, s13, s10)
    vadd(s13, s13, s10)         # atan(z) = p z^2 z + z
    vadd(s13, s13, s6)
    vadd(s7, s11, s13)          # base + (atan(z) + the base's rest)
    label(QUADRANT)
    cmp(r7, 0)
    beq(NOT_SWAPPED)
    vldr(s8, [r2, 52])
    vsub(s7, s7, s8)
    vldr(s8, [r2, 16])
    vsub(s7, s8, s7)            # pi/2 - a = pi/2's float32 - (a - its rest)
    label(NOT_SWAPPED)
    vmov(r5, s1)
    cmp(r5, 0)
    bge(X_PLUS)                 # x's sign bit clear
    vldr(s8, [r2, 56])
    vsub(s7, s7, s8)
    vldr(s8, [r2, 20])
    vsub(s7, s8, s7)            # pi - a, likewise
    label(X_PLUS)
    vmov(r5, s0)
    cmp(r5, 0)
    bge(Y_PLUS)
    vneg(s7, s7)
    label(Y_PLUS)
    bx(lr)
    label(END)
