"""Runs INSIDE the float32 board (tests/test_m4_float32.py): the magnetometer's heading on the FPU
(``angles_thumb.angles``, MODE_HEADING and MODE_ROW) on random attitudes, fields and rates -- with
the heap locked -- and the board's bytecode of the same quantities (``measurements.mag_heading``,
``MagAiding.fuse``'s terms: libm's float32) beside it; the words printed for the host to measure
both against the double-precision values."""
import math, random, struct
import micropython
from array import array
from mcu_twin.nav import angles_thumb as A, covariance as cov, measurements as meas
from mcu_twin.nav.attitude import euler_from_quat, heading_of, qnormalize, quat_from_euler
from mcu_twin.nav.output import EULER_K
from mcu_twin.dsp.scale_thumb import table

random.seed(37)
DEG = math.pi / 180.0
AGE = 0.0029
q, gyr, est = array("f", [1.0, 0.0, 0.0, 0.0]), array("f", [0.0] * 3), array("f", [0.0] * 12)
w, k = array("f", [0.0] * A.W_LEN), array("f", EULER_K)
u = cov.staged_row()
tab = table(q, u, gyr, est)


class Nav:                      # the bytecode's stand-in of the nominal state: its attitude
    def __init__(self, q):
        self.q = q

    def euler(self):
        return euler_from_quat(self.q)


nav = Nav(q)
for n in range(400):
    big = n % 10 == 0           # now and then a steep tilt
    r_, p_ = random.uniform(-1.4, 1.4) if big else random.uniform(-0.4, 0.4), random.uniform(-1.2, 1.2) if big else random.uniform(-0.3, 0.3)
    qq = qnormalize(quat_from_euler(r_, p_, random.uniform(-3.14, 3.14)))
    for i in range(4):
        q[i] = qq[i]
    f = 10.0 ** random.uniform(-1, 3)               # [mGauss] any magnitude: the ratios count
    m = (f * random.uniform(-1, 1), f * random.uniform(-1, 1), f * random.uniform(-1, 1))
    for i in range(3):
        w[A.W_M + i] = m[i]
        gyr[i] = random.uniform(-40.0, 40.0)
    w[A.W_DECL] = random.uniform(-0.3, 0.3)
    w[A.W_TN] = random.uniform(0.0, 1000.0)
    w[A.W_TS] = w[A.W_TN] - random.uniform(0.0, 0.1)
    w[A.W_SIG2] = random.uniform(1e-5, 1e-3)
    w[A.W_AGE] = AGE
    est[3] = random.uniform(-0.02, 0.02)
    micropython.heap_lock()
    A.angles(tab, w, k, A.MODE_HEADING)
    A.angles(tab, w, k, A.MODE_ROW)
    micropython.heap_unlock()
    # the bytecode: MagAiding.fuse's heading and terms, the filter's z and H (measurements.mag_heading)
    e = nav.euler()
    hdg = (heading_of(w, e[0], e[1]) + w[A.W_DECL]) / DEG % 360.0
    sr, cr = math.sin(e[0]), math.cos(e[0])
    rate = (gyr[1] * sr + gyr[2] * cr) / math.cos(e[1]) * DEG
    jit = rate * AGE
    decl = w[A.W_DECL] + rate * (w[A.W_TN] - w[A.W_TS])
    sig = math.sqrt(w[A.W_SIG2] + jit * jit)
    z0, h = meas.mag_heading(nav, w, decl)
    print("m", struct.pack("<4f3f3f5f1f", q[0], q[1], q[2], q[3], w[0], w[1], w[2], gyr[0], gyr[1], gyr[2],
                           w[A.W_DECL], w[A.W_TS], w[A.W_TN], w[A.W_SIG2], est[3], AGE).hex(),
          struct.pack("<6f", w[A.W_HDG], u[cov.U_Z], u[cov.U_R], u[cov.U_H], u[cov.U_H + 1], u[cov.U_H + 2]).hex(),
          struct.pack("<6f", hdg, z0 - est[3], sig * sig, h[0], h[1], h[2]).hex(), u[cov.U_H + 3] == 1.0)
print("mag done")
