"""The standstill detector's smoothing on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``); ``ZuptAiding.fuse`` runs ``smooth`` there and its
bytecode elsewhere.  The bytecode's operations in its order with its float32 roundings -- abs (the
sign bit cleared, as ``fabs``), VSUB, VMUL, VADD; the comparisons after the updates, a NaN never
"greater" -- so the smoothed values and the verdict are bit-identical to the bytecode's; and no
float object is made (the bytecode made ~30 a sample, ~480 B).
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def smooth(r0):
    """One IMU sample into the detector's smoothing; returns 1 if it is quiet, else 0:
        w[i] += kf * (|w_b[i]| - w[i]),  quiet &= not w[i] > w_max          (i < 3)
        ff[i] += kf * (a[i] - ff[i]),  fs[i] += ks * (a[i] - fs[i]),
        quiet &= not |ff[i] - fs[i]| > f_max                               (i < 2)
    r0: the addresses (``scale_thumb.table``) of w (3), ff (2), fs (2), w_b (3), a (3) and k
    (kf, ks, w_max, f_max), all float32 arrays."""
    ldr(r1, [r0, 20])
    vldr(s4, [r1, 0])           # kf
    vldr(s5, [r1, 4])           # ks
    vldr(s6, [r1, 8])           # w_max
    vldr(s7, [r1, 12])          # f_max
    mov(r7, 1)                  # quiet
    mov(r6, 1)
    lsl(r6, r6, 31)             # the sign bit
    ldr(r1, [r0, 0])            # w
    ldr(r2, [r0, 12])           # w_b
    mov(r3, 0)
    label(RATE)
    add(r4, r2, r3)
    ldr(r5, [r4, 0])
    bic(r5, r6)                 # |w_b[i]|
    vmov(s0, r5)
    add(r4, r1, r3)
    vldr(s1, [r4, 0])
    vsub(s0, s0, s1)
    vmul(s0, s4, s0)
    vadd(s0, s1, s0)
    vstr(s0, [r4, 0])
    vcmp(s0, s6)
    vmrs(APSR_nzcv, FPSCR)
    ble(RATE_OK)                # not greater: LE holds for less, equal and unordered (a NaN)
    mov(r7, 0)
    label(RATE_OK)
    add(r3, r3, 4)
    cmp(r3, 12)
    blt(RATE)
    ldr(r1, [r0, 4])            # ff
    ldr(r2, [r0, 8])            # fs
    ldr(r3, [r0, 16])           # a
    mov(r4, 0)
    label(FORCE)
    add(r5, r3, r4)
    vldr(s0, [r5, 0])           # a[i]
    add(r5, r1, r4)
    vldr(s1, [r5, 0])
    vsub(s2, s0, s1)
    vmul(s2, s4, s2)
    vadd(s1, s1, s2)
    vstr(s1, [r5, 0])           # ff[i]
    add(r5, r2, r4)
    vldr(s3, [r5, 0])
    vsub(s2, s0, s3)
    vmul(s2, s5, s2)
    vadd(s3, s3, s2)
    vstr(s3, [r5, 0])           # fs[i]
    vsub(s2, s1, s3)
    vmov(r5, s2)
    bic(r5, r6)
    vmov(s2, r5)                # |ff[i] - fs[i]|
    vcmp(s2, s7)
    vmrs(APSR_nzcv, FPSCR)
    ble(FORCE_OK)
    mov(r7, 0)
    label(FORCE_OK)
    add(r4, r4, 4)
    cmp(r4, 8)
    blt(FORCE)
    mov(r0, r7)
