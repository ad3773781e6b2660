# Runs INSIDE the float32 QEMU board (tests/test_m4_float32.py): the JSD's words-to-units, FIR output,
# NMEA and lossless-frame kernels (scale_thumb, fir_thumb.take_output, nmea_thumb, twofloat_thumb)
# against the bytecode they replace, on random inputs -- the same bits -- and with the heap locked (they make no object).
from array import array
import micropython
import random
import struct
from mcu_twin.dsp import scale_thumb as k
from mcu_twin.dsp import fir_thumb
from mcu_twin.drivers import nmea_thumb as nk
from mcu_twin.drivers.ads1282 import LSB_V, V_PER_G, HSCA_T, KELVIN_OFFSET
from mcu_twin.drivers.dsp3100 import LSB_DPS
from mcu_twin.dsp import tempcomp
from mcu_twin import twofloat, twofloat_thumb as tk
from mcu_twin.compat import byte_view


def bits(a):
    return struct.pack("%df" % len(a), *a)


random.seed(11)
same = {"acc3": 0, "scale3": 0, "reading": 0, "copy_add": 0, "copy_pairs": 0, "f64_bits": 0, "take_output": 0, "dec": 0,
        "angle": 0, "mul_sub3": 0, "can_take": 0}
from mcu_twin.link import can_frames as cf
from mcu_twin.nav.aiding import zupt_thumb
DEG, G0 = 3.141592653589793 / 180.0, 9.80665
same["zupt"] = 0
zw, zff, zfs = array("f", [0.0] * 3), array("f", [0.0] * 2), array("f", [0.0] * 2)
zwb, za = array("f", [0.0] * 3), array("f", [0.0] * 3)
zk = array("f", [0.1, 0.005, 0.5 * DEG, 0.01])
ztab = k.table(zw, zff, zfs, zwb, za, zk)
zq = -1
N = 200
coef = array("f", [c for d in tempcomp.THESIS_D for c in d])
for n in range(N):
    d_acc = array("f", [random.uniform(-1e-3, 1e-3) for _ in range(3)])
    d_rate = array("f", [random.uniform(-1e-7, 1e-7) for _ in range(3)])
    d_at = array("i", [random.randint(0, 100000) for _ in range(3)])
    count = array("i", [random.randint(-(1 << 29), 1 << 29) for _ in range(3)])
    ticks = random.randint(100000, 200000)
    ext, y = array("f", [0.0] * 3), array("f", [0.0] * 3)
    kk = array("f", [LSB_V, V_PER_G])
    t = k.table(d_acc, d_rate, ext, d_at, count, y, kk)
    micropython.heap_lock()
    k.acc3(t, ticks)
    micropython.heap_unlock()
    e2, y2 = array("f", [0.0] * 3), array("f", [0.0] * 3)
    for i in range(3):
        e2[i] = d_acc[i] + d_rate[i] * (ticks - d_at[i])
        y2[i] = (count[i] * LSB_V - e2[i]) / V_PER_G
    same["acc3"] += bits(ext) == bits(e2) and bits(y) == bits(y2)
    kg = array("f", [LSB_DPS])
    micropython.heap_lock()
    k.scale3(count, y, kg)
    micropython.heap_unlock()
    same["scale3"] += bits(y) == bits(array("f", [c * LSB_DPS for c in count]))
    tau, dn, tc = array("f", [0.0] * 3), array("f", [0.0] * 3), array("f", [0.0] * 3)
    tref = 0.313
    tcount = array("i", [random.randint(100000000, 200000000) for _ in range(3)])
    kt = array("f", [LSB_V, tref, HSCA_T, KELVIN_OFFSET])
    rr = array("f", [random.uniform(-1e-7, 1e-7) for _ in range(3)])
    base = array("f", [random.uniform(-1e-3, 1e-3) for _ in range(3)])
    dacc = array("f", [random.uniform(-1e-3, 1e-3) for _ in range(3)])
    rr2, base2, dacc2 = array("f", rr), array("f", base), array("f", dacc)
    tt = k.table(tau, tcount, coef, kt, dn, tc, rr, base, dacc)
    i = n % 3
    flags = n % 4                       # 1: the rate from the base reading, 2: a new base
    dt = random.randint(1000, 20000)
    micropython.heap_lock()
    k.reading(tt, i, 4 | flags << 8, dt)
    micropython.heap_unlock()
    tau2 = array("f", [tcount[i] * LSB_V])
    d2 = array("f", [tempcomp.delta_a(tempcomp.THESIS_D[i], tau2[0] - tref)])
    c2 = array("f", [tcount[i] * HSCA_T - KELVIN_OFFSET])
    if flags & 1:
        rr2[i] = (d2[0] - base2[i]) / dt
    if flags & 2:
        base2[i] = d2[0]
    dacc2[i] = d2[0]
    same["reading"] += (bits(tau[i:i + 1]) == bits(tau2) and bits(dn[i:i + 1]) == bits(d2)
                        and bits(tc[i:i + 1]) == bits(c2) and bits(rr) == bits(rr2) and bits(base) == bits(base2)
                        and bits(dacc) == bits(dacc2))
    micropython.heap_lock()
    k.copy(base, (i + 1) % 3, dn, i)
    k.add(y, 0, dn, i | (((i + 1) % 3) << 8))
    micropython.heap_unlock()
    same["copy_add"] += bits(base[(i + 1) % 3:(i + 1) % 3 + 1]) == bits(dn[i:i + 1]) and \
        bits(y[0:1]) == bits(array("f", [dn[i] + dn[(i + 1) % 3]]))
    # the JN's sample: [deg/s] x DEG into the strapdown's input, less the bias for the aiding
    g = array("f", [random.uniform(-200, 200) for _ in range(3)])
    if n % 10 == 0:
        g[n % 3] = -0.0 if n % 20 else 0.0          # signed zeros stay as the bytecode has them
    bg = array("f", [random.uniform(-1e-4, 1e-4) for _ in range(3)])
    kd, kg0, z3 = array("f", [DEG]), array("f", [G0]), array("f", [0.0, 0.0, 0.0])
    w, fo, wb = array("f", [0.0] * 3), array("f", [0.0] * 3), array("f", [0.0] * 3)
    micropython.heap_lock()
    k.mul_sub3(w, g, kd, z3)
    k.mul_sub3(fo, g, kg0, z3)
    k.mul_sub3(wb, g, kd, bg)
    micropython.heap_unlock()
    same["mul_sub3"] += (bits(w) == bits(array("f", [x * DEG for x in g])) and bits(fo) == bits(array("f", [x * G0 for x in g]))
                     and bits(wb) == bits(array("f", [g[i] * DEG - bg[i] for i in range(3)])))
    # the JN's standstill detector: a quiet or a moving sample (the thresholds' edges, signed zeros, a NaN)
    for i in range(3):
        zw[i] = random.uniform(0, 0.02) if n % 3 else zk[2]
        zwb[i] = random.uniform(-0.02, 0.02) * (1 if n % 2 else 1e-3)
        za[i] = random.uniform(-0.05, 0.05)
    for i in range(2):
        zff[i], zfs[i] = random.uniform(-0.05, 0.05), random.uniform(-0.05, 0.05)
    if n % 17 == 0:
        zwb[n % 3] = -0.0
    if n % 29 == 0:
        za[n % 2] = float("nan")
    w2, ff2, fs2 = array("f", zw), array("f", zff), array("f", zfs)
    quiet = True
    for i in range(3):
        w2[i] += zk[0] * (abs(zwb[i]) - w2[i])
        if w2[i] > zk[2]:
            quiet = False
    for i in range(2):
        ff2[i] += zk[0] * (za[i] - ff2[i])
        fs2[i] += zk[1] * (za[i] - fs2[i])
        if abs(ff2[i] - fs2[i]) > zk[3]:
            quiet = False
    micropython.heap_lock()
    zq = zupt_thumb.smooth(ztab)
    micropython.heap_unlock()
    same["zupt"] += bits(zw) == bits(w2) and bits(zff) == bits(ff2) and bits(zfs) == bits(fs2) and zq == (1 if quiet else 0)
    # the JN's CAN callback: a frame's float32 values and its bytes stored without an object
    fr = bytearray(struct.pack("<ff", random.uniform(-10, 10), random.uniform(-1e3, 1e3)))
    st, q = array("f", [0.0] * 3), bytearray(8 * 4)
    tf = bytearray(struct.pack("<II", random.randint(0, (1 << 30) - 1), 0))     # a run time below 2**30 ms
    ms = -1                             # (a new global under the lock would grow the module's dict)
    micropython.heap_lock()
    cf.take_f(fr, 1, st, 2)
    cf.take_f(fr, 0, st, 0)
    cf.take_frame(fr, q, n % 4)
    ms = cf.take_time(tf)
    micropython.heap_unlock()
    same["can_take"] += (bits(st) == bits(array("f", [struct.unpack("<ff", fr)[0], 0.0, struct.unpack("<ff", fr)[1]]))
                         and q[8 * (n % 4):8 * (n % 4) + 8] == fr and ms == struct.unpack("<Q", tf)[0])
    src = array("f", [random.uniform(-100, 100) for _ in range(12)])
    dst, dst2 = array("f", [0.0] * 10), array("f", [0.0] * 10)
    pairs = bytes([4] + [random.randint(0, 9) if j % 2 == 0 else random.randint(0, 11) for j in range(8)])
    micropython.heap_lock()
    k.copy_pairs(dst, src, pairs)
    micropython.heap_unlock()
    for j in range(1, 9, 2):
        dst2[pairs[j]] = src[pairs[j + 1]]
    same["copy_pairs"] += bits(dst) == bits(dst2)
    p2 = array("f", [0.0, 0.0])
    a = random.uniform(-180, 180) if n % 5 else float(2 ** random.randint(-10, 10))
    twofloat.set_pair(p2, a, a * random.uniform(-1, 1) * 10 ** -random.randint(6, 9) if n % 7 else 0.0)
    if n % 31 == 0:
        p2[0] = 0.0
    f1, f2 = bytearray(8), bytearray(8)
    twofloat.pack_f64_bits(f1, 0, byte_view(p2, 0, 8))
    v2 = byte_view(p2, 0, 8)
    micropython.heap_lock()
    tk.f64_bits(f2, v2)
    micropython.heap_unlock()
    same["f64_bits"] += f1 == f2
    acc = array("f", [random.uniform(-2, 2) for _ in range(30)])
    a2 = array("f", acc)
    out, o2 = array("f", [0.0] * 6), array("f", [0.0] * 6)
    b = 6 * (n % 5)
    micropython.heap_lock()
    fir_thumb.take_output(out, acc, b * 4, 6)
    micropython.heap_unlock()
    for ch in range(6):
        o2[ch] = a2[b + ch]
        a2[b + ch] = 0.0
    same["take_output"] += bits(out) == bits(o2) and bits(acc) == bits(a2)
    ints = array("i", [random.randint(0, 99999), random.randint(0, 99999), 100000, n % 2])
    dst = array("f", [0.0] * 2)
    unit = array("f", [0.514444444444 if n % 3 == 0 else 1.0])
    micropython.heap_lock()
    nk.dec(dst, 1, ints, unit)
    micropython.heap_unlock()
    v = ints[0] + ints[1] / ints[2]
    same["dec"] += bits(dst[1:2]) == bits(array("f", [(-v if ints[3] else v) * unit[0]]))
    m = array("f", [random.uniform(0, 59.99)])
    m2 = m[0]
    d = random.randint(0, 179)
    sixty = array("f", [60.0])
    micropython.heap_lock()
    nk.angle(m, 0, d, sixty)
    micropython.heap_unlock()
    same["angle"] += bits(m) == bits(array("f", [d + m2 / 60.0]))
print("same", N, " ".join("%s=%d" % (name, same[name]) for name in sorted(same)))
