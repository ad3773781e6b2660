# Runs INSIDE the float32 QEMU board (tests/test_m4_float32.py): the output's standard deviations
# (nav.output_thumb.sigmas) against the bytecode they replace (NavOutput.fill's loop) on random
# covariance diagonals -- negative, zero, -0 and NaN entries among them -- bit for bit; and the data
# message from the value storage (DataEncoder.encode_into: views of the float32 values, the float64
# fields from their two-floats' bits) against ``encode`` of the same values, byte for byte; both
# with the heap locked (they make no object).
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
print("sigmas", kern is not None, M, same, "messages", ok[0], ok[1])
