"""Hardware in the loop's timing (issue 18): the four-process chain ``tgins hil`` (world -> twin jsd
-> CAN -> twin jn -> pty -> record) at 1x real time for ``MINUTES``, and a sweep of ``--speed``.

Printed per run: the JN's output period between arrivals at the recorder's end of the cable [ms of
unit time] and its latency behind the world (arrival minus the wall instant the world was at the
message's time stamp) [ms of wall time], mean and p99; the gaps in the output's time stamps; the
"Sensor data lost" events before the end; the CAN frames the JN missed; and the navigation's
scores against the truth.  A speed is *sustained* when the JN missed no CAN frame, said "Sensor
data lost" only when the JSD stopped, and at most 1 % of its time stamps leave a gap.
Usage: python benchmarks/bench_hil.py [MINUTES [SWEEP_S [SPEED ...]]]   (default 10, 120, 1 2 3 4 6)
"""
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hil.world import scenarios          # noqa: E402
from tools import hil_chain              # noqa: E402

LOST = "Sensor data lost - reset unit"


def one(duration_s, speed, seed=1):
    with tempfile.TemporaryDirectory() as d:
        try:
            rep = hil_chain.run_hil(scenarios.get("drive"), seed, duration_s, speed, d, plot=False)
        except hil_chain.ChainError as e:
            print("%gx: the chain failed: %s" % (speed, e), flush=True)
            return None
    st = rep["status_messages"]
    lost_mid = st[:-1].count(LOST) if st and st[-1] == LOST else st.count(LOST)
    t = rep["timing"]
    missed = rep["jsd"]["can_frames"] - rep["jn"].get("can_frames", 0)      # no counters: the JN ended early
    ok = missed == 0 and lost_mid == 0 and t["stamp_gaps"] <= 0.01 * t["messages"]
    return rep, lost_mid, missed, ok


def line(label, rep, lost_mid, missed, ok):
    t = rep["timing"]
    print("%-12s %6.0f s wall  period %5.2f / %5.2f ms  latency %5.2f / %6.2f ms  gaps %4d  lost %d  "
          "CAN missed %5d  horiz %.2f m  yaw %.3f deg  %s" % (
              label, rep["wall_s"], t["arrival_period_ms"]["mean"], t["arrival_period_ms"]["p99"],
              t["latency_ms"]["mean"], t["latency_ms"]["p99"], t["stamp_gaps"], lost_mid, missed,
              rep.get("pos_h_rmse_m", float("nan")), rep.get("yaw_rmse_deg", float("nan")),
              "sustained" if ok else "NOT sustained"), flush=True)


def main():
    minutes = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    sweep_s = float(sys.argv[2]) if len(sys.argv) > 2 else 120.0
    speeds = [float(x) for x in sys.argv[3:]] or [1.0, 2.0, 3.0, 4.0, 6.0]
    if not hil_chain.netns_ok():
        print("bench_hil: no private network namespace here (unshare -n): the chain cannot run")
        return 2
    print("columns: period mean / p99 [ms unit time], latency mean / p99 [ms wall]")
    res = one(minutes * 60.0, 1.0)
    if res:
        line("1x %g min" % minutes, *res)
    best = 0.0
    for sp in speeds:
        res = one(sweep_s, sp)
        if res:
            line("%gx %g s" % (sp, sweep_s), *res)
        if res and res[3]:
            best = max(best, sp)
    print("highest speed sustained: %gx real time (of %s)" % (best, ", ".join("%gx" % s for s in speeds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
