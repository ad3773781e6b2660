"""Runs INSIDE the float32 board (tests/test_m4_float32.py): the covariance step's inputs on the FPU."""
from array import array
import random, struct, gc
from mcu_twin.nav import covariance as cov
N = cov.N
th = cov._thumb
# the interval's means (covariance_thumb.means) and the error dynamics from their table
# (covariance_thumb.dynamics) against the bytecode, side by side: every word, zeros of either sign
# among the inputs, and the heap each takes
random.seed(29)
acc1, m1, F1 = array("f", [0.0] * 13), cov.interval_array(150.0, 300.0), array("f", [0.0] * (N * N))
acc2, m2, F2 = array("f", [0.0] * 13), cov.interval_array(150.0, 300.0), array("f", [0.0] * (N * N))
same = 0
for k in range(30):
    for i in range(12):
        acc1[i] = acc2[i] = random.uniform(-1.0, 1.0) if k % 9 or i % 3 else -0.0
    acc1[12] = acc2[12] = 0.1 + random.uniform(-1e-6, 1e-6)
    for t, acc, m in ((th, acc1, m1), (None, acc2, m2)):
        cov._thumb = t
        cov.interval_means(acc, m)
    for i in range(3):
        m1[cov.M_WIN + i] = m2[cov.M_WIN + i] = random.uniform(-1e-4, 1e-4)
        m1[cov.M_WCOR + i] = m2[cov.M_WCOR + i] = -0.0 if k % 5 == 0 else random.uniform(-1e-4, 1e-4)
    m1[cov.M_WZ] = m2[cov.M_WZ] = 0.0 if k % 7 == 0 else random.uniform(-0.5, 0.5)
    for t, F, m in ((th, F1, m1), (None, F2, m2)):
        cov._thumb = t
        cov.error_dynamics(F, m)
    same += (struct.pack("23f", *m1) == struct.pack("23f", *m2) and struct.pack("13f", *acc1) == struct.pack("13f", *acc2)
             and all(struct.pack("f", F1[cov.DYNAMICS[1 + 2 * e]]) == struct.pack("f", F2[cov.DYNAMICS[1 + 2 * e]])
                     for e in range(cov.DYNAMICS[0])))
heap = []
for t, acc, m, F in ((th, acc1, m1, F1), (None, acc2, m2, F2)):
    cov._thumb = t
    b = [0, 0]
    for r in range(6):                       # the first a warm-up: the rest counted
        for i in range(12):
            acc[i] = 0.5
        acc[12] = 0.1
        gc.collect(); a0 = gc.mem_alloc()
        cov.interval_means(acc, m)
        a1 = gc.mem_alloc()
        cov.error_dynamics(F, m)
        a2 = gc.mem_alloc()
        if r:
            b[0] += a1 - a0
            b[1] += a2 - a1
    heap += [b[0] // 5, b[1] // 5]
cov._thumb = th
print("dynamics", th is not None, same == 30, "bytes", heap[0], heap[1], "bytecode", heap[2], heap[3])
