"""The CAN log in python-can's CSV: ``hil/rigs/can_csv.py`` against python-can's own writer and
reader, side by side, alternating, on the frames of a CAN log (a demo's ``can.csv``).

Both write the same bytes and read the same records (tests/test_can_csv.py); this measures the
CPU of each way: writing every data frame of the log, and reading the log back into records.
Ratios travel, seconds do not.

Usage: python benchmarks/bench_can_csv.py CAN_CSV [ROUNDS]
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import can  # noqa: E402

from hil.rigs.can_csv import CsvFrameLog, CsvFrameReader  # noqa: E402


def write_python_can(frames, path):
    w = can.io.CSVWriter(path)
    for t_ns, can_id, data in frames:
        w.on_message_received(can.Message(timestamp=t_ns / 1e9, arbitration_id=can_id,
                                          is_extended_id=False, data=data))
    w.stop()


def write_ours(frames, path):
    w = CsvFrameLog(path)
    for t_ns, can_id, data in frames:
        w.frame(t_ns, can_id, data)
    w.stop()


def read_python_can(path):
    return [(m.timestamp, m.arbitration_id, m.is_remote_frame, m.is_error_frame, bytes(m.data))
            for m in can.io.CSVReader(path)]


def read_ours(path):
    return list(CsvFrameReader(path))


def cpu(f, *args):
    t = time.process_time()
    out = f(*args)
    return time.process_time() - t, out


def main(argv):
    if not argv:
        sys.exit("usage: python benchmarks/bench_can_csv.py CAN_CSV [ROUNDS]")
    path, rounds = argv[0], int(argv[1]) if len(argv) > 1 else 3
    try:
        records = read_ours(path)
    except (OSError, ValueError) as e:
        sys.exit(f"{path}: cannot read as python-can's CSV: {e}")
    frames = [(round(ts * 1e9), i, d) for ts, i, r, e, d in records if not (r or e)]
    print(f"{len(frames)} data frames of {path}, {rounds} rounds alternating (CPU seconds)")
    with tempfile.TemporaryDirectory() as d:
        a, b = os.path.join(d, "python_can.csv"), os.path.join(d, "ours.csv")
        res = {k: [] for k in ("write python-can", "write can_csv", "read python-can", "read can_csv")}
        for _ in range(rounds):
            res["write python-can"].append(cpu(write_python_can, frames, a)[0])
            res["write can_csv"].append(cpu(write_ours, frames, b)[0])
            t_theirs, theirs = cpu(read_python_can, a)
            t_ours, ours = cpu(read_ours, b)
            res["read python-can"].append(t_theirs)
            res["read can_csv"].append(t_ours)
        with open(a, "rb") as fa, open(b, "rb") as fb:
            same_bytes = fa.read() == fb.read()
    for k, v in res.items():
        print(f"  {k:17s} {' '.join('%.2f' % x for x in v)} s")
    for op in ("write", "read"):
        ratio = sum(res[op + " python-can"]) / sum(res[op + " can_csv"])
        print(f"  {op}: python-can / can_csv {ratio:.2f}x")
    print(f"  the same bytes written: {same_bytes}; the same records read: {theirs == ours}")


if __name__ == "__main__":
    main(sys.argv[1:])
