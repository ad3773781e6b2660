"""The NMEA receiver's numbers on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it (see ``mcu_twin/dsp/fir_thumb``); ``nmea_fields`` parses each field's digits
into small integers and these make the float32 values from them -- the bytecode's operations in
its order with its roundings where the bytecode has them (``dec``, ``angle``), so a board's fix is
the one its bytecode would parse, but without a float object (a fix made ~40 of them, 5 a second).
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def dec(r0, r1, r2, r3):
    """dst[i] = +-(whole + frac / scale) * k[0] (a field's number; k[0] a unit factor, 1.0 or the
    knot).  r0: ``dst`` (float32), r1: i, r2: [whole, frac, scale, negative] (int32), r3: k."""
    ldr(r4, [r2, 4])
    vmov(s1, r4)
    vcvt_f32_s32(s1, s1)        # frac
    ldr(r4, [r2, 8])
    vmov(s2, r4)
    vcvt_f32_s32(s2, s2)        # scale
    vdiv(s1, s1, s2)
    ldr(r4, [r2, 0])
    vmov(s0, r4)
    vcvt_f32_s32(s0, s0)        # whole
    vadd(s0, s0, s1)
    ldr(r4, [r2, 12])
    cmp(r4, 0)
    beq(POS)
    vneg(s0, s0)
    label(POS)
    vldr(s1, [r3, 0])
    vmul(s0, s0, s1)
    lsl(r1, r1, 2)
    add(r0, r0, r1)
    vstr(s0, [r0, 0])


@micropython.asm_thumb
def angle(r0, r1, r2, r3):
    """dst[i] = d + dst[i] / k[0]: degrees from the minutes in dst[i] (thesis eq. 20).
    r0: ``dst`` (float32), r1: i, r2: d [deg] (int), r3: k (float32, 60.0)."""
    lsl(r1, r1, 2)
    add(r0, r0, r1)
    vldr(s0, [r0, 0])
    vldr(s1, [r3, 0])
    vdiv(s0, s0, s1)
    vmov(s1, r2)
    vcvt_f32_s32(s1, s1)
    vadd(s0, s1, s0)
    vstr(s0, [r0, 0])


@micropython.asm_thumb
def angle_lo(r0, r1, r2, r3):
    """dst[j] = the remainder (d + m / (60 S)) - dst[i] of the float32 angle dst[i] [deg]
    (``twofloat``: what float32 cannot hold), without a division's rounding in its difference:
    g = dst[i] - d is exact (Sterbenz), A g = p + e exactly (Dekker's product with Veltkamp's
    split: no fused multiply-add), m - p is exact, so lo = ((m - p) - e) / A rounds only at the
    end.  Needs A = 60 S and m below 2**24 (float32-exact: S <= 1e5, five decimals of minutes).
    r0: ``dst`` (float32), r1: i | j << 8, r2: [d, m, A] (int32), r3: unused."""
    mov(r4, 0xFF)
    and_(r4, r1)
    lsl(r4, r4, 2)
    add(r4, r0, r4)
    vldr(s0, [r4, 0])           # v
    ldr(r5, [r2, 0])
    vmov(s1, r5)
    vcvt_f32_s32(s1, s1)        # d
    vsub(s0, s0, s1)            # g = v - d (exact)
    ldr(r5, [r2, 8])
    vmov(s1, r5)
    vcvt_f32_s32(s1, s1)        # A (exact)
    vmul(s2, s1, s0)            # p = A g
    mov(r5, 1)
    lsl(r5, r5, 12)
    add(r5, r5, 1)              # 4097 = 2^12 + 1: the float32 splitter
    vmov(s3, r5)
    vcvt_f32_s32(s3, s3)
    vmul(s4, s3, s1)            # split A: t = c A; ah = t - (t - A); al = A - ah
    vsub(s5, s4, s1)
    vsub(s5, s4, s5)            # ah
    vsub(s6, s1, s5)            # al
    vmul(s4, s3, s0)            # split g
    vsub(s7, s4, s0)
    vsub(s7, s4, s7)            # gh
    vsub(s8, s0, s7)            # gl
    vmul(s9, s5, s7)            # e = ((ah gh - p) + ah gl + al gh) + al gl
    vsub(s9, s9, s2)
    vmul(s10, s5, s8)
    vadd(s9, s9, s10)
    vmul(s10, s6, s7)
    vadd(s9, s9, s10)
    vmul(s10, s6, s8)
    vadd(s9, s9, s10)
    ldr(r5, [r2, 4])
    vmov(s3, r5)
    vcvt_f32_s32(s3, s3)        # m (exact)
    vsub(s3, s3, s2)            # m - p (exact)
    vsub(s3, s3, s9)
    vdiv(s3, s3, s1)            # lo
    lsr(r1, r1, 8)
    lsl(r1, r1, 2)
    add(r1, r0, r1)
    vstr(s3, [r1, 0])


@micropython.asm_thumb
def negate(r0, r1):
    """dst[i] = -dst[i].  r0: ``dst`` (float32), r1: i."""
    lsl(r1, r1, 2)
    add(r0, r0, r1)
    vldr(s0, [r0, 0])
    vneg(s0, s0)
    vstr(s0, [r0, 0])


@micropython.asm_thumb
def frame(r0, r1, r2):
    """``NmeaFramer.byte``'s state machine over ``src`` (r0) from st[0] up to st[1] at once
    (``NmeaFramer.take``): the body appended to ``dst`` (r1, a 96-byte slot) at st[2] while there is
    room (else st[4] = 1), XORed into st[3]; st[5] the state (0 between sentences, 1 in a body, 2/3
    the checksum's digits), st[6] the first digit; st[7] / st[8] count what ``byte`` counts into
    ``malformed`` / ``bad_checksum``.  It stops at the end, at a UBX sync byte 0xB5 (the driver's:
    not taken), or after a sentence whose checksum matched (st[9] = 1: the bytecode queues it).
    r2: ``st`` (int32).  Returns the offset it stopped at (~15 instructions a byte; ``byte`` ~8 k)."""
    ldr(r3, [r2, 0])            # i
    label(LOOP)
    ldr(r4, [r2, 4])
    cmp(r3, r4)
    bge_w(DONE)
    add(r4, r0, r3)
    ldrb(r4, [r4, 0])           # b
    cmp(r4, 0xB5)               # ubx.SYNC1
    beq_w(DONE)
    ldr(r5, [r2, 20])           # the state
    cmp(r4, 0x24)               # '$': a sentence starts (one not closed was cut short)
    bne(NOTSTART)
    cmp(r5, 0)
    beq(START)
    ldr(r6, [r2, 28])
    add(r6, r6, 1)
    str(r6, [r2, 28])
    label(START)
    mov(r6, 1)
    str(r6, [r2, 20])
    mov(r6, 0)
    str(r6, [r2, 8])
    str(r6, [r2, 12])
    str(r6, [r2, 16])
    b(NEXT)
    label(NOTSTART)
    cmp(r5, 1)
    bne(DIGITS)
    cmp(r4, 0x2A)               # '*': the checksum follows
    bne(BODY)
    mov(r6, 2)
    str(r6, [r2, 20])
    b(NEXT)
    label(BODY)
    cmp(r4, 0x20)
    blt(MALFORMED)
    cmp(r4, 0x7E)
    bgt(MALFORMED)
    ldr(r6, [r2, 8])
    cmp(r6, 96)                 # nmea_fields.NMEA_MAX
    bge(LONG)
    add(r7, r1, r6)
    strb(r4, [r7, 0])
    add(r6, r6, 1)
    str(r6, [r2, 8])
    b(SUM)
    label(LONG)
    mov(r7, 1)
    str(r7, [r2, 16])
    label(SUM)
    ldr(r6, [r2, 12])
    eor(r6, r4)
    str(r6, [r2, 12])
    b(NEXT)
    label(MALFORMED)            # malformed; back between sentences
    ldr(r6, [r2, 28])
    add(r6, r6, 1)
    str(r6, [r2, 28])
    mov(r6, 0)
    str(r6, [r2, 20])
    b(NEXT)
    label(DIGITS)
    cmp(r5, 2)
    blt(NEXT)                   # between sentences: anything else is not ours
    mov(r6, r4)
    sub(r6, 0x30)
    cmp(r6, 9)
    bls(HEX)
    mov(r6, r4)
    sub(r6, 0x41)
    cmp(r6, 5)
    bls(HEXA)
    mov(r6, r4)
    sub(r6, 0x61)
    cmp(r6, 5)
    bls(HEXA)
    b(MALFORMED)                # not a hex digit
    label(HEXA)
    add(r6, 10)
    label(HEX)
    cmp(r5, 2)
    bne(SECOND)
    str(r6, [r2, 24])
    mov(r7, 3)
    str(r7, [r2, 20])
    b(NEXT)
    label(SECOND)
    mov(r7, 0)
    str(r7, [r2, 20])
    ldr(r7, [r2, 24])
    lsl(r7, r7, 4)
    orr(r7, r6)
    ldr(r6, [r2, 12])
    cmp(r7, r6)
    beq(CHECKED)
    ldr(r6, [r2, 32])
    add(r6, r6, 1)
    str(r6, [r2, 32])
    b(NEXT)
    label(CHECKED)
    add(r3, r3, 1)
    mov(r7, 1)
    str(r7, [r2, 36])
    b(DONE)
    label(NEXT)
    add(r3, r3, 1)
    b(LOOP)
    label(DONE)
    str(r3, [r2, 0])
    mov(r0, r3)


@micropython.asm_thumb
def split(r0, r1, r2, r3):
    """``NmeaFields.split``'s scan: the start (``fs``, r1) and end (``fe``, r2; uint16) of each
    ','-separated field of the body ``buf[0:n]`` (r0, r3).  Returns the number of fields, or 0 when
    there are more than 24 (``nmea_fields.MAX_FIELDS``)."""
    mov(r4, 0)                  # i
    mov(r5, 0)                  # fields so far
    mov(r6, 0)                  # this field's start
    label(LOOP)
    cmp(r4, r3)
    bge(FIELD)                  # the body's end closes the last field
    add(r7, r0, r4)
    ldrb(r7, [r7, 0])
    cmp(r7, 0x2C)               # ','
    bne(NEXT)
    label(FIELD)
    cmp(r5, 24)
    bge(FAIL)
    lsl(r7, r5, 1)
    add(r7, r1, r7)
    strh(r6, [r7, 0])
    lsl(r7, r5, 1)
    add(r7, r2, r7)
    strh(r4, [r7, 0])
    add(r5, r5, 1)
    add(r6, r4, 1)
    cmp(r4, r3)
    bge(END)
    label(NEXT)
    add(r4, r4, 1)
    b(LOOP)
    label(END)
    mov(r0, r5)
    b(RET)
    label(FAIL)
    mov(r0, 0)
    label(RET)


@micropython.asm_thumb
def digits(r0, r1, r2, r3):
    """``NmeaFields.digits``: ``buf[s:e]`` (r0, r2, r3) -- a '-', digits, one '.' -- into ``ints``
    (r1, int32: whole, frac, scale, negative) by the bytecode's rules (more than 9 integer digits
    do not parse, decimals past the 9th are dropped).  Returns 1, or 0 when it does not parse
    (``ints`` unchanged)."""
    cmp(r2, r3)
    bge(FAIL)
    add(r3, r0, r3)             # the end's address
    add(r2, r0, r2)             # the byte's
    mov(r0, 0)                  # flags: 1 negative, 2 a '.' seen, 4 a digit seen
    ldrb(r7, [r2, 0])
    cmp(r7, 0x2D)               # '-'
    bne(START)
    mov(r0, 1)
    add(r2, r2, 1)
    label(START)
    mov(r4, 0)                  # whole
    mov(r5, 0)                  # frac
    mov(r6, 1)                  # scale
    label(LOOP)
    cmp(r2, r3)
    bge(END)
    ldrb(r7, [r2, 0])
    add(r2, r2, 1)
    cmp(r7, 0x2E)               # '.'
    beq(DOT)
    sub(r7, 0x30)
    cmp(r7, 9)
    bhi(FAIL)                   # not a digit (unsigned: below '0' too)
    mov(r8, r7)
    mov(r7, 4)
    orr(r0, r7)
    mov(r7, 2)
    tst(r0, r7)
    bne(FRAC)
    movw(r7, 0xE100)
    movt(r7, 0x05F5)            # 100000000
    cmp(r4, r7)
    bge(FAIL)
    mov(r7, 10)
    mul(r4, r7)
    mov(r7, r8)
    add(r4, r4, r7)
    b(LOOP)
    label(FRAC)
    movw(r7, 0xCA00)
    movt(r7, 0x3B9A)            # 1000000000
    cmp(r6, r7)
    bge(LOOP)
    mov(r7, 10)
    mul(r5, r7)
    mul(r6, r7)
    mov(r7, r8)
    add(r5, r5, r7)
    b(LOOP)
    label(DOT)
    mov(r7, 2)
    tst(r0, r7)
    bne(FAIL)                   # a second '.'
    orr(r0, r7)
    b(LOOP)
    label(END)
    mov(r7, 4)
    tst(r0, r7)
    beq(FAIL)                   # no digit
    str(r4, [r1, 0])
    str(r5, [r1, 4])
    str(r6, [r1, 8])
    mov(r7, 1)
    and_(r0, r7)
    str(r0, [r1, 12])
    mov(r0, 1)
    b(RET)
    label(FAIL)
    mov(r0, 0)
    label(RET)
