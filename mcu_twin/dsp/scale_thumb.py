"""The JSD's sensor words to physical units on a Cortex-M4F's FPU: MicroPython's inline assembler
(issue 17).

Only a board has it (see ``fir_thumb``); ``Jsd._on_tick`` runs these there and the same sums in
bytecode elsewhere.  The operations of the bytecode in its order with its float32 roundings (an
integer to float32 as the interpreter converts it, VCVT.F32.S32 at round to nearest; VMUL, then
VADD/VSUB/VDIV, never fused), so the board's values are bit-identical to its bytecode's -- and no
float object is made: the bytecode makes one per operation on a board (18 a tick here).

Arguments come as a table of addresses (``table``): the inline assembler takes four registers.
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402
from array import array  # noqa: E402

from mcu_twin.boards.memory import addressof  # noqa: E402


def table(*bufs):
    """The addresses of ``bufs`` (arrays: each must live, unresized, as long as the table)."""
    return array("I", [addressof(b) for b in bufs])


@micropython.asm_thumb
def acc3(r0, r1):
    """The accelerometers' input [g] (SPEC 4.1; thesis eq. 13-14), for each axis i:
        d_ext[i] = d_acc[i] + d_rate[i] * (ticks - d_at[i])          [V] dA(tau) carried on
        y[i] = (count[i] * LSB_V - d_ext[i]) / V_PER_G                 [g]
    r0: ``table(d_acc, d_rate, d_ext, d_at, count, y, k)`` -- float32 d_acc, d_rate, d_ext, y;
    int32 d_at [ms], count [LSB]; k float32 (LSB_V [V], V_PER_G [V/g]); r1: ticks [ms]."""
    mov(r7, 0)                  # the axis' offset [bytes]
    label(AXIS)
    ldr(r2, [r0, 12])
    add(r2, r2, r7)
    ldr(r3, [r2, 0])            # d_at[i]
    sub(r3, r1, r3)             # ticks - d_at[i]
    vmov(s0, r3)
    vcvt_f32_s32(s0, s0)
    ldr(r2, [r0, 4])
    add(r2, r2, r7)
    vldr(s1, [r2, 0])           # d_rate[i]
    vmul(s1, s1, s0)
    ldr(r2, [r0, 0])
    add(r2, r2, r7)
    vldr(s2, [r2, 0])           # d_acc[i]
    vadd(s2, s2, s1)
    ldr(r2, [r0, 8])
    add(r2, r2, r7)
    vstr(s2, [r2, 0])           # d_ext[i]
    ldr(r2, [r0, 16])
    add(r2, r2, r7)
    ldr(r3, [r2, 0])            # count[i]
    vmov(s3, r3)
    vcvt_f32_s32(s3, s3)
    ldr(r2, [r0, 24])
    vldr(s4, [r2, 0])           # LSB_V
    vmul(s3, s3, s4)
    vsub(s3, s3, s2)
    vldr(s4, [r2, 4])           # V_PER_G
    vdiv(s3, s3, s4)
    ldr(r2, [r0, 20])
    add(r2, r2, r7)
    vstr(s3, [r2, 0])           # y[i]
    add(r7, r7, 4)
    cmp(r7, 12)
    blt(AXIS)


@micropython.asm_thumb
def scale3(r0, r1, r2):
    """y[i] = count[i] * k[0] for i < 3 (the gyros: count [LSB] -> [deg/s]).
    r0: ``count`` (int32), r1: ``y`` (float32), r2: ``k`` (float32)."""
    vldr(s1, [r2, 0])
    mov(r3, 0)
    label(AXIS)
    add(r2, r0, r3)
    ldr(r2, [r2, 0])
    vmov(s0, r2)
    vcvt_f32_s32(s0, s0)
    vmul(s0, s0, s1)
    add(r2, r1, r3)
    vstr(s0, [r2, 0])
    add(r3, r3, 4)
    cmp(r3, 12)
    blt(AXIS)


@micropython.asm_thumb
def mul_sub3(r0, r1, r2, r3):
    """dst[i] = src[i] * k[0] - b[i] for i < 3 (float32 arrays, no float object): the JN's sample
    into the strapdown's input (rate [deg/s] x DEG, acceleration [g] x G0: ``b`` zeros -- x - 0 is
    x, to the bit) and the body rate less the gyro bias [rad/s] for the aiding.  r0: dst, r1: src,
    r2: k, r3: b."""
    vldr(s1, [r2, 0])
    mov(r2, 0)
    label(AXIS)
    add(r4, r1, r2)
    vldr(s0, [r4, 0])
    vmul(s0, s0, s1)
    add(r4, r3, r2)
    vldr(s2, [r4, 0])
    vsub(s0, s0, s2)
    add(r4, r0, r2)
    vstr(s0, [r4, 0])
    add(r2, r2, 4)
    cmp(r2, 12)
    blt(AXIS)


@micropython.asm_thumb
def reading(r0, r1, r2, r3):
    """One temperature reading of axis i (SPEC 4.1; thesis eq. 15-16 and the re-expanded
    polynomial of ``tempcomp.delta_a``) and the accelerometer correction's state from it:
        tau[i] = count[i] * LSB_V                                   [V]
        d_new[i] = Horner: acc = 0; for c in coeffs[i]: acc = (acc + c) * (tau[i] - tau_ref)   [V]
        temp_c[i] = count[i] * HSCA_T - KELVIN_OFFSET               [degC]
        if flags & 1: d_rate[i] = (d_new[i] - d_base[i]) / dt_ms     [V/ms]
        if flags & 2: d_base[i] = d_new[i]
        d_acc[i] = d_new[i]
    r0: ``table(tau, count, coeffs, k, d_new, temp_c, d_rate, d_base, d_acc)`` -- int32 count,
    float32 coeffs (m per axis, axis after axis), k float32 (LSB_V, tau_ref, HSCA_T,
    KELVIN_OFFSET), the rest float32; r1: i; r2: m | flags << 8; r3: dt_ms (int)."""
    vmov(s7, r3)
    vcvt_f32_s32(s7, s7)        # dt_ms
    lsr(r7, r2, 8)
    vmov(s8, r7)                # the flags, kept
    mov(r7, 0xFF)
    and_(r2, r7)                # m
    lsl(r3, r1, 2)              # i [bytes]
    ldr(r4, [r0, 4])
    add(r4, r4, r3)
    ldr(r4, [r4, 0])            # count[i]
    vmov(s0, r4)
    vcvt_f32_s32(s0, s0)
    ldr(r5, [r0, 12])           # k
    vldr(s1, [r5, 0])
    vmul(s1, s0, s1)            # tau
    ldr(r4, [r0, 0])
    add(r4, r4, r3)
    vstr(s1, [r4, 0])           # tau[i]
    vldr(s2, [r5, 4])
    vsub(s2, s1, s2)            # tau - tau_ref
    mov(r6, 0)
    vmov(s3, r6)                # acc = 0.0
    mov(r6, r1)
    mul(r6, r2)
    lsl(r6, r6, 2)              # i m [bytes]
    ldr(r4, [r0, 8])
    add(r4, r4, r6)             # coeffs[i]
    mov(r7, r2)
    label(HORNER)
    vldr(s4, [r4, 0])
    vadd(s3, s3, s4)
    vmul(s3, s3, s2)
    add(r4, r4, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(HORNER)
    ldr(r4, [r0, 16])
    add(r4, r4, r3)
    vstr(s3, [r4, 0])           # d_new[i]
    vldr(s5, [r5, 8])
    vmul(s5, s0, s5)
    vldr(s6, [r5, 12])
    vsub(s5, s5, s6)
    ldr(r4, [r0, 20])
    add(r4, r4, r3)
    vstr(s5, [r4, 0])           # temp_c[i]
    vmov(r7, s8)                # the flags
    mov(r6, 1)
    tst(r7, r6)
    beq(NO_RATE)
    ldr(r4, [r0, 28])
    add(r4, r4, r3)
    vldr(s1, [r4, 0])           # d_base[i]
    vsub(s1, s3, s1)
    vdiv(s1, s1, s7)
    ldr(r4, [r0, 24])
    add(r4, r4, r3)
    vstr(s1, [r4, 0])           # d_rate[i]
    label(NO_RATE)
    mov(r6, 2)
    tst(r7, r6)
    beq(NO_BASE)
    ldr(r4, [r0, 28])
    add(r4, r4, r3)
    vstr(s3, [r4, 0])           # d_base[i] = d_new[i]
    label(NO_BASE)
    ldr(r4, [r0, 32])
    add(r4, r4, r3)
    vstr(s3, [r4, 0])           # d_acc[i] = d_new[i]


@micropython.asm_thumb
def copy(r0, r1, r2, r3):
    """dst[i] = src[j] for float32 arrays without a float object.  r0: dst, r1: i, r2: src, r3: j."""
    lsl(r3, r3, 2)
    add(r2, r2, r3)
    ldr(r3, [r2, 0])
    lsl(r1, r1, 2)
    add(r0, r0, r1)
    str(r3, [r0, 0])


@micropython.asm_thumb
def copy_pairs(r0, r1, r2):
    """dst[i] = src[j] for each pair (i, j) of ``pairs`` (float32 arrays, no float object): one
    call for a fix's values, not a call each.  r0: dst, r1: src, r2: pairs (bytes n, i0, j0, i1,
    j1, ...)."""
    ldrb(r3, [r2, 0])
    add(r2, 1)
    label(PAIR)
    cmp(r3, 0)
    beq(DONE)
    ldrb(r4, [r2, 1])
    lsl(r4, r4, 2)
    add(r4, r1, r4)
    ldr(r5, [r4, 0])
    ldrb(r4, [r2, 0])
    lsl(r4, r4, 2)
    add(r4, r0, r4)
    str(r5, [r4, 0])
    add(r2, 2)
    sub(r3, 1)
    b(PAIR)
    label(DONE)


@micropython.asm_thumb
def add(r0, r1, r2, r3):
    """dst[i] = src[j] + src[k] for float32 arrays, no float object.  r0: dst, r1: i, r2: src,
    r3: j | k << 8."""
    mov(r4, 0xFF)
    and_(r4, r3)
    lsl(r4, r4, 2)
    add(r4, r2, r4)
    vldr(s0, [r4, 0])
    lsr(r3, r3, 8)
    lsl(r3, r3, 2)
    add(r3, r2, r3)
    vldr(s1, [r3, 0])
    vadd(s0, s0, s1)
    lsl(r1, r1, 2)
    add(r0, r0, r1)
    vstr(s0, [r0, 0])


COMBINE_MUL = 1 << 8        # ``combine``'s operation bit: the products, not the sums


@micropython.asm_thumb
def combine(r0, r1, r2, r3):
    """dst[k] += src[first + k] -- or, with ``COMBINE_MUL`` in r3, dst[k] *= src[first + k] -- for
    k < n (float32 arrays, no float object): the bytecode's float32 sums or products, an update's
    estimate of the filter's slow states into theirs (``Ekf._inject``) and the Gauss-Markov ones'
    decay (``process_noise.StepNoise.decay``).  r0: dst, r1: src, r2: first, r3: n | operation."""
    lsl(r2, r2, 2)
    add(r1, r1, r2)
    mov(r4, 0xFF)
    and_(r4, r3)                # n
    lsr(r3, r3, 8)              # the operation
    label(LOOP)
    cmp(r4, 0)
    beq(DONE)
    vldr(s0, [r0, 0])
    vldr(s1, [r1, 0])
    cmp(r3, 0)
    bne(MUL)
    vadd(s0, s0, s1)
    b(STORE)
    label(MUL)
    vmul(s0, s0, s1)
    label(STORE)
    vstr(s0, [r0, 0])
    add(r0, 4)
    add(r1, 4)
    sub(r4, 1)
    b(LOOP)
    label(DONE)
