"""Runs INSIDE the float32 board (tests/test_m4_float32.py): the Earth's terms on the FPU
(``earth_thumb.terms``) on random latitudes, heights and velocities -- with the heap locked -- and
the board's bytecode of them (``earth.step_terms``: libm's float32) beside it; the words printed
for the host to measure both against the double-precision values."""
import random, struct
import micropython
from array import array
from mcu_twin.nav import earth, earth_thumb
from mcu_twin.dsp.scale_thumb import table

random.seed(41)
ein, v, out = array("f", [0.0, 0.0]), array("f", [0.0] * 3), array("f", [0.0] * 10)
k = array("f", earth.THUMB_K)
tab = table(ein, v, k)
EDGES = (0.0, -0.0, 0.7853981, 0.7853982, -0.7853982, 1.5707, -1.5707, 1e-20, 0.87)
for n in range(300 + len(EDGES)):
    ein[0] = random.uniform(-1.5707, 1.5707) if n < 300 else EDGES[n - 300]
    ein[1] = random.uniform(-100.0, 5000.0)
    v[0], v[1] = random.uniform(-40.0, 40.0), random.uniform(-40.0, 40.0)
    micropython.heap_lock()
    earth_thumb.terms(tab, out, 10)
    micropython.heap_unlock()
    rm, rn, cl, wie, wen, g = earth.step_terms(ein[0], ein[1], v[0], v[1])
    ref = (rm, rn, cl, g) + tuple(2 * wie[i] + wen[i] for i in range(3)) + tuple(wie[i] + wen[i] for i in range(3))
    print("t", struct.pack("<4f", ein[0], ein[1], v[0], v[1]).hex(), struct.pack("<10f", *out).hex(),
          struct.pack("<10f", *ref).hex())
print("earth done")
