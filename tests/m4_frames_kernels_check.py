# Runs INSIDE the float32 QEMU board (tests/test_m4_float32.py): the serial frames' CRC-16 and
# checksum kernels (link.frames_thumb) against the bytecode they replace, on random buffers and
# spans -- the same sums -- with the heap locked (they make no object).
import micropython
import random
from mcu_twin.link import serial_frames as sf

random.seed(13)
th = sf._thumb
same = [0, 0]
N = 300


def sums(buf, a, b, locked):
    if locked:
        micropython.heap_lock()
    c, s = sf.crc16(buf, a, b), sf.checksum(buf, a, b)
    if locked:
        micropython.heap_unlock()
    return c, s


for n in range(N):
    buf = bytearray(random.randrange(256) for _ in range(random.randint(1, 200)))
    a = random.randrange(len(buf))
    b = random.randint(a, len(buf))
    sf._thumb = th
    c1, s1 = sums(buf, a, b, True)
    sf._thumb = None
    c2, s2 = sums(buf, a, b, False)
    same[0] += c1 == c2
    same[1] += s1 == s2
sf._thumb = th
print("thumb", th is not None, "same", N, "crc16=%d checksum=%d" % tuple(same), "check", hex(sf.crc16(b"123456789", 0, 9)))
