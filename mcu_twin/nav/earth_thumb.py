"""The Earth's terms of a latitude on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``): ``Mechanisation.earth_terms`` and the correction's
radii run ``terms`` there, ``earth.step_terms`` elsewhere -- the same expressions (docs: ``earth``)
with a float32 sine and cosine of this kernel's own, Cephes' sinf/cosf polynomials on |y| <=
pi/4 (beyond it the other one of pi/2 - |lat|, pi/2 as float32 + its rest), so no ``math``
result is a float object; measured against the double-precision values, not libm's bits
(docs/m4_float32.md, "The Earth's terms on the FPU").
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def terms(r0, r1, r2):
    """out = R_M, R_N, cos(lat) [m, m, -] and, for n = 10, g [m/s^2], 2 w_ie + w_en (3), w_ie + w_en
    (3) [rad/s] -- ``mechanisation.ET_*``'s layout, ``earth.step_terms``' expressions -- at lat
    [rad] (|lat| <= pi/2), h [m], moving at vn, ve [m/s].  r0: the addresses (``scale_thumb.table``)
    of (lat, h) (float32), v (float32: vn, ve, ...) and ``earth.THUMB_K`` (float32); r1: out
    (float32, n); r2: n (3 or 10).  No float object."""
    ldr(r3, [r0, 0])
    ldr(r4, [r0, 4])
    ldr(r5, [r0, 8])
    vldr(s16, [r3, 0])          # lat
    vldr(s17, [r3, 4])          # h
    vmov(r6, s16)
    lsl(r6, r6, 1)
    lsr(r6, r6, 1)
    vmov(s0, r6)                # |lat|
    vldr(s1, [r5, 0])           # pi/4
    mov(r7, 0)
    vcmp(s0, s1)
    vmrs(APSR_nzcv, FPSCR)
    ble(REDUCED)
    vldr(s1, [r5, 4])
    vsub(s0, s1, s0)
    vldr(s1, [r5, 8])
    vadd(s0, s0, s1)            # y = (pi/2 - |lat|) + pi/2's rest: sin and cos swap
    mov(r7, 1)
    label(REDUCED)
    vmul(s2, s0, s0)            # z = y^2
    vldr(s3, [r5, 20])
    vmul(s3, s3, s2)
    vldr(s4, [r5, 16])
    vadd(s3, s3, s4)
    vmul(s3, s3, s2)
    vldr(s4, [r5, 12])
    vadd(s3, s3, s4)
    vmul(s3, s3, s2)
    vmul(s3, s3, s0)
    vadd(s3, s3, s0)            # sin y = ((s3 z + s2) z + s1) z y + y
    vldr(s4, [r5, 32])
    vmul(s4, s4, s2)
    vldr(s5, [r5, 28])
    vadd(s4, s4, s5)
    vmul(s4, s4, s2)
    vldr(s5, [r5, 24])
    vadd(s4, s4, s5)
    vmul(s4, s4, s2)
    vmul(s4, s4, s2)
    vldr(s5, [r5, 36])
    vmul(s5, s5, s2)
    vsub(s4, s4, s5)
    vldr(s5, [r5, 40])
    vadd(s4, s4, s5)            # cos y = ((c3 z + c2) z + c1) z z - z / 2 + 1
    cmp(r7, 0)
    beq(NOT_SWAPPED)
    vmov(r6, s3)
    vmov(s18, r6)               # cos(lat) = sin y
    vmov(r6, s4)
    vmov(s19, r6)               # sin|lat| = cos y
    b(SIGN)
    label(NOT_SWAPPED)
    vmov(r6, s3)
    vmov(s19, r6)
    vmov(r6, s4)
    vmov(s18, r6)
    label(SIGN)
    vmov(r6, s16)
    cmp(r6, 0)
    bge(POSITIVE)
    vneg(s19, s19)              # sin(lat), lat's sign
    label(POSITIVE)
    # the radii: w = 1 - E2 s^2, R_N = A / sqrt(w), R_M = R_N (1 - E2) / w
    vmul(s20, s19, s19)         # s^2
    vldr(s0, [r5, 48])
    vmul(s0, s0, s20)
    vldr(s1, [r5, 40])
    vsub(s21, s1, s0)           # w
    vsqrt(s22, s21)
    vldr(s0, [r5, 44])
    vdiv(s23, s0, s22)          # R_N
    vldr(s0, [r5, 52])
    vmul(s24, s23, s0)
    vdiv(s24, s24, s21)         # R_M
    vstr(s24, [r1, 0])
    vstr(s23, [r1, 4])
    vstr(s18, [r1, 8])
    cmp(r2, 3)
    ble(END)
    # gravity: GAMMA (1 + K s^2) / sqrt(w) x (1 - (KH1 - KH2 s^2) h + KH3 h^2)
    vldr(s0, [r5, 64])
    vmul(s0, s0, s20)
    vadd(s0, s1, s0)
    vldr(s2, [r5, 60])
    vmul(s0, s2, s0)
    vdiv(s0, s0, s22)
    vldr(s2, [r5, 72])
    vmul(s2, s2, s20)
    vldr(s3, [r5, 68])
    vsub(s2, s3, s2)
    vmul(s2, s2, s17)
    vsub(s2, s1, s2)
    vldr(s3, [r5, 76])
    vmul(s3, s3, s17)
    vmul(s3, s3, s17)
    vadd(s2, s2, s3)
    vmul(s0, s0, s2)
    vstr(s0, [r1, 12])
    # w_ie = (OMEGA c, 0, -OMEGA s); w_en = (ve / (R_N + h), -vn / (R_M + h), -ve s / c / (R_N + h))
    vldr(s0, [r5, 56])
    vmul(s25, s0, s18)          # w_ie N
    vmul(s26, s0, s19)
    vneg(s26, s26)              # w_ie D
    vldr(s2, [r4, 0])           # vn
    vldr(s3, [r4, 4])           # ve
    vadd(s4, s23, s17)          # R_N + h
    vadd(s5, s24, s17)          # R_M + h
    vdiv(s6, s3, s4)            # w_en N
    vneg(s7, s2)
    vdiv(s7, s7, s5)            # w_en E
    vneg(s8, s3)
    vmul(s8, s8, s19)
    vdiv(s8, s8, s18)
    vdiv(s8, s8, s4)            # w_en D
    vldr(s9, [r5, 80])          # 2.0
    vmul(s10, s9, s25)
    vadd(s10, s10, s6)
    vstr(s10, [r1, 16])         # 2 w_ie + w_en
    mov(r6, 0)
    vmov(s11, r6)               # w_ie E = 0.0
    vmul(s10, s9, s11)
    vadd(s10, s10, s7)
    vstr(s10, [r1, 20])
    vmul(s10, s9, s26)
    vadd(s10, s10, s8)
    vstr(s10, [r1, 24])
    vadd(s10, s25, s6)
    vstr(s10, [r1, 28])         # w_ie + w_en
    vadd(s10, s11, s7)
    vstr(s10, [r1, 32])
    vadd(s10, s26, s8)
    vstr(s10, [r1, 36])
    label(END)
