"""Runs INSIDE the float32 board (tests/test_m4_float32.py): the filter's own sums around the
covariance kernels -- an update's injection of the slow states (``scale_thumb.add_from``) against
the bytecode, side by side, every word, and the heap each takes."""
from array import array
import gc, random, struct
from mcu_twin.config import UnitConfig
from mcu_twin.nav import ekf as E
from mcu_twin.nav.covariance import IE, N

random.seed(31)
DEG = E.DEG
f = E.Ekf(E.EkfParams(UnitConfig()))
f.init(0.0, 50.0 * DEG, 14.4 * DEG, 300.0, 0.01, -0.02, 1.3, (1e-6, -2e-6, 3e-6), 1.0, 0.05, 1e-3)
kernel = E._add_from
x0, est0 = array("f", [0.0] * N), array("f", [0.0] * (N - IE))


def inject(k):
    E._add_from = k
    for i in range(N):
        f.x[i] = x0[i]
    for i in range(N - IE):
        f.est[i] = est0[i]
    f._inject()
    return struct.pack("%df" % (N - IE), *f.est)


same = 0
for r in range(40):
    for i in range(N):
        x0[i] = random.uniform(-1e-3, 1e-3) if i >= IE or r % 4 else 0.0
    for i in range(N - IE):
        est0[i] = -0.0 if r % 9 == 0 and i % 3 == 0 else random.uniform(-2.0, 2.0)
    same += inject(kernel) == inject(None)
heap = []
for k in (kernel, None):
    E._add_from = k
    gc.collect(); a0 = gc.mem_alloc()
    for r in range(5):
        if k is None:
            for i in range(N - IE):
                f.est[i] += f.x[IE + i]
        else:
            k(f.est, f.x, IE, N - IE)
    heap.append((gc.mem_alloc() - a0) // 5)
E._add_from = kernel
print("inject", kernel is not None, same == 40, "bytes", heap[0], "bytecode", heap[1], "latency", f.gps_latency == f.est[E.E_LAT])
