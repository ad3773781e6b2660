"""MAVLink publishing's cost on ``tgins replay --speed max`` (issue 15: <= 10 % more wall time).

A 1-hour log (the extended layout at 100 Hz, built as ``bench_parse.py`` builds its capture, then
parsed and written by the same code as ``tgins parse``), replayed at --speed max with no view,
with and without ``--mavlink udpout:127.0.0.1:PORT`` (a bound socket that nobody reads: the
kernel drops what overflows, as a real link does), alternating, best of ROUNDS; in process (the
player alone) and the whole command.  The publisher sends at wall-clock rates from its own
thread, so its cost is the messages per wall second, not per record.
Usage: python benchmarks/bench_mavlink.py [HOURS [ROUNDS]]
"""
import os
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(__file__))

from bench_parse import capture                      # noqa: E402
from mavlink_out.publisher import Publisher          # noqa: E402
from tools import capture_parser, matlog, replay     # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..")


def main():
    hours = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    url = "udpout:127.0.0.1:%d" % sink.getsockname()[1]
    with tempfile.TemporaryDirectory() as d:
        log = os.path.join(d, "log.mat")
        cap, _ = capture(hours)
        matlog.save_recording(log, capture_parser.parse(cap))
        print(f"log: {hours:g} h, {os.path.getsize(log) / 1e6:.0f} MB")
        best = {"load": [], "without": [], "with": []}
        sent = None
        for _ in range(rounds):
            for what in ("without", "with"):
                t0 = time.perf_counter()
                p = replay.Player(log, float("inf"))
                best["load"].append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                pub = Publisher(url) if what == "with" else None
                if pub:
                    pub.set_layout(p.names)
                    p.listeners.append(pub)
                p.run()
                if pub:
                    pub.close()
                    sent = sum(pub.sent.values())
                best[what].append(time.perf_counter() - t0)
        a, b = min(best["without"]), min(best["with"])
        print(f"  in process: loading the log {min(best['load']):.2f} s; playing it {a:.3f} s without, {b:.3f} s "
              f"with MAVLink (+{b - a:.3f} s; {sent} messages sent in the last run)")
        cmd = {"without": [], "with": []}
        for _ in range(rounds):
            for what in ("without", "with"):
                args = [sys.executable, "-m", "tools.cli", "replay", log, "--speed", "max", "--view", "none"]
                if what == "with":
                    args += ["--mavlink", url]
                t0 = time.perf_counter()
                subprocess.run(args, check=True, capture_output=True, cwd=ROOT)
                cmd[what].append(time.perf_counter() - t0)
        a, b = min(cmd["without"]), min(cmd["with"])
        print(f"  the whole command ('tgins replay LOG --speed max --view none'): {a:.2f} s without, {b:.2f} s with "
              f"'--mavlink': {b / a:.3f}x ({(b / a - 1) * 100:+.1f} %; goal <= +10 %)")


if __name__ == "__main__":
    main()
