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
