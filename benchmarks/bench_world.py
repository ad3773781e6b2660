"""World speed: simulated seconds per wall second for the `drive` scenario, all devices at byte level.

Runs, side by side in one process:
  record  -- the world alone as `tgins simulate` runs it (gyro frames vectorised to the recorders);
  deliver -- every gyro frame sent on its UART line as a clock event and received by a
             callback, as the firmware twin will receive it (the per-event cost the twins pay).
Prints the real-time factors and their ratio.  Usage: python benchmarks/bench_world.py [SECONDS]
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hil.world import bringup, scenarios    # noqa: E402
from hil.world.world import World                 # noqa: E402
from tools import simulate                  # noqa: E402


def run_record(duration):
    with tempfile.TemporaryDirectory() as d:
        s = simulate.run(scenarios.get("drive"), duration, 1, d, progress=False)
    return s["realtime_factor"]


def run_deliver(duration):
    w = World(scenarios.get("drive"), 1, gyro_mode="deliver")
    got = [0]
    for line in w.gyro_lines + [w.mag_tx, w.gps_tx]:
        line.connect(lambda t, data: got.__setitem__(0, got[0] + len(data)))
    bringup.schedule(w)
    t0 = time.perf_counter()
    w.run(duration)
    wall = time.perf_counter() - t0
    return duration / wall, got[0], w.clock.events_run


def main():
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 200.0
    rec = run_record(duration)
    dl, nbytes, events = run_deliver(duration)
    print(f"drive, {duration:.0f} s simulated, CPython {sys.version.split()[0]}")
    print(f"  world alone (record):        {rec:8.1f} x real time")
    print(f"  per-frame delivery (deliver): {dl:8.1f} x real time  ({events} clock events, {nbytes} bytes received)")
    print(f"  ratio record/deliver:         {rec / dl:8.2f}")
    print(f"  goal >= 100x for the world alone: {'met' if rec >= 100 else 'NOT met'}")


if __name__ == "__main__":
    main()
