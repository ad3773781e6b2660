"""The serial frames' sums on a Cortex-M4: MicroPython's inline assembler (issue 17).

Only a board has it (see ``dsp/fir_thumb``); ``serial_frames.crc16`` and ``checksum`` run these
there and their bytecode elsewhere -- the same integer sums, so the bytes are the same.  In
bytecode a data message's CRC-16 took ~134 k instructions and its checksum ~38 k (two messages
every 10 ms cycle): a third of the JN's cycle; here ~10 instructions a byte.
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def crc16(r0, r1, r2, r3):
    """CRC-16/CCITT-FALSE (from 0xFFFF) of buf[start:end], table-driven (``serial_frames.CRC_TABLE``).
    r0: buf, r1: start, r2: end, r3: the table (array 'H'); returns the CRC."""
    movw(r4, 0xFFFF)            # crc
    movw(r7, 0xFF)
    add(r1, r0, r1)             # the byte's address
    add(r2, r0, r2)             # the end's
    label(LOOP)
    cmp(r1, r2)
    bge(DONE)
    ldrb(r5, [r1, 0])
    lsr(r6, r4, 8)
    eor(r6, r5)                 # (crc >> 8) ^ b
    and_(r6, r7)
    add(r6, r6, r6)             # [bytes]
    add(r6, r3, r6)
    ldrh(r6, [r6, 0])           # t[...]
    and_(r4, r7)
    lsl(r4, r4, 8)              # (crc << 8) & 0xFF00
    eor(r4, r6)
    add(r1, r1, 1)
    b(LOOP)
    label(DONE)
    mov(r0, r4)


@micropython.asm_thumb
def checksum(r0, r1, r2):
    """The sum of buf[start:end] mod 256.  r0: buf, r1: start, r2: end."""
    mov(r4, 0)
    add(r1, r0, r1)
    add(r2, r0, r2)
    label(LOOP)
    cmp(r1, r2)
    bge(DONE)
    ldrb(r5, [r1, 0])
    add(r4, r4, r5)
    add(r1, r1, 1)
    b(LOOP)
    label(DONE)
    movw(r5, 0xFF)
    and_(r4, r5)
    mov(r0, r4)
