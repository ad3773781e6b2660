"""Speed of the reference smoother and of the twin's EKF on imported data (issue 13).

    python benchmarks/bench_smoother.py [DURATION_S] [SEED]     (default 3600 s, seed 1)

One run, side by side: the realistic drive's JSD CAN stream (``tgins simulate --can-log``; past the
30 min route the car stands parked, GPS still at 5 Hz: the graph is as large), replayed into the JN
twin for the initial values, then
* the batch smoother (Levenberg-Marquardt): its solve [s] (goal: 1 h of 100 Hz IMU with 5 Hz GPS
  in <= 10 s), and apart from it the marginal covariances once a second;
* iSAM2 over the same factors: x real time (goal >= 10);
* the JN's EKF alone on the same samples (``estimator.ekf_run``, the ``--imu/--gnss`` path):
  x real time (goal >= 50).
Seconds are this machine's; the ratios to real time are what travels.  Counts: states, factors.
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from tools import compiled  # noqa: E402

compiled.activate()

from estimator import ekf_run, smoother  # noqa: E402
from hil.rigs.system import unit_config_default  # noqa: E402
from hil.world import scenarios  # noqa: E402
from tools import bench, simulate  # noqa: E402


def main(duration, seed):
    cfg = unit_config_default()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        simulate.run(scenarios.get("drive"), duration, seed, d, progress=False, mcu_runtime="cpython",
                     can_log=os.path.join(d, "can.csv"))
        t_sim = time.perf_counter() - t0
        log, probe, rec, jn_wall, _ = bench.replay(os.path.join(d, "can.csv"), cfg, d, duration)
    span = rec.duration_s
    print("data: %.0f s, %d IMU samples (%.0f Hz), %d GPS fixes (%.1f Hz); simulated in %.0f s; JN replay %.0fx real time"
          % (span, len(rec.imu["t"]), len(rec.imu["t"]) / span, len(rec.gps["t_rx"]), len(rec.gps["t_rx"]) / span,
             t_sim, span / jn_wall))
    guide = smoother.guide_of(log)
    sm = smoother.Smoother(cfg)
    sm.batch(rec, guide, covariances=True)
    tm = sm.timing
    print("batch smoother: %d states; preintegration %.1f s, graph %.1f s, linearised custom factors + "
          "optimisation %.1f s: solve %.1f s "
          "(goal <= %.0f s for this span: %.2fx the goal); marginals once a second %.1f s"
          % (sm.counts["states"], tm["preintegration_s"], tm["build_s"], tm["optimise_s"],
             tm["solve_s"], 10.0 * span / 3600.0, tm["solve_s"] / (10.0 * span / 3600.0), tm["marginals_s"]))
    si = smoother.Smoother(cfg)
    si.incremental(rec, guide)
    print("iSAM2: %d updates in %.1f s: %.1fx real time (goal >= 10)" % (
        si.timing["updates"], si.timing["solve_s"], span / si.timing["solve_s"]))
    t1 = time.perf_counter()
    _, _, counts = ekf_run.run(rec, cfg)
    w = time.perf_counter() - t1
    print("the JN's EKF alone on the samples: %.1f s, %.1fx real time (goal >= 50); %d GPS updates"
          % (w, span / w, counts["gps_updates"]))


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0, int(sys.argv[2]) if len(sys.argv) > 2 else 1)
