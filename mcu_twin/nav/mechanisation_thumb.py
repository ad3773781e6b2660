"""The strapdown step on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``); ``Mechanisation.step`` runs ``step`` there and
``Mechanisation.advance`` -- the same operations in the same order -- elsewhere.  VMUL, VADD, VSUB,
VDIV and VSQRT.F32 round as the bytecode's float32 operations (never fused), so the board's state
is bit-identical to its bytecode's; and no float object is made (the bytecode made ~350 a step,
5.7 KB).  The rotation's sine and cosine are ``attitude.qrot``'s series, which both evaluate;
a rotation beyond it (|w dt| >= 0.05 rad, 5 rad/s) returns 0 before anything is written, and
the bytecode takes that step.

``step(table, i4, 0)``: ``table`` = ``scale_thumb.table`` of the arrays (in this order) st, w_in, f_in,
w_prev, f_prev, bg, ba, v, q, c, fn, plat, plon, et, h_t, h_lat, h_lon, h_lat_lo, h_lon_lo, h_h,
h_vn, h_ve (``Mechanisation``; float32), DCM_PROGRAM, ``history_sources``; ``i4``: the history slot [bytes].  ``st`` as
``mechanisation.ST_*``: [0] dt, [1] h (in and out), [2] t, [3..14] 0.5, 1.0, 2.0, R2D, the
series' bound and coefficients QC1-3, QS1-3, DEG, [16..] scratch: w 64, f 76, the body rotation 88,
q . that 104, the frame's rotation 120, the new velocity 136 [bytes]; out: lat, lon [rad] 160, 164.
``step(table, -2, x)``: ``Mechanisation.correct``'s arithmetic with the error state ``x``
(float32), st 224 R_M, 228 R_N, 232 cos(lat) in (the bytecode's); 0 (nothing written) beyond the
series.  ``step(table, -1, 0)``: the output's extrapolation (``Mechanisation.extrapolate``, the same
operations): in st 224 dt, 228 the body rate; scratch 192, 208; out 240 lat, 248 lon [deg]
two-floats, 256 h, 260 the five C_nb entries the Euler angles take (their atan2/asin stay the
bytecode's); 0 beyond the series.
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402

from array import array  # noqa: E402

from mcu_twin.boards.memory import addressof  # noqa: E402
from mcu_twin.dsp.scale_thumb import table  # noqa: E402,F401  (the argument table's maker)

# C_nb's entries (attitude.dcm_into) for ``step``: per entry the byte offsets in q of a, b, c, d and
# the flags (1: q_a q_b - q_c q_d, else +; 2: 1 - 2 (...), else 2 (...)); q = (w, x, y, z)
_W, _X, _Y, _Z = 0, 4, 8, 12


def history_sources(st, plat, plon, v):
    """The addresses of the words ``step`` writes into the history's arrays, in their order: t,
    lat hi, lon hi, lat lo, lon lo, h (the new ones: ``st``'s), v_N, v_E (``table``'s last entry)."""
    s, a, o, w = addressof(st), addressof(plat), addressof(plon), addressof(v)
    return array("I", [s + 8, a, o, a + 4, o + 4, s + 4, w, w + 4])


DCM_PROGRAM = bytearray((_Y, _Y, _Z, _Z, 2, _X, _Y, _W, _Z, 1, _X, _Z, _W, _Y, 0,
                         _X, _Y, _W, _Z, 0, _X, _X, _Z, _Z, 2, _Y, _Z, _W, _X, 1,
                         _X, _Z, _W, _Y, 1, _Y, _Z, _W, _X, 0, _X, _X, _Y, _Y, 2))


@micropython.asm_thumb
def step(r0, r1, r2):
    mov(r3, r2)                 # ``correct``'s error state
    ldr(r2, [r0, 0])            # st
    cmp(r1, 0)
    blt_w(EXTRA)                # r1 < 0: the output's extrapolation or a correction, not a step
    vldr(s15, [r2, 0])          # dt
    vldr(s14, [r2, 12])         # 0.5
    # w = 0.5 (w_in + w_prev) - bg, f = 0.5 (f_in + f_prev) - ba (the trapezoid less the bias)
    ldr(r3, [r0, 4])
    ldr(r4, [r0, 12])
    ldr(r5, [r0, 20])
    mov(r6, r2)
    add(r6, 64)
    bl(TRAPEZOID)
    ldr(r3, [r0, 8])
    ldr(r4, [r0, 16])
    ldr(r5, [r0, 24])
    mov(r6, r2)
    add(r6, 76)
    bl(TRAPEZOID)
    # the body rotation qrot(w dt) into st 88: its series, or back to the bytecode
    vldr(s0, [r2, 64])
    vmul(s0, s0, s15)
    vldr(s1, [r2, 68])
    vmul(s1, s1, s15)
    vldr(s2, [r2, 72])
    vmul(s2, s2, s15)
    mov(r6, r2)
    add(r6, 88)
    bl(QROT)
    cmp(r7, 0)
    beq(OUT)
    # the frame's rotation qrot(-(w_ie + w_en) dt) into st 120
    ldr(r3, [r0, 52])           # et
    vldr(s0, [r3, 28])
    vneg(s0, s0)
    vmul(s0, s0, s15)
    vldr(s1, [r3, 32])
    vneg(s1, s1)
    vmul(s1, s1, s15)
    vldr(s2, [r3, 36])
    vneg(s2, s2)
    vmul(s2, s2, s15)
    mov(r6, r2)
    add(r6, 120)
    bl(QROT)
    cmp(r7, 0)
    bne(GO)
    label(OUT)
    mov(r0, 0)
    b(END)
    label(GO)
    # keep_sample: this sample starts the next interval
    ldr(r3, [r0, 4])
    ldr(r4, [r0, 12])
    ldr(r5, [r0, 8])
    ldr(r6, [r0, 16])
    mov(r7, 3)
    label(KL)
    vldr(s0, [r3, 0])
    vstr(s0, [r4, 0])
    vldr(s0, [r5, 0])
    vstr(s0, [r6, 0])
    add(r3, r3, 4)
    add(r4, r4, 4)
    add(r5, r5, 4)
    add(r6, r6, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(KL)
    # f in the mid-interval body frame: f + (h x f), h = 0.5 w dt; back into st 76
    vldr(s0, [r2, 64])
    vmul(s0, s14, s0)
    vmul(s0, s0, s15)           # hx
    vldr(s1, [r2, 68])
    vmul(s1, s14, s1)
    vmul(s1, s1, s15)           # hy
    vldr(s2, [r2, 72])
    vmul(s2, s14, s2)
    vmul(s2, s2, s15)           # hz
    vldr(s3, [r2, 76])
    vldr(s4, [r2, 80])
    vldr(s5, [r2, 84])
    vmul(s6, s1, s5)
    vadd(s6, s3, s6)
    vmul(s7, s2, s4)
    vsub(s6, s6, s7)            # fx + hy fz - hz fy
    vmul(s8, s2, s3)
    vadd(s8, s4, s8)
    vmul(s7, s0, s5)
    vsub(s8, s8, s7)            # fy + hz fx - hx fz
    vmul(s9, s0, s4)
    vadd(s9, s5, s9)
    vmul(s7, s1, s3)
    vsub(s9, s9, s7)            # fz + hx fy - hy fx
    vstr(s6, [r2, 76])
    vstr(s8, [r2, 80])
    vstr(s9, [r2, 84])
    # c = C_nb(q) (attitude.dcm_into), entry by entry as DCM_PROGRAM says
    vldr(s12, [r2, 20])         # 2.0
    vldr(s13, [r2, 16])         # 1.0
    ldr(r3, [r0, 32])           # q
    ldr(r4, [r0, 36])           # c
    ldr(r5, [r0, 88])           # the program
    mov(r7, 9)
    label(DL)
    ldrb(r6, [r5, 0])
    add(r6, r3, r6)
    vldr(s0, [r6, 0])
    ldrb(r6, [r5, 1])
    add(r6, r3, r6)
    vldr(s1, [r6, 0])
    vmul(s4, s0, s1)            # q_a q_b
    ldrb(r6, [r5, 2])
    add(r6, r3, r6)
    vldr(s0, [r6, 0])
    ldrb(r6, [r5, 3])
    add(r6, r3, r6)
    vldr(s1, [r6, 0])
    vmul(s5, s0, s1)            # q_c q_d
    ldrb(r6, [r5, 4])
    lsr(r6, r6, 1)              # carry: the flag "minus"; r6: the flag "diagonal"
    bcs(DSUB)
    vadd(s4, s4, s5)
    b(DMUL)
    label(DSUB)
    vsub(s4, s4, s5)
    label(DMUL)
    vmul(s4, s12, s4)           # 2 (...)
    cmp(r6, 0)
    beq(DST)
    vsub(s4, s13, s4)           # 1 - 2 (...)
    label(DST)
    vstr(s4, [r4, 0])
    add(r4, r4, 4)
    add(r5, r5, 5)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(DL)
    # fn = c f
    ldr(r3, [r0, 36])
    ldr(r4, [r0, 40])
    vldr(s6, [r2, 76])
    vldr(s7, [r2, 80])
    vldr(s8, [r2, 84])
    mov(r7, 3)
    label(NL)
    vldr(s0, [r3, 0])
    vmul(s0, s0, s6)
    vldr(s1, [r3, 4])
    vmul(s1, s1, s7)
    vadd(s0, s0, s1)
    vldr(s1, [r3, 8])
    vmul(s1, s1, s8)
    vadd(s0, s0, s1)
    vstr(s0, [r4, 0])
    add(r3, 12)
    add(r4, r4, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(NL)
    # the new velocity into st 136: v + (fn - (2 w_ie + w_en) x v + g down) dt
    ldr(r3, [r0, 28])           # v
    ldr(r4, [r0, 40])           # fn
    ldr(r5, [r0, 52])           # et
    vldr(s0, [r3, 0])
    vldr(s1, [r3, 4])
    vldr(s2, [r3, 8])
    vldr(s3, [r5, 16])          # cx
    vldr(s4, [r5, 20])          # cy
    vldr(s5, [r5, 24])          # cz
    vmul(s6, s4, s2)
    vmul(s7, s5, s1)
    vsub(s6, s6, s7)
    vldr(s7, [r4, 0])
    vsub(s6, s7, s6)
    vmul(s6, s6, s15)
    vadd(s6, s0, s6)
    vstr(s6, [r2, 136])
    vmul(s6, s5, s0)
    vmul(s7, s3, s2)
    vsub(s6, s6, s7)
    vldr(s7, [r4, 4])
    vsub(s6, s7, s6)
    vmul(s6, s6, s15)
    vadd(s6, s1, s6)
    vstr(s6, [r2, 140])
    vmul(s6, s3, s1)
    vmul(s7, s4, s0)
    vsub(s6, s6, s7)
    vldr(s7, [r4, 8])
    vsub(s6, s7, s6)
    vldr(s7, [r5, 12])          # g
    vadd(s6, s6, s7)
    vmul(s6, s6, s15)
    vadd(s6, s2, s6)
    vstr(s6, [r2, 144])
    # the attitude: q . body rotation into st 104, then frame rotation . that, normalised, into q
    ldr(r3, [r0, 32])
    mov(r4, r2)
    add(r4, 88)
    mov(r5, r2)
    add(r5, 104)
    bl(QMUL)
    mov(r3, r2)
    add(r3, 120)
    mov(r4, r2)
    add(r4, 104)
    ldr(r5, [r0, 32])
    bl(QMUL)
    ldr(r3, [r0, 32])
    mov(r4, r3)
    bl(NORM)
    # the position: plat += 0.5 (v0 + n0) / (R_M + h) dt R2D, plon += 0.5 (v1 + n1) / ((R_N + h) cos) dt R2D
    ldr(r3, [r0, 28])           # v
    ldr(r5, [r0, 52])           # et
    vldr(s3, [r2, 4])           # h
    vldr(s4, [r2, 24])          # R2D
    vldr(s0, [r3, 0])
    vldr(s1, [r2, 136])
    vadd(s0, s0, s1)
    vmul(s0, s14, s0)
    vldr(s2, [r5, 0])
    vadd(s2, s2, s3)
    vdiv(s0, s0, s2)
    vmul(s0, s0, s15)
    vmul(s0, s0, s4)
    ldr(r4, [r0, 44])
    bl(TWOSUM)
    vldr(s0, [r3, 4])
    vldr(s1, [r2, 140])
    vadd(s0, s0, s1)
    vmul(s0, s14, s0)
    vldr(s2, [r5, 4])
    vadd(s2, s2, s3)
    vldr(s1, [r5, 8])
    vmul(s2, s2, s1)
    vdiv(s0, s0, s2)
    vmul(s0, s0, s15)
    vmul(s0, s0, s4)
    ldr(r4, [r0, 48])
    bl(TWOSUM)
    # h -= 0.5 (v2 + n2) dt; v = the new velocity
    vldr(s0, [r3, 8])
    vldr(s1, [r2, 144])
    vadd(s0, s0, s1)
    vmul(s0, s14, s0)
    vmul(s0, s0, s15)
    vsub(s3, s3, s0)
    vstr(s3, [r2, 4])
    vldr(s0, [r2, 136])
    vstr(s0, [r3, 0])
    vldr(s0, [r2, 140])
    vstr(s0, [r3, 4])
    vldr(s0, [r2, 144])
    vstr(s0, [r3, 8])
    # the history at slot r1: each of its arrays (table 56..84) from its source word (table 92)
    ldr(r3, [r0, 92])
    mov(r5, r0)
    add(r5, 56)
    mov(r7, 8)
    label(HL)
    ldr(r6, [r3, 0])
    vldr(s0, [r6, 0])
    ldr(r6, [r5, 0])
    add(r6, r6, r1)
    vstr(s0, [r6, 0])
    add(r3, r3, 4)
    add(r5, r5, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(HL)
    bl(SYNC)
    mov(r0, 1)
    b(END)

    # -- lat, lon [rad] = (hi + lo) DEG into st 160, 164 (``Mechanisation._sync``)
    label(SYNC)
    ldr(r4, [r0, 44])           # plat
    ldr(r5, [r0, 48])           # plon
    vldr(s1, [r2, 56])          # DEG
    vldr(s0, [r4, 0])
    vldr(s2, [r4, 4])
    vadd(s0, s0, s2)
    vmul(s0, s0, s1)
    vstr(s0, [r2, 160])
    vldr(s0, [r5, 0])
    vldr(s2, [r5, 4])
    vadd(s0, s0, s2)
    vmul(s0, s0, s1)
    vstr(s0, [r2, 164])
    bx(lr)

    # -- attitude.qnormalize(r3) into r4 (may be r3)
    label(NORM)
    vldr(s0, [r3, 0])
    vldr(s1, [r3, 4])
    vldr(s2, [r3, 8])
    vldr(s3, [r3, 12])
    vmul(s4, s0, s0)
    vmul(s5, s1, s1)
    vadd(s4, s4, s5)
    vmul(s5, s2, s2)
    vadd(s4, s4, s5)
    vmul(s5, s3, s3)
    vadd(s4, s4, s5)
    vsqrt(s4, s4)
    vdiv(s0, s0, s4)
    vdiv(s1, s1, s4)
    vdiv(s2, s2, s4)
    vdiv(s3, s3, s4)
    vstr(s0, [r4, 0])
    vstr(s1, [r4, 4])
    vstr(s2, [r4, 8])
    vstr(s3, [r4, 12])
    bx(lr)

    # -- r4[i] += r5[i], i < 3
    label(ADD3)
    mov(r7, 3)
    label(A3L)
    vldr(s0, [r4, 0])
    vldr(s1, [r5, 0])
    vadd(s0, s0, s1)
    vstr(s0, [r4, 0])
    add(r4, r4, 4)
    add(r5, r5, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(A3L)
    bx(lr)

    # -- r6[i] = 0.5 (r3[i] + r4[i]) - r5[i], i < 3
    label(TRAPEZOID)
    mov(r7, 3)
    label(TL)
    vldr(s0, [r3, 0])
    vldr(s1, [r4, 0])
    vadd(s0, s0, s1)
    vmul(s0, s14, s0)
    vldr(s1, [r5, 0])
    vsub(s0, s0, s1)
    vstr(s0, [r6, 0])
    add(r3, r3, 4)
    add(r4, r4, 4)
    add(r5, r5, 4)
    add(r6, r6, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(TL)
    bx(lr)

    # -- qrot's series of (s0, s1, s2) into r6[0..3]; r7 = 1, or 0 (nothing written) beyond it
    label(QROT)
    vmul(s3, s0, s0)
    vmul(s4, s1, s1)
    vadd(s3, s3, s4)
    vmul(s4, s2, s2)
    vadd(s3, s3, s4)            # a2
    mov(r7, 0)
    vldr(s4, [r2, 28])
    vcmp(s3, s4)
    vmrs(APSR_nzcv, FPSCR)
    bmi(QS)                     # a2 < the bound (a NaN is not)
    bx(lr)
    label(QS)
    vldr(s5, [r2, 52])
    vmul(s5, s3, s5)
    vldr(s6, [r2, 48])
    vsub(s5, s6, s5)
    vmul(s5, s3, s5)
    vldr(s6, [r2, 44])
    vsub(s5, s6, s5)
    vmul(s5, s3, s5)
    vsub(s5, s14, s5)           # s = QS0 - a2 (QS1 - a2 (QS2 - a2 QS3))
    vldr(s6, [r2, 40])
    vmul(s6, s3, s6)
    vldr(s7, [r2, 36])
    vsub(s6, s7, s6)
    vmul(s6, s3, s6)
    vldr(s7, [r2, 32])
    vsub(s6, s7, s6)
    vmul(s6, s3, s6)
    vldr(s7, [r2, 16])
    vsub(s6, s7, s6)            # 1 - a2 (QC1 - a2 (QC2 - a2 QC3))
    vstr(s6, [r6, 0])
    vmul(s7, s0, s5)
    vstr(s7, [r6, 4])
    vmul(s7, s1, s5)
    vstr(s7, [r6, 8])
    vmul(s7, s2, s5)
    vstr(s7, [r6, 12])
    mov(r7, 1)
    bx(lr)

    # -- attitude.qmul(a = r3, b = r4) into r5 (may be a)
    label(QMUL)
    vldr(s0, [r3, 0])
    vldr(s1, [r3, 4])
    vldr(s2, [r3, 8])
    vldr(s3, [r3, 12])
    vldr(s4, [r4, 0])
    vldr(s5, [r4, 4])
    vldr(s6, [r4, 8])
    vldr(s7, [r4, 12])
    vmul(s8, s0, s4)
    vmul(s9, s1, s5)
    vsub(s8, s8, s9)
    vmul(s9, s2, s6)
    vsub(s8, s8, s9)
    vmul(s9, s3, s7)
    vsub(s8, s8, s9)            # a0 b0 - a1 b1 - a2 b2 - a3 b3
    vmul(s10, s0, s5)
    vmul(s9, s1, s4)
    vadd(s10, s10, s9)
    vmul(s9, s2, s7)
    vadd(s10, s10, s9)
    vmul(s9, s3, s6)
    vsub(s10, s10, s9)          # a0 b1 + a1 b0 + a2 b3 - a3 b2
    vmul(s11, s0, s6)
    vmul(s9, s1, s7)
    vsub(s11, s11, s9)
    vmul(s9, s2, s4)
    vadd(s11, s11, s9)
    vmul(s9, s3, s5)
    vadd(s11, s11, s9)          # a0 b2 - a1 b3 + a2 b0 + a3 b1
    vmul(s12, s0, s7)
    vmul(s9, s1, s6)
    vadd(s12, s12, s9)
    vmul(s9, s2, s5)
    vsub(s12, s12, s9)
    vmul(s9, s3, s4)
    vadd(s12, s12, s9)          # a0 b3 + a1 b2 - a2 b1 + a3 b0
    vstr(s8, [r5, 0])
    vstr(s10, [r5, 4])
    vstr(s11, [r5, 8])
    vstr(s12, [r5, 12])
    bx(lr)

    # -- twofloat.add(r4 = [hi, lo], s0) (TwoSum)
    label(TWOSUM)
    vldr(s5, [r4, 0])
    vadd(s6, s5, s0)            # s = hi + d
    vsub(s7, s6, s5)            # bb = s - hi
    vsub(s8, s6, s7)
    vsub(s8, s5, s8)            # hi - (s - bb)
    vsub(s9, s0, s7)            # d - bb
    vadd(s8, s8, s9)            # e
    vldr(s9, [r4, 4])
    vadd(s9, s9, s8)            # lo = p[1] + e
    vadd(s10, s6, s9)           # t = s + lo
    vsub(s11, s10, s6)
    vsub(s11, s9, s11)          # lo - (t - s)
    vstr(s11, [r4, 4])
    vstr(s10, [r4, 0])
    bx(lr)

    # -- ``Mechanisation.extrapolate``'s arithmetic (r1 < 0): st 224 dt, 228 the body rate in; out:
    # 240 lat, 248 lon [deg] two-floats, 256 h, 260.. the five C_nb entries of the Euler angles
    label(EXTRA)
    vldr(s14, [r2, 12])         # 0.5 (the series' QS0)
    add(r1, 1)
    cmp(r1, 0)
    blt_w(CORRECT)              # -2: a correction
    vldr(s15, [r2, 224])        # dt
    ldr(r3, [r0, 20])           # bg
    vldr(s0, [r2, 228])
    vldr(s1, [r3, 0])
    vsub(s0, s0, s1)
    vmul(s0, s0, s15)
    vldr(s1, [r2, 232])
    vldr(s2, [r3, 4])
    vsub(s1, s1, s2)
    vmul(s1, s1, s15)
    vldr(s2, [r2, 236])
    vldr(s3, [r3, 8])
    vsub(s2, s2, s3)
    vmul(s2, s2, s15)
    mov(r6, r2)
    add(r6, 192)
    bl(QROT)                    # qrot((w - bg) dt) into st 192, or back to the bytecode
    cmp(r7, 0)
    bne(XGO)
    mov(r0, 0)
    b(END)
    label(XGO)
    ldr(r3, [r0, 32])
    mov(r4, r2)
    add(r4, 192)
    mov(r5, r2)
    add(r5, 208)
    bl(QMUL)                    # q . that into st 208
    # lat, lon = the position + v dt / (R_M + h) R2D, v dt / ((R_N + h) cos) R2D
    ldr(r4, [r0, 44])           # plat
    ldr(r5, [r0, 48])           # plon
    vldr(s0, [r4, 0])
    vstr(s0, [r2, 240])
    vldr(s0, [r4, 4])
    vstr(s0, [r2, 244])
    vldr(s0, [r5, 0])
    vstr(s0, [r2, 248])
    vldr(s0, [r5, 4])
    vstr(s0, [r2, 252])
    ldr(r3, [r0, 28])           # v
    ldr(r5, [r0, 52])           # et
    vldr(s3, [r2, 4])           # h
    vldr(s4, [r2, 24])          # R2D
    vldr(s0, [r3, 0])
    vmul(s0, s0, s15)
    vldr(s2, [r5, 0])
    vadd(s2, s2, s3)
    vdiv(s0, s0, s2)
    vmul(s0, s0, s4)
    mov(r4, r2)
    add(r4, 240)
    bl(TWOSUM)
    vldr(s0, [r3, 4])
    vmul(s0, s0, s15)
    vldr(s2, [r5, 4])
    vadd(s2, s2, s3)
    vldr(s1, [r5, 8])
    vmul(s2, s2, s1)
    vdiv(s0, s0, s2)
    vmul(s0, s0, s4)
    mov(r4, r2)
    add(r4, 248)
    bl(TWOSUM)
    vldr(s0, [r3, 8])
    vmul(s0, s0, s15)
    vsub(s0, s3, s0)
    vstr(s0, [r2, 256])         # h - v_D dt
    # attitude.euler_from_quat's five entries of C_nb: 2 (yz + wx), 1 - 2 (xx + yy), 2 (xz - wy),
    # 2 (xy + wz), 1 - 2 (yy + zz)
    vldr(s12, [r2, 20])         # 2.0
    vldr(s13, [r2, 16])         # 1.0
    vldr(s0, [r2, 208])
    vldr(s1, [r2, 212])
    vldr(s2, [r2, 216])
    vldr(s3, [r2, 220])
    vmul(s4, s2, s3)
    vmul(s5, s0, s1)
    vadd(s4, s4, s5)
    vmul(s4, s12, s4)
    vstr(s4, [r2, 260])
    vmul(s4, s1, s1)
    vmul(s5, s2, s2)
    vadd(s4, s4, s5)
    vmul(s4, s12, s4)
    vsub(s4, s13, s4)
    vstr(s4, [r2, 264])
    vmul(s4, s1, s3)
    vmul(s5, s0, s2)
    vsub(s4, s4, s5)
    vmul(s4, s12, s4)
    vstr(s4, [r2, 268])
    vmul(s4, s1, s2)
    vmul(s5, s0, s3)
    vadd(s4, s4, s5)
    vmul(s4, s12, s4)
    vstr(s4, [r2, 272])
    vmul(s4, s2, s2)
    vmul(s5, s3, s3)
    vadd(s4, s4, s5)
    vmul(s4, s12, s4)
    vsub(s4, s13, s4)
    vstr(s4, [r2, 276])
    mov(r0, 1)
    b(END)

    # -- ``Mechanisation.correct``'s arithmetic (r1 = -2; r3: the error state x, float32): st 224
    # R_M, 228 R_N, 232 cos(lat) in (the bytecode's); the position, h, v, the biases, q and lat/lon
    label(CORRECT)
    mov(r1, r3)
    vldr(s0, [r1, 24])          # x[IA..IA+2]
    vldr(s1, [r1, 28])
    vldr(s2, [r1, 32])
    mov(r6, r2)
    add(r6, 192)
    bl(QROT)                    # qrot(phi) into st 192, or back to the bytecode
    cmp(r7, 0)
    bne(CGO)
    mov(r0, 0)
    b(END)
    label(CGO)
    vldr(s3, [r2, 4])           # h
    vldr(s4, [r2, 24])          # R2D
    vldr(s0, [r1, 0])
    vldr(s2, [r2, 224])
    vadd(s2, s2, s3)
    vdiv(s0, s0, s2)
    vmul(s0, s0, s4)
    ldr(r4, [r0, 44])
    bl(TWOSUM)                  # plat += x0 / (R_M + h) R2D
    vldr(s0, [r1, 4])
    vldr(s2, [r2, 228])
    vadd(s2, s2, s3)
    vldr(s1, [r2, 232])
    vmul(s2, s2, s1)
    vdiv(s0, s0, s2)
    vmul(s0, s0, s4)
    ldr(r4, [r0, 48])
    bl(TWOSUM)                  # plon += x1 / ((R_N + h) cos) R2D
    vldr(s0, [r1, 8])
    vsub(s3, s3, s0)
    vstr(s3, [r2, 4])           # h -= x2
    ldr(r4, [r0, 28])
    mov(r5, r1)
    add(r5, 12)
    bl(ADD3)                    # v += x[IV..]
    ldr(r4, [r0, 20])
    mov(r5, r1)
    add(r5, 36)
    bl(ADD3)                    # bg += x[IBG..]
    ldr(r4, [r0, 24])
    mov(r5, r1)
    add(r5, 48)
    bl(ADD3)                    # ba += x[IBA..]
    mov(r3, r2)
    add(r3, 192)
    ldr(r4, [r0, 32])
    mov(r5, r2)
    add(r5, 208)
    bl(QMUL)                    # qrot(phi) . q into st 208
    mov(r3, r2)
    add(r3, 208)
    ldr(r4, [r0, 32])
    bl(NORM)                    # normalised, into q
    bl(SYNC)
    mov(r0, 1)
    label(END)
