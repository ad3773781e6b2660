"""The replay ports' busiest requests in the board's inline assembler (issue 17's budgets).

On a board an SPI transfer, a CAN send or a UART write is a C driver call of a few hundred
instructions; the replay's bytecode ports (``ports``) take ~15 k each to find the record, check
it and copy its bytes -- a cost the handler's budget would be charged with (three ADC commands a
tick: ~50 k).  These kernels do the same checks and copies at a driver's cost; a request that does
not match returns non-zero and the bytecode path reports the divergence.  Only a board has them
(see ``mcu_twin/dsp/fir_thumb``); elsewhere the bytecode ports run alone.

``st`` (int32), the log's cursor: [0] the log's address, [1] the offset of the next record, [2]
the log's length, [3] records taken.  ``ob`` (int32), an output buffer: [0] its address, [1] bytes
in it, [2] its size.
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def spi(r0, r1, r2, r3):
    """The next record must be S with cs = r3 & 0xFF and n = r3 >> 8 whose MOSI bytes equal
    ``tx`` (r1): its MISO bytes to ``rx`` (r2), the cursor moved on; returns 0, or 1 (no such
    record: nothing changed).  r0: ``st``."""
    ldr(r4, [r0, 4])            # i
    ldr(r5, [r0, 8])
    add(r6, r4, 3)
    cmp(r6, r5)
    bgt(FAIL)
    ldr(r5, [r0, 0])
    add(r5, r5, r4)             # the record
    ldrb(r6, [r5, 0])
    cmp(r6, 0x53)               # 'S'
    bne(FAIL)
    ldrb(r6, [r5, 1])
    mov(r7, 0xFF)
    and_(r7, r3)
    cmp(r6, r7)                 # cs
    bne(FAIL)
    ldrb(r6, [r5, 2])
    lsr(r3, r3, 8)
    cmp(r6, r3)                 # n
    bne(FAIL)
    add(r5, r5, 3)              # MOSI
    mov(r6, 0)
    label(CMP)
    cmp(r6, r3)
    bge(COPY)
    ldrb(r7, [r5, 0])
    ldrb(r4, [r1, 0])
    cmp(r7, r4)
    bne(FAIL)
    add(r5, r5, 1)
    add(r1, r1, 1)
    add(r6, r6, 1)
    b(CMP)
    label(COPY)                 # r5: MISO
    mov(r6, 0)
    label(CP)
    cmp(r6, r3)
    bge(DONE)
    ldrb(r7, [r5, 0])
    strb(r7, [r2, 0])
    add(r5, r5, 1)
    add(r2, r2, 1)
    add(r6, r6, 1)
    b(CP)
    label(DONE)
    ldr(r4, [r0, 4])
    add(r4, r4, 3)
    add(r4, r4, r3)
    add(r4, r4, r3)
    str(r4, [r0, 4])            # the next record
    ldr(r4, [r0, 12])
    add(r4, r4, 1)
    str(r4, [r0, 12])
    mov(r0, 0)
    b(END)
    label(FAIL)
    mov(r0, 1)
    label(END)


@micropython.asm_thumb
def can_send(r0, r1, r2, r3):
    """The next record must be C (the send's result): if it says sent, id r3 (2 bytes,
    little-endian) and the 8 bytes of ``data`` (r1) are appended to ``ob`` (r2); the cursor moves
    on.  Returns 0 (sent), 0x100 + the error code (refused), or 1 (no such record, or no room:
    nothing changed).  r0: ``st``."""
    ldr(r4, [r0, 4])            # i
    ldr(r5, [r0, 8])
    add(r6, r4, 3)
    cmp(r6, r5)
    bgt(FAIL)
    ldr(r5, [r0, 0])
    add(r5, r5, r4)
    ldrb(r6, [r5, 0])
    cmp(r6, 0x43)               # 'C'
    bne(FAIL)
    ldrb(r6, [r5, 1])           # ok
    cmp(r6, 0)
    beq(REFUSED)
    ldr(r6, [r2, 4])            # bytes in ob
    ldr(r7, [r2, 8])
    mov(r4, r6)
    add(r4, 10)
    cmp(r4, r7)
    bgt(FAIL)
    ldr(r7, [r2, 0])
    add(r7, r7, r6)             # where the frame goes
    strb(r3, [r7, 0])
    lsr(r3, r3, 8)
    strb(r3, [r7, 1])
    mov(r6, 0)
    label(CP)
    add(r3, r1, r6)
    ldrb(r3, [r3, 0])
    add(r4, r7, r6)
    strb(r3, [r4, 2])
    add(r6, r6, 1)
    cmp(r6, 8)
    blt(CP)
    ldr(r6, [r2, 4])
    add(r6, 10)
    str(r6, [r2, 4])
    mov(r3, 0)
    b(NEXT)
    label(REFUSED)
    ldrb(r3, [r5, 2])           # the error code
    mov(r6, 1)
    lsl(r6, r6, 8)
    add(r3, r3, r6)
    label(NEXT)
    ldr(r4, [r0, 4])
    add(r4, r4, 3)
    str(r4, [r0, 4])
    ldr(r4, [r0, 12])
    add(r4, r4, 1)
    str(r4, [r0, 12])
    mov(r0, r3)
    b(END)
    label(FAIL)
    mov(r0, 1)
    label(END)


@micropython.asm_thumb
def write(r0, r1, r2, r3):
    """The next record must be W of port r3 & 0xFF and n = r3 >> 8 bytes: ``buf`` (r1, n bytes)
    appended to ``ob`` (r2), the cursor moved on (the bytes are compared on the host, value by
    value); returns 0, or 1 (no such record, or no room: nothing changed).  r0: ``st``."""
    ldr(r4, [r0, 4])
    ldr(r5, [r0, 8])
    add(r6, r4, 4)
    cmp(r6, r5)
    bgt(FAIL)
    ldr(r5, [r0, 0])
    add(r5, r5, r4)
    ldrb(r6, [r5, 0])
    cmp(r6, 0x57)               # 'W'
    bne(FAIL)
    ldrb(r6, [r5, 1])
    mov(r7, 0xFF)
    and_(r7, r3)
    cmp(r6, r7)                 # port
    bne(FAIL)
    ldrb(r6, [r5, 2])
    ldrb(r7, [r5, 3])
    lsl(r7, r7, 8)
    orr(r6, r7)
    lsr(r3, r3, 8)
    cmp(r6, r3)                 # n
    bne(FAIL)
    ldr(r6, [r2, 4])
    ldr(r7, [r2, 8])
    add(r4, r6, r3)
    cmp(r4, r7)
    bgt(FAIL)
    ldr(r7, [r2, 0])
    add(r7, r7, r6)
    mov(r6, 0)
    label(CP)
    cmp(r6, r3)
    bge(DONE)
    add(r4, r1, r6)
    ldrb(r4, [r4, 0])
    add(r5, r7, r6)
    strb(r4, [r5, 0])
    add(r6, r6, 1)
    b(CP)
    label(DONE)
    ldr(r6, [r2, 4])
    add(r6, r6, r3)
    str(r6, [r2, 4])
    ldr(r4, [r0, 4])
    add(r4, r4, 4)
    add(r4, r4, r3)
    str(r4, [r0, 4])
    ldr(r4, [r0, 12])
    add(r4, r4, 1)
    str(r4, [r0, 12])
    mov(r0, 0)
    b(END)
    label(FAIL)
    mov(r0, 1)
    label(END)
