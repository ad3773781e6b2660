# Runs INSIDE the float32 QEMU board (tests/test_m4_float32.py): the strapdown kernel
# (nav.mechanisation_thumb.step) against the bytecode it replaces (Mechanisation.advance), step by
# step on a random drive -- every state word bit for bit -- and the heap it takes a step; the
# covariance interval's sums (nav.covariance_thumb.accumulate) against Ekf.predict's bytecode.
import gc
import random
from mcu_twin.compat import float_array
from mcu_twin.nav import covariance as cov
from mcu_twin.nav import mechanisation as mech
from mcu_twin.nav.mechanisation import IA

random.seed(17)
DEG = mech.DEG
a, b = mech.Mechanisation(), mech.Mechanisation()
b.kt = None                                  # the bytecode
for m in (a, b):
    m.init(0.0, 50.0 * DEG, 14.4 * DEG, 300.0, 0.01, -0.02, 1.3, (1e-6, -2e-6, 3e-6))
NAMES = ("v", "q", "bg", "ba", "w_prev", "f_prev", "c", "fn", "plat", "plon", "h_t", "h_lat", "h_lon",
         "h_lat_lo", "h_lon_lo", "h_h", "h_vn", "h_ve")


def same(x, y):
    for n in NAMES:
        p, q = getattr(x, n), getattr(y, n)
        for i in range(len(p)):
            if p[i] != q[i]:
                return n
    return None if (x.h == y.h and x.t == y.t and x.lat == y.lat and x.lon == y.lon and x.h_i == y.h_i) else "h/t/lat/lon"


N = 600
bad = None
fast = 0
w, f = [0.0, 0.0, 0.0], [0.0, 0.0, -9.81]
for k in range(1, N + 1):
    t = k * 0.01
    if k % 150 == 0:                          # a rotation beyond the series: the bytecode's step
        w = [6.0, 0.0, 0.0]
        fast += 1
    else:
        w = [random.uniform(-0.3, 0.3), random.uniform(-0.3, 0.3), random.uniform(-1.0, 1.0)]
    f = [random.uniform(-3.0, 3.0), random.uniform(-1.0, 1.0), random.uniform(-11.0, -8.5)]
    if k % 40 == 0:
        for m in (a, b):
            m.correct([0.1, -0.2, 0.05, 0.01, 0.0, -0.01, 1e-4, -1e-4, 2e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0])
    da, db = a.step(t, w, f), b.step(t, w, f)
    bad = bad or (None if da == db else "dt") or same(a, b)
    if bad:
        bad = "%s at %d" % (bad, k)
        break


def heap_per_step(m, k0, n=5):
    """Bytes a step takes of the heap (``n`` steps, a collection first so none runs between)."""
    ts = [(k0 + i) * 0.01 for i in range(n)]
    gc.collect()
    before = gc.mem_alloc()
    for t in ts:
        m.step(t, w, f)
    return (gc.mem_alloc() - before) // n


w = [0.05, -0.02, 0.3]                       # a car's turn
per_step = heap_per_step(a, N + 1)
per_step_b = heap_per_step(b, N + 1)
# the sums: acc, rot of the kernel (after each of ``a``'s steps) and of the bytecode
acc, rot, acc2, rot2 = float_array(13), float_array(4), float_array(13), float_array(4)
tab = cov.thumb_table(acc, a.c, a.fn, rot, a.w_in, a.st)
sums_same = True
for k in range(N + 10, N + 60):
    w = [random.uniform(-0.3, 0.3), random.uniform(-0.3, 0.3), random.uniform(-1.0, 1.0)]
    dt = a.step(k * 0.01, w, f)
    cov.accumulate(acc, a.c, a.fn, rot, w, dt, tab)          # the kernel
    cov.accumulate(acc2, a.c, a.fn, rot2, w, dt, None)       # the bytecode
    sums_same = sums_same and all(acc[i] == acc2[i] for i in range(13)) and all(rot[i] == rot2[i] for i in range(3))
print("sums", "same" if sums_same and acc[12] != 0.0 else "differ")
print("thumb", a.kt is not None, "steps", N, "fast", fast, "differ", bad, "bytes/step", per_step, "bytecode", per_step_b)

# the output's extrapolation (step(table, -1)) against its bytecode, on the same state: bit for bit
xa = xb = 0
for k in range(40):
    dt = random.uniform(0.0, 0.04)
    w = (random.uniform(-0.5, 0.5), random.uniform(-0.5, 0.5), random.uniform(-1.5, 1.5))
    if k == 20:
        w = (0.0, 0.0, 3.0)                   # |w dt| beyond the series for dt > 0.017 s: the bytecode's
    ra = a.extrapolate(dt, w)
    ra = (ra[0][0], ra[0][1], ra[1][0], ra[1][1]) + ra[2:]
    kt, a.kt = a.kt, None
    rb = a.extrapolate(dt, w)
    a.kt = kt
    rb = (rb[0][0], rb[0][1], rb[1][0], rb[1][1]) + rb[2:]
    if ra == rb:
        xa += 1
    else:
        print("extrapolation differs", k, ra, rb)
w = (0.05, -0.02, 0.3)
a.extrapolate(0.03, w)
gc.collect()
before = gc.mem_alloc()
for k in range(5):
    a.extrapolate(0.03, w)
per_x = (gc.mem_alloc() - before) // 5
print("extrapolations", xa, "of 40 the same; bytes each", per_x)

