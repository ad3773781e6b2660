"""The output's standard deviations and Euler angles on a Cortex-M4F's FPU: MicroPython's inline
assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``); ``NavOutput.fill`` runs ``sigmas`` and ``euler`` there
and its bytecode elsewhere.  ``sigmas``: the bytecode's operations, sqrt(max(0, P_jj)) -- VSQRT.F32
rounds as the board's ``math.sqrt`` (IEEE, correctly rounded) -- and for the attitude the division
by DEG (VDIV.F32, as the bytecode's float32 ``/``), so the values are bit-identical to the
bytecode's; and no float object is made (the bytecode made 21 a message, 336 B).  ``euler``: its
own float32 atan2 and asin, within ~2.4 float32 steps of the true angles (libm's on the board: 4.3),
not libm's bits (docs/m4_float32.md, "The Euler angles on the FPU").
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def sigmas(r0, r1, r2, r3):
    """out[19 + k] = sqrt(max(0, P[src[k]])) for k < 9, divided by k[1] (DEG) for k >= 6 (the
    attitude [deg]).  r0: P (float32), r1: out (float32), r2: src (uint16 word indices), r3: k
    (float32: 0.0, DEG).  A P_jj that is not > 0 (negative, -0, NaN) gives 0, as ``max(0.0, x)``."""
    vldr(s3, [r3, 4])           # DEG
    mov(r4, 0)                  # k
    add(r1, 76)                 # &out[19]
    label(LOOP)
    ldrh(r5, [r2, 0])
    lsl(r5, r5, 2)
    add(r5, r0, r5)
    vldr(s0, [r5, 0])           # P_jj
    vldr(s2, [r3, 0])           # 0.0
    vcmp(s0, s2)
    vmrs(APSR_nzcv, FPSCR)
    bgt(POSITIVE)
    vldr(s0, [r3, 0])
    label(POSITIVE)
    vsqrt(s0, s0)
    cmp(r4, 6)
    blt(STORE)
    vdiv(s0, s0, s3)
    label(STORE)
    vstr(s0, [r1, 0])
    add(r1, 4)
    add(r2, 2)
    add(r4, 1)
    cmp(r4, 9)
    blt(LOOP)


# the constants of ``euler`` (``EULER_K``): their float32 words by index
(EK_ZERO, EK_ONE, EK_TAN_PI8, EK_PI4, EK_PI2, EK_PI, EK_C3, EK_C2, EK_C1, EK_C0, EK_DEG, EK_360,
 EK_PI4_LO, EK_PI2_LO, EK_PI_LO) = range(15)


@micropython.asm_thumb
def euler(r0, r1, r2, r3):
    """out[16..18] = roll, pitch, yaw [deg] (the yaw 0..360) from C_nb's entries c21, c22, c20, c10,
    c00 at r0 + r3 (bytes): ``euler_from_entries`` then ``NavOutput._angles``, with float32 atan2 and
    asin of this kernel's own (docs/m4_float32.md): atan2 by octant reduction and Cephes' atanf
    polynomial (|z| <= tan(pi/8)), the quadrant from the signs' bits (libm's for +-0); asin(c) as
    atan2(c, sqrt((1 - c)(1 + c))), c clamped to [-1, 1] as the bytecode clamps it.  r1: out
    (float32), r2: ``EULER_K`` (float32).  No float object (the bytecode's ~20 a fill)."""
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
