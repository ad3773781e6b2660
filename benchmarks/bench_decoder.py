"""Host decoder speed: MB/s of a JN capture through ``serial_frames.Decoder`` (DESIGN 5: >= 20 MB/s).

Side by side in one run: the decoder as shipped (a message body taken as one run) and the same state
machine fed strictly byte by byte (what it did before), over the VCP capture of a simulated drive
(the extended layout, 143-byte data messages at 100 Hz), best of ROUNDS.
Usage: python benchmarks/bench_decoder.py [SECONDS [ROUNDS]]
"""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hil.rigs.system import SystemRig         # noqa: E402
from hil.world import scenarios              # noqa: E402
from mcu_twin.link import serial_frames as sf   # noqa: E402


def _rate(feed_name, capture, piece):
    d = sf.Decoder(on_text=lambda f: None, on_data=lambda b, x: None)
    feed = getattr(d, feed_name)
    t0 = time.perf_counter()
    for i in range(0, len(capture), piece):
        feed(capture[i:i + piece])
    d.flush(bytewise=feed_name == "feed_bytewise")
    return len(capture) / (time.perf_counter() - t0) / 1e6, d.data


def main():
    dur = float(sys.argv[1]) if len(sys.argv) > 1 else 90.0
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    sc = scenarios.get("drive")
    rig = SystemRig(sc, 1, jn_kwargs={"layout": "extended", "init_s": 5.0})
    cap = bytearray()
    rig.connect("vcp", lambda t_ns, data: cap.extend(data))
    rig.run(dur)
    rig.close()
    cap = bytes(cap)
    print(f"capture: {len(cap) / 1e6:.2f} MB ({dur:.0f} s of the drive, VCP, extended layout)")
    for piece, what in ((len(cap), "whole capture at once (a file)"), (4096, "4 KiB reads (a port)")):
        best = {}
        for _ in range(rounds):
            for name in ("feed", "feed_bytewise"):
                r, n = _rate(name, cap, piece)
                best[name] = max(best.get(name, 0.0), r)
        print(f"  {what}: {best['feed']:.1f} MB/s (byte by byte: {best['feed_bytewise']:.1f} MB/s, "
              f"{best['feed'] / best['feed_bytewise']:.1f}x; goal >= 20 MB/s), {n} data messages")
    hostile = b"##;512;" * 20_000                   # back-to-back false headers, each claiming 512 bytes
    best = {}
    for _ in range(rounds):
        for name in ("feed", "feed_bytewise"):
            r, _ = _rate(name, hostile, 4096)
            best[name] = max(best.get(name, 0.0), r)
    print(f"  back-to-back false '##;512;' headers, 4 KiB reads: {best['feed']:.2f} MB/s "
          f"(byte by byte: {best['feed_bytewise']:.3f} MB/s)")


if __name__ == "__main__":
    main()
