"""The output's standard deviations on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``); ``NavOutput.fill`` runs ``sigmas`` there and its
bytecode elsewhere: the bytecode's operations, sqrt(max(0, P_jj)) -- VSQRT.F32 rounds as the
board's ``math.sqrt`` (IEEE, correctly rounded) -- and for the attitude the division by DEG
(VDIV.F32, as the bytecode's float32 ``/``), so the values are bit-identical to the bytecode's;
and no float object is made (the bytecode made 21 a message, 336 B).  The Euler angles:
``angles_thumb``.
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


@micropython.asm_thumb
def interval(r0, r1, r2, r3):
    """st[ST_XDT] = the output's extrapolation interval [s] as ``NavOutput.fill``'s bytecode:
    ((((ms / 1000 - IMU_DELAY) - t) + IMU_DELAY) + FRAME_DELAY) + us / 1e6, in its order, the two
    integers converted as the interpreter converts them (VCVT.F32.S32, round to nearest) -- the
    same word, no float object.  r0: ms (the newest sample's JSD time less the epoch [ms]), r1: us
    (its receipt's age, ``ticks_diff`` [us]), r2: k (float32: t, the filter's time [s], IMU_DELAY_S,
    TIME_FRAME_DELAY_S, 1000, 1e6), r3: st (float32; ``mechanisation.ST_XDT`` = 56)."""
    vmov(s0, r0)
    vcvt_f32_s32(s0, s0)
    vldr(s1, [r2, 12])
    vdiv(s0, s0, s1)
    vldr(s2, [r2, 4])
    vsub(s0, s0, s2)
    vldr(s1, [r2, 0])
    vsub(s0, s0, s1)
    vadd(s0, s0, s2)
    vldr(s1, [r2, 8])
    vadd(s0, s0, s1)
    vmov(s1, r1)
    vcvt_f32_s32(s1, s1)
    vldr(s2, [r2, 16])
    vdiv(s1, s1, s2)
    vadd(s0, s0, s1)
    vstr(s0, [r3, 224])
