"""The polyphase FIR's multiply-adds on a Cortex-M4F's FPU: MicroPython's inline assembler (issue 17).

Only a board has it: on CPython and on MicroPython ports without the Thumb assembler this module
does not import (``micropython.asm_thumb`` missing, or the decorator refused when the module is
compiled), and ``fir.Decimator`` runs the same sums in bytecode.  Compiled with
``mpy-cross -march=armv7emsp`` (the ``*_thumb.py`` rule of the ROMFS and deploy builders).

The sums are those of ``Decimator.push``, in the same order with the same float32 roundings:
``acc[b] = acc[b] + tap * x`` as VMUL.F32 then VADD.F32 (no fused multiply-add), so the board's
output is bit-identical to its bytecode's (the thesis' Tab. 4 gains from the FPU's MAC the same way).
"""
import sys

if sys.implementation.name != "micropython":        # a CPython "micropython" stub package is not a board
    raise ImportError("the Thumb assembler is MicroPython's")
import micropython  # noqa: E402


@micropython.asm_thumb
def push_phase(r0, r1, r2, r3):
    """acc[b] += taps[t] * x[ch] for every channel and tap of one input sample.

    r0: ``acc`` (float32), r1: ``x`` (float32, one value per channel), r2: this phase's ``taps``
    (float32), r3: ``ctl`` (int32): [0] taps x 4, [1] the first channel's slot offset x 4 (moved
    on by 4 per channel: the caller sets it each call), [2] channels x 4 (the stride between a
    channel's slots), [3] slots x channels x 4 (the wrap), [4] channels."""
    ldr(r7, [r3, 16])           # channels left
    label(CH)
    vldr(s1, [r1, 0])           # this channel's input
    ldr(r4, [r3, 4])            # b: its first pending slot [bytes]
    mov(r5, 0)                  # tap offset [bytes]
    label(TAP)
    add(r6, r2, r5)
    vldr(s2, [r6, 0])
    vmul(s2, s2, s1)            # tap * x, rounded to float32
    add(r6, r0, r4)
    vldr(s3, [r6, 0])
    vadd(s3, s3, s2)            # + acc[b], rounded to float32
    vstr(s3, [r6, 0])
    ldr(r6, [r3, 8])
    add(r4, r4, r6)             # the next slot of this channel
    ldr(r6, [r3, 12])
    cmp(r4, r6)
    blt(NOWRAP)
    sub(r4, r4, r6)
    label(NOWRAP)
    add(r5, r5, 4)
    ldr(r6, [r3, 0])
    cmp(r5, r6)
    blt(TAP)
    ldr(r6, [r3, 4])
    add(r6, r6, 4)              # the next channel's first slot
    str(r6, [r3, 4])
    add(r1, r1, 4)
    sub(r7, r7, 1)
    cmp(r7, 0)
    bgt(CH)


@micropython.asm_thumb
def take_output(r0, r1, r2, r3):
    """out[0:n] = acc[b:b + n]; acc[b:b + n] = 0 (the completed output leaves its slots, as
    ``Decimator.push`` does in bytecode, without making float objects).  r0: ``out`` (float32),
    r1: ``acc`` (float32), r2: b x 4, r3: n."""
    add(r1, r1, r2)
    mov(r2, 0)
    label(LOOP)
    ldr(r4, [r1, 0])
    str(r4, [r0, 0])
    str(r2, [r1, 0])            # 0.0 (all bits zero)
    add(r0, r0, 4)
    add(r1, r1, 4)
    sub(r3, r3, 1)
    cmp(r3, 0)
    bgt(LOOP)
