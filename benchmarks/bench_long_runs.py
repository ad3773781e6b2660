"""Long runs (issue 11): hours of driving and an 18 h static record complete, and the memory a demo
needs grows only with the decoded log it keeps.

Runs, each as its own ``tgins`` process (the way a user runs them): ``tgins demo --duration`` for
each of DEMO_S, and ``tgins simulate --scenario static --duration 64800 --can-log`` (the JSD
attached, 18 h).  Prints wall time, real-time factor and the peak resident memory of the process
and its children (``os.wait4``), and for the demos the size of what they keep by design: the
decoded log (the data messages as bytes, ``Recorder``), the 100 Hz truth for the report, the NEES
samples.  Usage: python benchmarks/bench_long_runs.py [DEMO_S ... | --no-demos] [--static S] [--out DIR]
(default 3600 14400, --static 64800; --static 0: none).
"""
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def _run(args, out):
    t0 = time.perf_counter()
    with open(os.path.join(out, "stdout.txt"), "w") as f:
        p = subprocess.Popen([sys.executable, "-m", "tools.cli"] + args, cwd=os.path.join(HERE, ".."), stdout=f,
                             stderr=subprocess.STDOUT)
        _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    return os.waitstatus_to_exitcode(status), wall, ru.ru_maxrss / 1024.0          # [MiB] (Linux: KiB)


def main():
    args = sys.argv[1:]
    static_s, out_top = 64800.0, None
    if "--static" in args:
        k = args.index("--static")
        static_s = float(args[k + 1])
        del args[k:k + 2]
    if "--out" in args:
        k = args.index("--out")
        out_top = args[k + 1]
        del args[k:k + 2]
    no_demos = "--no-demos" in args
    args = [a for a in args if a != "--no-demos"]
    demos = [] if no_demos else ([float(a) for a in args] or [3600.0, 14400.0])
    out_top = out_top or tempfile.mkdtemp(prefix="tgins-long-")
    print(f"long runs in {out_top}; CPython {sys.version.split()[0]}, {os.cpu_count()} CPUs")
    print(f"{'run':44s} {'exit':>4s} {'wall [s]':>9s} {'x real':>7s} {'peak RSS [MiB]':>15s}  kept by design")
    for d in demos:
        out = os.path.join(out_top, f"demo{int(d)}")
        os.makedirs(out, exist_ok=True)
        rc, wall, rss = _run(["demo", "--duration", str(d), "--quiet", "--no-plots", "--out", out], out)
        kept = ""
        if rc == 0:
            rep = json.load(open(os.path.join(out, "report.json")))
            n = rep["data_messages"]
            log_mib = n * 150 / 2**20                     # the extended layout's content, as the recorder keeps it
            truth_mib = d * 100 * 16 * 8 / 2**20           # 100 Hz truth, 16 doubles a row
            kept = (f"log {n} messages ~{log_mib:.0f} MiB as bytes (~{n * 31 * 8 / 2**20:.0f} MiB decoded), "
                    f"truth ~{truth_mib:.0f} MiB; hRMSE {rep.get('pos_h_rmse_m', float('nan')):.2f} m, "
                    f"NEES in band {rep.get('nees_in_bounds_frac', float('nan')):.3f}")
        print(f"{'tgins demo --duration %g' % d:44s} {rc:4d} {wall:9.0f} {d / wall:7.1f} {rss:15.0f}  {kept}", flush=True)
    if static_s:
        out = os.path.join(out_top, "static")
        os.makedirs(out, exist_ok=True)
        rc, wall, rss = _run(["simulate", "--scenario", "static", "--duration", str(static_s), "--quiet",
                              "--can-log", os.path.join(out, "can.log"), "--out", out], out)
        size = os.path.getsize(os.path.join(out, "can.log")) / 2**20 if rc == 0 else 0.0
        print(f"{'tgins simulate static %g s --can-log' % static_s:44s} {rc:4d} {wall:9.0f} {static_s / wall:7.1f} "
              f"{rss:15.0f}  CAN log {size:.0f} MiB on disk (written as it runs)", flush=True)


if __name__ == "__main__":
    main()
