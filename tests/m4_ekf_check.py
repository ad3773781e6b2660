"""Runs INSIDE the float32 board (tests/test_m4_float32.py): the filter's own sums around the
covariance kernels -- an update's injection of the slow states (``scale_thumb.combine``) and the
Gauss-Markov states' decay (``StepNoise.decay``, ``scale_thumb.combine``) and the output's
extrapolation interval (``output_thumb.interval``) against the bytecode, side by side, every word,
and the heap each takes."""
from array import array
import gc, random, struct
from mcu_twin.config import UnitConfig
from mcu_twin.nav import ekf as E, process_noise as PN
from mcu_twin.nav.covariance import IE, N

random.seed(31)
DEG = E.DEG
f = E.Ekf(E.EkfParams(UnitConfig()))
f.init(0.0, 50.0 * DEG, 14.4 * DEG, 300.0, 0.01, -0.02, 1.3, (1e-6, -2e-6, 3e-6), 1.0, 0.05, 1e-3)
kernel = E._combine
x0, est0 = array("f", [0.0] * N), array("f", [0.0] * (N - IE))


def inject(k):
    E._combine = k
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
    E._combine = k
    gc.collect(); a0 = gc.mem_alloc()
    for r in range(5):
        if k is None:
            for i in range(N - IE):
                f.est[i] += f.x[IE + i]
        else:
            k(f.est, f.x, IE, N - IE)
    heap.append((gc.mem_alloc() - a0) // 5)
E._combine = kernel
print("inject", kernel is not None, same == 40, "bytes", heap[0], "bytecode", heap[1], "latency", f.gps_latency == f.est[E.E_LAT])
# the decay: random estimates and step lengths, the kernel's words against the bytecode's
sn = f.noise
dk = PN._combine
dsame = 0
for r in range(40):
    sn.add(f.P, f.p, 0.1 + random.uniform(-1e-6, 1e-6) if r % 3 else 0.1, f.rot, f.thermal)
    for i in range(N - IE):
        est0[i] = -0.0 if r % 7 == 0 and i == 1 else random.uniform(-2.0, 2.0)
    words = []
    for k in (dk, None):
        PN._combine = k
        for i in range(N - IE):
            f.est[i] = est0[i]
        sn.decay(f.est)
        words.append(struct.pack("%df" % (N - IE), *f.est))
    dsame += words[0] == words[1]
dheap = []
for k in (dk, None):
    PN._combine = k
    gc.collect(); a0 = gc.mem_alloc()
    for r in range(5):
        sn.decay(f.est)
    dheap.append((gc.mem_alloc() - a0) // 5)
PN._combine = dk
print("decay", dk is not None, dsame == 40, "bytes", dheap[0], "bytecode", dheap[1])
# the output's interval: random times, ages across the tick counter's wrap, against the bytecode's
# ``NavOutput.fill`` expression through ``JsdData``'s own time methods
from mcu_twin.compat import ticks_add, ticks_diff
from mcu_twin.link.jsd_data import IMU_DELAY_S, TIME_FRAME_DELAY_S, JsdData
from mcu_twin.nav import output as O
from mcu_twin.nav.mechanisation import ST_XDT
d = JsdData()
o = O.NavOutput(True)
st = f.nav.st
isame = 0
for r in range(200):
    epoch = random.randint(0, 50000)
    d.jsd_ms = epoch + random.randint(0, 200000)
    d.last_rx_us = random.randint(0, (1 << 30) - 1)
    d.now_us = ticks_add(d.last_rx_us, random.randint(0, 40000) if r % 5 else random.randint(-100, 3000000))
    t = random.uniform(0.0, 200.0) if r % 7 else (d.jsd_ms - epoch) / 1000.0 - IMU_DELAY_S
    o.time_k[0] = t
    O._interval(d.jsd_ms - epoch, ticks_diff(d.now_us, d.last_rx_us), o.time_k, st)
    want = d.imu_time(epoch) - t + IMU_DELAY_S + TIME_FRAME_DELAY_S + d.age_s(d.last_rx_us)
    isame += struct.pack("f", st[ST_XDT]) == struct.pack("f", want)
gc.collect(); a0 = gc.mem_alloc()
for r in range(5):
    O._interval(d.jsd_ms - epoch, ticks_diff(d.now_us, d.last_rx_us), o.time_k, st)
print("interval", O._interval is not None, isame, "bytes", (gc.mem_alloc() - a0) // 5)

# the car's constraint (Ekf.update_nhc): its rows staged on the FPU (measurements.NhcRows) against
# the bytecode's rows, side by side from the same filter state -- every word of P, x's injection
# into the state and the slow states -- and the heap each call takes
del o, d, x0, est0
gc.collect()
from mcu_twin.compat import byte_view
from mcu_twin.nav.attitude import qnormalize, quat_from_euler
rows = f.nhc_rows
P0, P1, E0 = array("f", f.P), array("f", f.P), array("f", f.est)
views = (byte_view(f.P, 0, 4 * N * N), byte_view(P1, 0, 4 * N * N))
nsame = 0


def nhc_run(r, qq, v, mnt):
    f.nhc_rows = r
    for i in range(N * N):
        f.P[i] = P0[i]
    for i in range(N):
        f.x[i] = 0.0
    for i in range(4):
        f.nav.q[i] = qq[i]
    for i in range(3):
        f.nav.v[i] = v[i]
    for i in range(N - IE):
        f.est[i] = E0[i]
    f.mount[0], f.mount[1] = mnt
    return f.update_nhc(0.12, 0.05)


def state_words():
    return struct.pack("%df" % (N - IE + 7), *(list(f.est) + list(f.nav.q) + list(f.nav.v)))


for r in range(20):
    qq = qnormalize(quat_from_euler(random.uniform(-0.1, 0.1), random.uniform(-0.1, 0.1), random.uniform(-3.1, 3.1)))
    v = (random.uniform(-20, 20), random.uniform(-20, 20), random.uniform(-0.5, 0.5))
    mnt = (random.uniform(-0.02, 0.02), random.uniform(-0.02, 0.02))
    ok1 = nhc_run(rows, qq, v, mnt)
    for i in range(N * N):
        P1[i] = f.P[i]
    w1 = state_words()
    ok2 = nhc_run(None, qq, v, mnt)
    nsame += ok1 == ok2 and views[0] == views[1] and w1 == state_words()
nheap = []
for r_ in (rows, None):
    f.nhc_rows = r_
    gc.collect(); a0 = gc.mem_alloc()
    for r in range(5):
        f.update_nhc(0.12, 0.05)
    nheap.append((gc.mem_alloc() - a0) // 5)
f.nhc_rows = rows
print("nhc", rows is not None, nsame, "bytes", nheap[0], "bytecode", nheap[1])
# the misalignment's turn and compensation (``covariance_thumb.turn``) against the bytecode
from mcu_twin.nav import turn_misalignment as TM
from mcu_twin.nav.covariance import M_WZ
mis = f.mis
tk = TM._turn
tsame = 0
for r in range(40):
    rz, z0 = random.uniform(-3.0, 3.0), random.uniform(-3.0, 3.0)
    mm = (0.0, -0.0) if r % 5 == 0 else (random.uniform(-1e-3, 1e-3), random.uniform(-1e-3, 1e-3))
    c9 = [random.uniform(-1.0, 1.0) for _ in range(9)]
    words = []
    for t in (tk, None):
        mis.tab = None if t is None else TM._table(mis.rot, mis.im, mis.z, mis.x, mis.m)
        f.rot[2], mis.z[0], mis.m[0], mis.m[1], mis.pending = rz, z0, mm[0], mm[1], False
        for i in range(9):
            f.im[i] = c9[i]
        for i in range(N):
            f.x[i] = 0.0
        mis.turn()
        f.rot[2] = rz + 0.25
        mis.compensate()
        words.append((struct.pack("5f", f.x[6], f.x[7], f.x[8], mis.z[0], mis.z[1]) + struct.pack("f", f.im[M_WZ]), mis.pending))
    tsame += words[0] == words[1]
mis.tab = TM._table(mis.rot, mis.im, mis.z, mis.x, mis.m)
mis.m[0] = 1e-4
gc.collect(); a0 = gc.mem_alloc()
for r in range(5):
    mis.turn()
    mis.compensate()
print("turn", tk is not None, tsame, "bytes", (gc.mem_alloc() - a0) // 5)
