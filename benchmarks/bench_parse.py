"""``tgins parse`` speed on a 1-hour capture (issue 14: >= 100 MB/s, a 1 h capture in < 1 s).

A capture of the extended layout at 100 Hz (146-byte data messages, ~52 MB an hour) with the
unit's status messages, built with the protocol's own tables; a damaged copy (0.1 % of the
messages with a flipped bit, junk bursts, a cut) beside it.  Side by side in one run: the bulk
parser (``tools.capture_parser``), the byte-fed recorder (``Recorder.feed``, what a live port
uses), both giving the same result (checked), then the ``.mat`` write and the whole command.
Usage: python benchmarks/bench_parse.py [HOURS]
"""
import binascii
import os
import random
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from mcu_twin.link import serial_frames as sf     # noqa: E402
from tools import capture_parser, matlog         # noqa: E402
from tools.recorder import Recorder, layout_dtype  # noqa: E402


def data_messages(m, fields=sf.EXTENDED_FIELDS, seed=1):
    """``m`` data messages of ``fields`` at 100 Hz, smooth values, as the unit frames them."""
    lay = sf.Layout(fields)
    rng = np.random.default_rng(seed)
    rows = np.zeros(m, layout_dtype(lay))
    for n in lay.names:
        if n.startswith("time"):
            rows[n] = np.arange(m) * 10
        elif n != sf.CRC_FIELD[0]:
            rows[n] = np.cumsum(rng.normal(0, 0.01, m)) + rng.uniform(-50, 50)
    rows["_end"] = 0x3B
    x = lay.size + 1
    head = b"##;%d;" % x
    content = rows.view(np.uint8).reshape(m, x)
    if lay.crc:
        k = lay.size - 2
        seed_crc = binascii.crc_hqx(head, 0xFFFF)
        flat = content.tobytes()
        rows[sf.CRC_FIELD[0]] = [binascii.crc_hqx(flat[i * x:i * x + k], seed_crc) for i in range(m)]
        content = rows.view(np.uint8).reshape(m, x)
    L = len(head) + x + 4
    out = np.empty((m, L), np.uint8)
    out[:, :len(head)] = np.frombuffer(head, np.uint8)
    out[:, len(head):len(head) + x] = content
    out[:, len(head) + x] = content.sum(axis=1, dtype=np.uint32).astype(np.uint8)
    out[:, len(head) + x + 1:] = np.frombuffer(b";\r\n", np.uint8)
    return out.tobytes(), L


def capture(hours):
    m = int(hours * 3600 * 100)
    body, L = data_messages(m)
    cut = (m // 3) * L
    return (sf.status_message(sf.STATUS_WAITING) + sf.info_message(sf.EXTENDED_FIELDS) +
            sf.status_message(sf.STATUS_INIT) + body[:cut] + sf.status_message(sf.STATUS_EKF) + body[cut:]), L


def damaged(cap, L, rng):
    c = bytearray(cap)
    n = len(c) // L
    for _ in range(n // 1000):
        k = rng.randrange(len(c))
        c[k] ^= 1 << rng.randrange(8)
    for _ in range(50):
        k = rng.randrange(len(c))
        c[k:k] = bytes(rng.randrange(256) for _ in range(rng.randint(10, 400)))
    for _ in range(20):
        k = rng.randrange(len(c))
        del c[k:k + rng.randint(1, 300)]
    return bytes(c)


def state(r):
    return ([(lay.names, bytes(b)) for lay, b in r.segments], r.n_records, r.texts, r.skipped, r.crc_errors,
            r.decoder.text, r.decoder.data, r.decoder.bad)


def best(f, rounds):
    t = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = f()
        t.append(time.perf_counter() - t0)
    return min(t), out


def main():
    hours = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
    t0 = time.perf_counter()
    cap, L = capture(hours)
    bad = damaged(cap, L, random.Random(3))
    print(f"capture: {len(cap) / 1e6:.1f} MB ({hours:g} h, extended layout, {L}-byte data messages at 100 Hz; "
          f"built in {time.perf_counter() - t0:.1f} s); damaged copy {len(bad) / 1e6:.1f} MB")
    for name, c in (("intact", cap), ("damaged", bad)):
        tb, rb = best(lambda: capture_parser.parse(c), 3)

        def byte_fed():
            r = Recorder()
            r.feed(c)
            r.close()
            return r
        tf, rf = best(byte_fed, 1)
        same = state(rb) == state(rf)
        print(f"  {name}: bulk {len(c) / tb / 1e6:.0f} MB/s ({tb:.2f} s), byte-fed {len(c) / tf / 1e6:.1f} MB/s "
              f"({tf:.2f} s): {tf / tb:.1f}x; same result: {same}; {rb.n_records} messages, {rb.decoder.bad} bad "
              f"frames, {rb.crc_errors} CRC errors")
        if not same:
            raise SystemExit("the bulk parser's result differs from the byte-fed decoder's")
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "capture.bin")
        with open(path, "wb") as f:
            f.write(cap)
        tw, _ = best(lambda: matlog.save_recording(os.path.join(d, "log.mat"), capture_parser.parse_file(path)), 2)
        print(f"  parse + .mat write (in process): {tw:.2f} s ({len(cap) / tw / 1e6:.0f} MB/s), "
              f".mat {os.path.getsize(os.path.join(d, 'log.mat')) / 1e6:.0f} MB")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "tools.cli", "parse", path, "-o", os.path.join(d, "cli.mat")],
                       check=True, capture_output=True, cwd=os.path.join(os.path.dirname(__file__), ".."))
        tc = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import tools.cli, numpy, scipy.io"], check=True,
                       cwd=os.path.join(os.path.dirname(__file__), ".."))
        ti = time.perf_counter() - t0
        print(f"  the whole 'tgins parse' command: {tc:.2f} s, of which {ti:.2f} s is starting Python and importing "
              f"numpy/scipy")


if __name__ == "__main__":
    main()
