"""The sensor error model on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``fir_thumb``); ``sem.apply_prepared`` runs it there and the bytecode
``sem.apply`` elsewhere.  The same operations in the same order with the same float32 roundings
as ``sem.apply`` in bytecode on the board (SPEC.md 4.2):
    ex = Sx (y_x - b_x); ey = Sy (y_y - b_y)
    u_x = ex; u_y = a_xy ex + ey; u_z = (a_zx ex + a_zy ey) + Sz (y_z - b_z)
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def apply9(r0, r1, r2, r3):
    """r0: the parameters as float32 [Sx, Sy, Sz, bx, by, bz, a_xy, a_zx, a_zy], r1: ``y``
    (float32, 3), r2: ``u`` (float32), r3: the index of the output's first value in ``u``."""
    lsl(r3, r3, 2)
    add(r2, r2, r3)
    vldr(s0, [r1, 0])           # y_x
    vldr(s1, [r0, 12])          # b_x
    vsub(s0, s0, s1)
    vldr(s1, [r0, 0])           # Sx
    vmul(s0, s1, s0)            # ex
    vldr(s2, [r1, 4])           # y_y
    vldr(s3, [r0, 16])          # b_y
    vsub(s2, s2, s3)
    vldr(s3, [r0, 4])           # Sy
    vmul(s2, s3, s2)            # ey
    vstr(s0, [r2, 0])           # u_x = ex
    vldr(s4, [r0, 24])          # a_xy
    vmul(s4, s4, s0)
    vadd(s4, s4, s2)
    vstr(s4, [r2, 4])           # u_y = a_xy ex + ey
    vldr(s4, [r0, 28])          # a_zx
    vmul(s4, s4, s0)
    vldr(s5, [r0, 32])          # a_zy
    vmul(s5, s5, s2)
    vadd(s4, s4, s5)
    vldr(s6, [r1, 8])           # y_z
    vldr(s7, [r0, 20])          # b_z
    vsub(s6, s6, s7)
    vldr(s7, [r0, 8])           # Sz
    vmul(s6, s7, s6)
    vadd(s4, s4, s6)
    vstr(s4, [r2, 8])           # u_z
