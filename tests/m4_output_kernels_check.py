# Runs INSIDE the float32 QEMU board (tests/test_m4_float32.py): the output's standard deviations
# (nav.output_thumb.sigmas) against the bytecode they replace (NavOutput.fill's loop) on random
# covariance diagonals -- negative, zero, -0 and NaN entries among them -- bit for bit; and the data
# message from the value storage (DataEncoder.encode_into: views of the float32 values, the float64
# fields from their two-floats' bits) against ``encode`` of the same values, byte for byte; both
# with the heap locked (they make no object).  The Euler angles (nav.output_thumb.euler: its own
# float32 atan2 and asin) against the bytecode's (libm's atan2f / asinf) on random attitudes and the
# edges -- zeros of either sign, |c20| at and beyond 1, the yaw's wrap: how many the same, and the
# largest difference in units in the last place -- heap locked.
import math
import micropython
import random
import struct
from mcu_twin.compat import float_array
from mcu_twin.link import serial_frames as sf
from mcu_twin.nav import output
from mcu_twin.nav.covariance import N

random.seed(19)
o = output.NavOutput(True)
P = float_array(N * N)
kern = output._sigmas
same = 0
M = 200
for n in range(M):
    for j in o.sig_src:
        r = random.random()
        P[j] = (-1e-3 if r < 0.05 else (0.0 if r < 0.1 else (-0.0 if r < 0.12 else (math.nan if r < 0.14 else
                random.uniform(1e-12, 1e3) * 10.0 ** random.randint(-12, 2)))))
    a, b = float_array(30), float_array(30)
    micropython.heap_lock()
    kern(P, a, o.sig_src, o.sig_k)
    micropython.heap_unlock()
    sqrt, DEG, IP, IV, IA, N1 = math.sqrt, output.DEG, output.IP, output.IV, output.IA, output.N1
    for i in range(3):
        b[19 + i] = sqrt(max(0.0, P[(IP + i) * N1]))
        b[22 + i] = sqrt(max(0.0, P[(IV + i) * N1]))
        b[25 + i] = sqrt(max(0.0, P[(IA + i) * N1])) / DEG
    same += struct.pack("9f", *a[19:28]) == struct.pack("9f", *b[19:28])
# the message: the extended layout and the thesis layout, from the same storage
encs = (sf.DataEncoder(sf.Layout(sf.EXTENDED_FIELDS)), sf.DataEncoder(sf.Layout(sf.THESIS_FIELDS)))
for enc in encs:
    enc.encode_into(o.ms, o.f, o.ll)        # the first call makes its views (allocating, once)
ok = [0, 0]
for n in range(100):
    ms = random.randint(0, 2 ** 30 - 1)
    for k in range(1, 30):
        o.f[k] = random.uniform(-400.0, 400.0)
    lat, lon = random.uniform(-89.0, 89.0), random.uniform(-179.0, 179.0)
    ll = o.ll
    ll[0], ll[2] = lat, lon
    ll[1], ll[3] = (lat - ll[0]) * 1e-3, (lon - ll[2]) * 1e-3 + random.uniform(-1e-6, 1e-6) * 2.0 ** -20
    o.f[output.I_LAT], o.f[output.I_LON] = ll[0], ll[2]
    o.ms = ms
    for e in range(2):
        enc = encs[e]
        micropython.heap_lock()
        m = enc.encode_into(o.ms, o.f, o.ll)
        micropython.heap_unlock()
        m1 = bytes(m)
        vals = [ms] + [o.f[k] for k in range(1, enc.layout.n_values)]
        lo = [0.0] * len(vals)
        lo[output.I_LAT], lo[output.I_LON] = ll[1], ll[3]
        m2 = bytes(enc.encode(vals, lo))
        ok[e] += m1 == m2


def ulps(a, b):
    """|a - b| in float32 steps (a and b of the same sign, or both zeros)."""
    ia, ib = struct.unpack("<ii", struct.pack("<ff", a, b))
    ia = ia if ia >= 0 else -(ia & 0x7FFFFFFF)
    ib = ib if ib >= 0 else -(ib & 0x7FFFFFFF)
    return abs(ia - ib)


from mcu_twin.nav.attitude import euler_from_entries  # noqa: E402
st = float_array(5)
out, ref = float_array(19), float_array(19)
EDGES = [(0.0, 1.0, 0.0, 0.0, 1.0), (-0.0, 1.0, -0.0, -0.0, 1.0), (0.0, -1.0, 1.0, 0.0, -1.0),
         (-0.0, -1.0, -1.0, -0.0, -1.0), (0.0, 0.0, 1.0000001, 0.0, 0.0), (1e-30, 1.0, -1.0000002, -1e-30, 1.0),
         (0.5, 0.5, 0.5, -0.5, -0.5), (1.0, 0.0, 0.99999994, -1e-7, -1.0), (-3e-8, 1.0, 3e-8, -1e-38, 1.0)]
n_same = worst = 0
M2 = 3000
for n in range(M2 + len(EDGES)):
    if n < M2:
        r_, p_, y_ = random.uniform(-3.2, 3.2), random.uniform(-1.58, 1.58), random.uniform(-3.2, 3.2)
        sr, cr, sp, cp, sy, cy = math.sin(r_), math.cos(r_), math.sin(p_), math.cos(p_), math.sin(y_), math.cos(y_)
        e = (sr * cp, cr * cp, -sp, cp * sy, cp * cy)        # C_nb's c21, c22, c20, c10, c00
        if n % 7 == 0:                                       # tiny and huge magnitudes: the ratios count
            f = 10.0 ** random.randint(-30, 30)
            e = (e[0] * f, e[1] * f, e[2], e[3] * f, e[4] * f)
    else:
        e = EDGES[n - M2]
    for i in range(5):
        st[i] = e[i]
    micropython.heap_lock()
    output._euler(st, out, o.euler_k, 0)
    micropython.heap_unlock()
    r, p_, y = euler_from_entries(st[0], st[1], st[2], st[3], st[4])
    ref[16], ref[17], ref[18] = r / output.DEG, p_ / output.DEG, y / output.DEG % 360.0
    for i in (16, 17, 18):
        a_, b_ = out[i], ref[i]
        if struct.pack("f", a_) == struct.pack("f", b_):
            n_same += 1
        else:
            worst = max(worst, ulps(a_, b_) if (a_ < 0.0) == (b_ < 0.0) else 10 ** 9)
    # the words, for the host to measure both against the angles in double
    print("e", struct.pack("<11f", st[0], st[1], st[2], st[3], st[4], out[16], out[17], out[18],
                           ref[16], ref[17], ref[18]).hex())
print("sigmas", kern is not None, M, same, "messages", ok[0], ok[1])
print("angles", 3 * (M2 + len(EDGES)), "same", n_same, "worst ulps", worst)
