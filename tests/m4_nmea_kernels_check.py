# Runs INSIDE the float32 QEMU board (tests/test_m4_float32.py): the NMEA receiver's integer kernels
# (nmea_thumb.digits, split, frame) against the bytecode they replace -- the same results -- the
# kernels with the heap locked.  The bytecode is the same modules with their kernel names set None.
from array import array
import micropython
import random
import struct
from mcu_twin.drivers import neo6, nmea, nmea_fields


def bytecode(on):
    """The NMEA receiver's bytecode paths (on) or its kernels (off)."""
    global K
    if on:
        nmea_fields._digits = nmea_fields._split = nmea._frame = None
        neo6.FRAME_AT_ONCE = False
    else:
        nmea_fields._digits, nmea_fields._split, nmea._frame = K
        neo6.FRAME_AT_ONCE = True


K = (nmea_fields._digits, nmea_fields._split, nmea._frame)
random.seed(5)
N = 300
same = {"digits": 0, "split": 0}
f = nmea_fields.NmeaFields()
alphabet = b"0123456789012345678901234567890123456789..-,x "
for n in range(N):
    if n % 2:                           # anything of the alphabet, any part of it
        L = random.randint(0, 14)
        f.buf[0:L] = bytes(alphabet[random.randint(0, len(alphabet) - 1)] for _ in range(L))
        s = random.randint(0, L)
        e = random.randint(0, L)
    else:                               # a number: 9 integer digits at most parse, decimals past the 9th dropped
        t = b"-" if n % 6 == 0 else b""
        t += bytes(random.choice(b"0123456789") for _ in range(random.randint(1, 11)))
        if n % 4 == 0:
            t += b"." + bytes(random.choice(b"0123456789") for _ in range(random.randint(0, 12)))
        f.buf[0:len(t)] = t
        s, e = 0, len(t)
    res = []
    for on in (True, False):
        bytecode(on)
        f.ints[0] = f.ints[1] = f.ints[2] = f.ints[3] = -7
        f.ok = True
        if not on:
            micropython.heap_lock()
        r = f.digits(s, e)
        if not on:
            micropython.heap_unlock()
        res.append((r, f.ok, tuple(f.ints)))
    same["digits"] += res[0] == res[1]
    L = random.randint(0, 90)
    f.buf[0:L] = bytes(random.choice(b"GPGA,,,,,12.3N") for _ in range(L))
    f.n = L
    res = []
    for on in (True, False):
        bytecode(on)
        f.nf = -1
        if not on:
            micropython.heap_lock()
        r = f.split()
        if not on:
            micropython.heap_unlock()
        res.append((r, f.nf, tuple(f.fs[:f.nf]), tuple(f.fe[:f.nf])) if r else (r,))
    same["split"] += res[0] == res[1]


def sentence(body):
    ck = 0
    for c in body:
        ck ^= c
    return b"$" + body + b"*%02X\r\n" % ck


good = [sentence(b"GPGGA,%02d%02d%02d.00,50%02d.%05d,N,014%02d.%05d,E,1,%02d,1.%02d,3%02d.%d,M,45.0,M,,"
                 % (random.randint(0, 23), random.randint(0, 59), random.randint(0, 59), random.randint(0, 59),
                    random.randint(0, 99999), random.randint(0, 59), random.randint(0, 99999), random.randint(4, 12),
                    random.randint(0, 99), random.randint(0, 99), random.randint(0, 9))) for _ in range(20)]
good += [sentence(b"GNRMC,100000.00,A,5005.22000,S,01425.26000,W,%d.%03d,77.52,200515,,,A" % (random.randint(0, 40),
                                                                                             random.randint(0, 999)))
         for _ in range(10)]
good += [sentence(b"GPVTG,77.52,T,,M,0.004,N,0.007,K,A"), sentence(b"GPGSA,A,3,01,02,03,04,05,06,07,08,09,10,11,12,1.0,1.0,1.0")]
stream = bytearray()
for _ in range(150):
    s = bytearray(random.choice(good))
    r = random.random()
    if r < 0.08:
        s[random.randint(1, len(s) - 3)] = random.choice(b"$*\xb5\x07,9")       # a byte of the state machine's, a UBX start
    elif r < 0.12:
        s = s[:random.randint(1, len(s))]                                        # truncated
    elif r < 0.15:
        s = b"$GPGGA," + b"1" * 120 + b"*00\r\n"                                   # too long
    elif r < 0.18:
        s = b"\xb5\x62\x05\x01\x02\x00\x06\x00\x0e\x37" + s                     # a UBX ACK before it
    stream += s
out = []
for on in (True, False):
    bytecode(on)
    d = neo6.Neo6Driver(None)
    buf = bytearray(64)
    k = 0
    random.seed(9)
    while k < len(stream):
        m = min(random.randint(1, 64), len(stream) - k)
        buf[0:m] = stream[k:k + m]
        if not on:
            micropython.heap_lock()
        d.on_burst(buf, m)
        d.nmea.finish()                 # the main loop's parse, slice by slice
        if not on:
            micropython.heap_unlock()
        k += m
    nm = d.nmea
    out.append((nm.good, nm.malformed, nm.bad_checksum, nm.skipped, nm.quality, nm.num_sats, nm.rmc_valid,
                nm.course_ok, struct.pack("%df" % len(nm.v), *nm.v), d.ubx.acked))
bytecode(False)
print("same", N, " ".join("%s=%d" % (name, same[name]) for name in sorted(same)),
      "stream", int(out[0] == out[1]), "good", out[0][0], "malformed", out[0][1], "acked", out[0][9])
