"""The EKF's covariance on CPython: numpy (``nav.covariance_numpy``) against the bytecode's loops.

Both paths give the same bits (tests/test_covariance_numpy.py); this measures, side by side in one
run, the cost of one covariance propagation and one scalar update (27 states) each way, and, given
a CAN log (a demo's ``can.csv``), the JN twin's CPU time over it each way, alternating (the
compiled modules, ``tgins compile``, where built).  Ratios travel, seconds do not.

Usage: python benchmarks/bench_covariance.py [CAN_CSV [ROUNDS]]
"""
import os
import random
import sys
import tempfile
import time
import timeit
from array import array

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from tools import compiled  # noqa: E402

compiled.activate()

from mcu_twin.nav import covariance as cov  # noqa: E402
from mcu_twin.nav.covariance import N  # noqa: E402
from test_covariance_numpy import _spd, _transition  # noqa: E402


def per_call():
    rng = random.Random(0)
    nzr = cov.transition_pattern()
    p0, f0 = _spd(rng), _transition(rng)
    p, f = array("f", p0), array("f", f0)
    a2, m = array("f", [0.0] * (N * N)), array("f", [0.0] * (N * N))
    ph, k, x = (array("f", [0.0] * N) for _ in range(3))

    def prop():
        p[:] = p0
        f[:] = f0
        cov.propagate(p, f, a2, m, nzr, 0.1)

    def upd():                          # a GPS axis: position, receiver error, latency
        p[:] = p0
        cov.scalar_update(p, x, ph, k, 0.1, (0, 18, 21), (1.0, 1.0, -3.0), 1.0, 1e9)

    vec = cov._vec
    for name, fn in (("propagation", prop), ("scalar update", upd)):
        t = {}
        for _ in range(3):                  # alternating, best of each
            for label, v in (("numpy", vec), ("loops", None)):
                cov._vec = v
                t[label] = min(t.get(label, 1e9), min(timeit.repeat(fn, number=20, repeat=3)) / 20)
        cov._vec = vec
        print(f"  {name:14s} numpy {t['numpy'] * 1e6:7.0f} us   loops {t['loops'] * 1e6:7.0f} us   "
              f"loops/numpy {t['loops'] / t['numpy']:.2f}")


def jn_replay(can_csv, rounds):
    from hil.rigs.system import unit_config_default
    from tools import bench
    cfg = unit_config_default()
    vec = cov._vec
    cpu = {"numpy": [], "loops": []}
    for _ in range(rounds):
        for label, v in (("numpy", vec), ("loops", None)):
            cov._vec = v
            with tempfile.TemporaryDirectory() as d:
                t0 = time.process_time()
                bench.replay(can_csv, cfg, d)
                cpu[label].append(time.process_time() - t0)
    cov._vec = vec
    print(f"  JN twin over {os.path.basename(can_csv)}: CPU numpy {' '.join('%.1f' % c for c in cpu['numpy'])} s, "
          f"loops {' '.join('%.1f' % c for c in cpu['loops'])} s; loops/numpy per round "
          + " ".join("%.2f" % (b / a) for a, b in zip(cpu["numpy"], cpu["loops"])))


def main():
    print("the EKF's covariance on CPython (27 states), numpy against the loops, same bits:")
    per_call()
    if len(sys.argv) > 1:
        jn_replay(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 2)


if __name__ == "__main__":
    main()
