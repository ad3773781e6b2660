"""Runs INSIDE the float32 board (tests/test_m4_float32.py): covariance_thumb against the bytecode."""
from array import array
import random, struct, time, gc
from mcu_twin.nav import covariance as cov
N = cov.N
print("thumb", cov._thumb is not None)
nzr = cov.transition_pattern()
def setup(seed):
    random.seed(seed)
    P = array("f", [0.0] * (N * N))
    for i in range(N):
        for j in range(i, N):
            v = random.uniform(-0.01, 0.01) if i != j else random.uniform(0.5, 2.0)
            P[i * N + j] = v; P[j * N + i] = v
    F = array("f", [0.0] * (N * N))
    for i in range(N):
        for j in nzr[i]:
            if random.random() < 0.7:
                F[i * N + j] = random.uniform(-1, 1)
    return P, F
def prop(seed):
    P, F = setup(seed)
    A2 = array("f", [0.0] * (N * N)); M = array("f", [0.0] * (N * N))
    cov.propagate(P, F, A2, M, nzr, 0.01)
    x = array("f", [random.uniform(-1, 1) for _ in range(N)])
    ph = array("f", [0.0] * N); k = array("f", [0.0] * N)
    ok = cov.scalar_update(P, x, ph, k, 0.3, (0, 3, 7), (1.0, -0.5, 0.25), 0.04, 10000.0)
    return struct.pack("%df" % (N * N), *P) + struct.pack("%df" % N, *x), ok
th = cov._thumb
a = [prop(s) for s in range(5)]
cov._thumb = None
b = [prop(s) for s in range(5)]
print("identical", a == b, [r[1] for r in a])
del a, b                    # ~30 KB of words: the board's heap is small
gc.collect()
t0 = t1 = t2 = a0 = a1 = a2 = 0        # the names made before the measurement (a new global can grow the dict)
for name, t in (("thumb", th), ("bytecode", None)):
    cov._thumb = t
    P, F = setup(9); A2 = array("f", [0.0] * (N * N)); M = array("f", [0.0] * (N * N))
    x = array("f", [0.0] * N); ph = array("f", [0.0] * N); k = array("f", [0.0] * N)
    gc.collect(); a0 = gc.mem_alloc(); t0 = time.ticks_us()
    cov.propagate(P, F, A2, M, nzr, 0.01)
    t1 = time.ticks_us(); a1 = gc.mem_alloc()
    cov.scalar_update(P, x, ph, k, 0.3, (0, 3, 7), (1.0, -0.5, 0.25), 0.04, 10000.0)
    t2 = time.ticks_us(); a2 = gc.mem_alloc()
    print(name, "propagate kinsn", time.ticks_diff(t1, t0), "alloc", a1 - a0, "update kinsn", time.ticks_diff(t2, t1), "alloc", a2 - a1)
# the longest measurement row (the car's constraint: 8 non-zeros) and one longer than the kernel's
for hidx, hval in (((3, 4, 5, 6, 7, 8, 19, 20), (0.5, -0.25, 1.0, 0.1, -0.2, 0.3, 2.0, -1.0)),
                   (tuple(range(9)), tuple(0.1 * (i + 1) for i in range(9)))):
    res = []
    for t in (th, None):
        cov._thumb = t
        P, F = setup(11)
        x = array("f", [0.5] * N); ph = array("f", [0.0] * N); k = array("f", [0.0] * N)
        ok = cov.scalar_update(P, x, ph, k, 0.1, hidx, hval, 0.01, 10000.0)
        res.append((ok, struct.pack("%df" % (N * N), *P) + struct.pack("%df" % N, *x) + struct.pack("%df" % N, *k)))
    print("row", len(hidx), res[0] == res[1], res[0][0])
# the gate (4 sigma: 16): the same verdicts across its edge, the innovation from 0.9 to 1.1 of it
res = []
for t in (th, None):
    cov._thumb = t
    v = []
    for i in range(41):
        P, F = setup(13)
        x = array("f", [0.0] * N); ph = array("f", [0.0] * N); k = array("f", [0.0] * N)
        z = (0.9 + 0.005 * i) * 4.0 * (P[0] + 0.04) ** 0.5
        v.append(cov.scalar_update(P, x, ph, k, z, (0,), (1.0,), 0.04, 16.0))
    res.append(v)
print("gate", res[0] == res[1], sum(res[0]))
# the process noise (process_noise.StepNoise): its increments summed on the FPU (covariance_thumb.
# add_scaled) against the bytecode's loops, bit for bit over 70 steps -- the rotation window's steps, a
# step of another length, the accelerometers' temperatures arriving -- and the heap a steady step takes
from mcu_twin.nav import process_noise as pn
a = b = res = P = F = x = ph = k = None       # the checks above: their arrays freed for these
gc.collect()


class _P:
    q_a, q_g, q_bg, q_ba_bi, q_ba = 1.1e-5, 3.3e-11, 2.2e-15, 4.4e-10, [5.5e-9, 6.6e-9, 7.7e-9]
    gps_sig_slow, sig_slope, q_slope_rel = (1.3, 1.3, 2.1), [1e-4, 2e-4, 3e-4], 1.0 / 36000.0
    mag_sig_b, q_lat, gps_tc_slow, mag_tc, sf2, mis2 = 0.0087, 2.7e-9, 150.0, 300.0, 1e-8, 7.6e-7


class _Th:
    seen = 0


res = []
kern = pn._add_scaled
diag = list(pn.WALKS[1:]) + list(pn.MARKOV[1:])
for t in (kern, None):
    pn._add_scaled = t
    P, F = setup(21)
    F = None
    gc.collect()
    rot = array("f", [0.0] * 4)
    sn, th_, pp, words = pn.StepNoise(), _Th(), _P(), []
    random.seed(23)
    for k in range(70):
        for i in range(3):
            rot[i] += random.uniform(-0.02, 0.02)
        th_.seen = 0 if k < 30 else (1 if k < 45 else 7)
        T = 0.1 if k % 25 != 24 else 0.09999
        sn.add(P, pp, T, rot, th_)
        words.append(struct.pack("22f", *([P[j] for j in diag] + [sn.phis[0], sn.phis[3]])))
    gc.collect(); a0 = gc.mem_alloc()
    for k in range(5):
        sn.add(P, pp, 0.1, rot, th_)
    res.append((words, (gc.mem_alloc() - a0) // 5, P))
pn._add_scaled = kern
same_p = all(res[0][2][i] == res[1][2][i] for i in range(N * N))
print("noise", kern is not None, res[0][0] == res[1][0] and same_p, "bytes/step", res[0][1], "bytecode", res[1][1])
