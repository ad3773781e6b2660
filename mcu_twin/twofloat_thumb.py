"""A two-float's double bytes on a Cortex-M4: MicroPython's inline assembler (issue 17).

Only a board has it (see ``mcu_twin/dsp/fir_thumb``).  ``twofloat.pack_f64_bits`` makes the
lossless latitude/longitude frames (0x152/0x153) from a float32 pair's bytes by small integers:
~10 k instructions of bytecode a frame on the board, two in a CAN cycle that also carries a fix
(the 1 ms tick's worst case).  ``f64_bits`` is the same integer work in registers -- the same
bits, tested against the bytecode on random pairs (``tests/m4_jsd_kernels_check.py``).
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def f64_bits(r0, r1):
    """``twofloat.pack_f64_bits(r0, 0, r1)``: r0 the 8 bytes of the double (little-endian),
    r1 the float32 pair's 8 bytes (hi then lo, word-aligned).  hi and lo normal or zero,
    |lo| <= half an ulp of hi (``twofloat.add`` keeps it so)."""
    ldr(r2, [r1, 0])            # hi's bits
    ldr(r3, [r1, 4])            # lo's bits
    lsl(r4, r2, 1)
    lsr(r4, r4, 24)             # eh
    cmp(r4, 0)
    bne(HI)
    lsl(r5, r3, 1)
    lsr(r5, r5, 24)             # el
    cmp(r5, 0)
    bne(LO_ONLY)
    mov(r6, 0)                  # both zero: +-0.0 with lo's sign
    lsr(r7, r3, 31)
    lsl(r7, r7, 31)
    b(STORE)
    label(LO_ONLY)              # hi 0: lo alone, widened
    mov(r2, r3)
    mov(r3, 0)
    mov(r4, r5)
    label(HI)
    lsl(r5, r2, 9)
    lsr(r5, r5, 9)
    mov(r6, 1)
    lsl(r6, r6, 23)
    orr(r5, r6)                 # m1 = fh | 2^23; hi = m1 2^(eh - 150)
    lsl(r7, r3, 1)
    lsr(r7, r7, 24)             # el
    mov(r1, 0)                  # r: lo in units of 2^(eh - 179)
    cmp(r7, 0)
    beq(SIGNIFICAND)
    sub(r7, r7, r4)
    add(r7, 29)                 # k = (el - 150) - (eh - 150 - 29)
    lsl(r1, r3, 9)
    lsr(r1, r1, 9)
    orr(r1, r6)                 # ml = fl | 2^23
    cmp(r7, 0)
    blt(K_NEG)
    lsl(r1, r7)                 # ml << k
    b(K_SIGN)
    label(K_NEG)
    neg(r7, r7)
    cmp(r7, 24)
    blt(K_SHIFT)
    mov(r1, 0)                  # k <= -24: nothing of lo is left
    b(SIGNIFICAND)
    label(K_SHIFT)
    lsr(r1, r7)                 # ml >> -k
    label(K_SIGN)
    mov(r7, r2)
    eor(r7, r3)
    lsr(r7, r7, 31)
    cmp(r7, 0)
    beq(SIGNIFICAND)
    neg(r1, r1)                 # lo's sign differs from hi's
    label(SIGNIFICAND)          # (m1 2^29 + r) 2^(eh - 179); a negative r borrows from m1
    cmp(r1, 0)
    bge(PACK)
    sub(r5, r5, 1)
    mov(r7, 1)
    lsl(r7, r7, 29)
    add(r1, r1, r7)             # r += 2^29
    lsr(r7, r7, 6)              # 2^23
    cmp(r5, r7)
    bge(PACK)
    lsl(r5, r5, 1)              # below 2^23: one bit down
    lsr(r7, r1, 28)
    orr(r5, r7)
    lsl(r1, r1, 4)
    lsr(r1, r1, 3)              # (r << 1) & (2^29 - 1)
    sub(r4, r4, 1)
    label(PACK)
    mov(r7, 7)
    lsl(r7, r7, 7)
    add(r4, r4, r7)             # the double's exponent: eh - 150 + 23 + 1023
    lsl(r7, r5, 9)
    lsr(r7, r7, 12)             # the 20 high fraction bits: (m1 >> 3) & 0xFFFFF
    lsl(r4, r4, 20)
    orr(r7, r4)
    lsr(r4, r2, 31)
    lsl(r4, r4, 31)
    orr(r7, r4)                 # the high word: sign, exponent, 20 fraction bits
    lsl(r6, r5, 29)
    orr(r6, r1)                 # the low word: m1's 3 low bits, then r's 29
    label(STORE)
    str(r6, [r0, 0])            # the frame (a bytearray: word-aligned on the heap; an M4 stores
    str(r7, [r0, 4])            # unaligned words too)