# the correction (step(table, -2, x), Ekf._inject's) against its bytecode, from the same state -- the
# bytecode given the radii and cos(lat) the kernel takes (``earth_thumb.terms``: its own sine and
# cosine, measured against the truth in tests/m4_earth_check.py)
from array import array
b2 = mech.Mechanisation()
b2.kt = None
ca = 0
kr = array("f", [0.0] * 3)


class _KernelTerms:
    def radii(self, lat):
        a.ein[0], a.ein[1] = lat, 0.0
        mech._earth(a.etab, kr, 3)
        return kr[0], kr[1]

    def cos(self, lat):
        return kr[2]


real_earth, real_math = mech.earth, mech.math
for k in range(30):
    x = array("f", [random.uniform(-0.5, 0.5), random.uniform(-0.5, 0.5), random.uniform(-0.2, 0.2),
                    random.uniform(-0.05, 0.05), random.uniform(-0.05, 0.05), random.uniform(-0.05, 0.05),
                    random.uniform(-1e-3, 1e-3), random.uniform(-1e-3, 1e-3), random.uniform(-3e-3, 3e-3),
                    1e-6, -1e-6, 2e-6, 1e-4, -1e-4, 2e-4] + [0.0] * 10)
    if k == 15:
        x[IA] = 0.2                            # beyond the series: the bytecode's
    for n in NAMES:                            # b2 := a
        p, q = getattr(a, n), getattr(b2, n)
        for i in range(len(p)):
            q[i] = p[i]
    b2.h, b2.t, b2.lat, b2.lon, b2.h_i = a.h, a.t, a.lat, a.lon, a.h_i
    mech.earth = mech.math = _KernelTerms()
    a.correct(x)
    b2.correct(x)
    mech.earth, mech.math = real_earth, real_math
    if same(a, b2) is None:
        ca += 1
    else:
        print("correction differs", k, same(a, b2))
gc.collect()
before = gc.mem_alloc()
for k in range(5):
    a.correct(x)
print("corrections", ca, "of 30 the same; bytes each", (gc.mem_alloc() - before) // 5)

# the output's values from the kernel's storage (NavOutput.fill on a board: no float object for the
# position, the velocity and the sensors) against the same values from the extrapolation's results
# (the fill's path before, which the bytecode also takes): every word (the angles within 8 x 2**-23 of
# their size: the kernel's own atan2 / asin), and the heap a fill takes
import struct
from mcu_twin.compat import ticks_diff
from mcu_twin.link.jsd_data import IMU_DELAY_S, TIME_FRAME_DELAY_S
from mcu_twin.nav import output as outm
from mcu_twin.nav.covariance import N as NS


class _Up:
    ms = 123456


class _Data:                    # ``JsdData``'s values and time methods (the output's interval)
    def __init__(self):
        self.acc, self.gyr, self.mag = float_array(3), float_array(3), float_array(3)
        self.last_rx_us, self.now_us, self.gps_course, self.jsd_ms = 0, 4000, 12.5, 0

    def imu_time(self, epoch_ms):
        return (self.jsd_ms - epoch_ms) / 1000.0 - IMU_DELAY_S

    def age_s(self, us):
        return ticks_diff(self.now_us, us) / 1e6


class _Filter:
    nav = a
    P = float_array(NS * NS)

    def covariance(self):
        return self.P


d, filt, up = _Data(), _Filter(), _Up()
o1, o2 = outm.NavOutput(True), outm.NavOutput(True)
fa = 0
for k in range(40):
    d.jsd_ms = int(a.t * 1000.0) + random.randint(0, 40)
    for i in range(3):
        a.w_in[i] = random.uniform(-1.5, 1.5) if i == 2 else random.uniform(-0.5, 0.5)
        d.acc[i], d.gyr[i], d.mag[i] = random.uniform(-2, 2), random.uniform(-90, 90), random.uniform(-600, 600)
    o1.fill(up, 0, filt, d, 33.0)
    dt = d.imu_time(0) - a.t + IMU_DELAY_S + TIME_FRAME_DELAY_S + d.age_s(0)
    lat, lon, h, r, p_, y = a.extrapolate(dt, a.w_in)
    v, ll = o2.f, o2.ll
    v[1], v[2], v[3] = d.acc
    v[4], v[5], v[6] = d.gyr
    v[7], v[8], v[9] = d.mag
    ll[0], ll[1], ll[2], ll[3] = lat[0], lat[1], lon[0], lon[1]
    v[outm.I_LAT], v[outm.I_LON] = lat[0], lon[0]
    v[12] = h
    v[13], v[14], v[15] = a.v
    v[16], v[17], v[18] = r / DEG, p_ / DEG, y / DEG % 360.0
    # every word but the angles', which the kernel's own atan2 / asin give within a few ulps of libm's
    # (tests/m4_output_kernels_check.py measures both against the angles in double)
    angles_near = all(abs(o1.f[i] - v[i]) <= 8 * 2.0 ** -23 * max(1.0, abs(v[i])) for i in (16, 17, 18))
    if struct.pack("15f4f", *(list(o1.f[1:16]) + list(o1.ll))) == struct.pack("15f4f", *(list(v[1:16]) + list(ll))) and angles_near:
        fa += 1
    else:
        print("fill differs", k, list(o1.f[1:19]), list(v[1:19]))
d.lag = 0.01                                 # a car's turn, well inside the kernel's rotation series
a.w_in[0], a.w_in[1], a.w_in[2] = 0.05, -0.02, 0.3
gc.collect()
before = gc.mem_alloc()
for k in range(5):
    o1.fill(up, 0, filt, d, 33.0)
print("fills", fa, "of 40 the same; bytes each", (gc.mem_alloc() - before) // 5)
