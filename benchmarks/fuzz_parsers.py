"""Fuzz every byte parser of the firmware and the host with mutated inputs (issue 11).

For each parser, N inputs built from real messages of its protocol with random damage (bit flips,
byte insertions, deletions, truncation, junk before and between, false headers), each followed by
intact messages.  Counted per parser: exceptions (must be 0), intact messages lost (an intact
message after damage not delivered with its values: must be 0) and bad-check messages accepted
(a message whose checksum or CRC does not match its content, delivered: must be 0; the check is
recomputed here, independently of the parser).  Protocols without a check (ADS1282 words,
HMR-2300 samples, CAN payloads, whose CRC is the controller's) count exceptions and losses only.

Usage: python benchmarks/fuzz_parsers.py [N [SEED]]   (default N = 1 000 000 per parser);
``run(n, seed)`` is what tests/test_fuzz.py runs with a small N.
"""
import os
import random
import struct
import sys
import time
import traceback

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from mcu_twin.drivers import ads1282, dsp3100, hmr2300, nmea, ubx                  # noqa: E402
from mcu_twin.drivers.neo6 import Neo6Driver                                       # noqa: E402
from mcu_twin.link import can_frames as cf, serial_frames as sf                    # noqa: E402
from mcu_twin.link.jsd_data import JsdData                                         # noqa: E402


def mutate(rng, b, max_ops=4):
    """``b`` with 1..max_ops random edits: flip a bit, insert, delete, overwrite, truncate."""
    b = bytearray(b)
    for _ in range(rng.randint(1, max_ops)):
        op = rng.randrange(5)
        if not b:
            b.append(rng.randrange(256))
            continue
        k = rng.randrange(len(b))
        if op == 0:
            b[k] ^= 1 << rng.randrange(8)
        elif op == 1:
            b.insert(k, rng.randrange(256))
        elif op == 2:
            del b[k]
        elif op == 3:
            b[k] = rng.choice((0x24, 0x23, 0x3B, 0x0D, 0x0A, 0x2A, 0xB5, 0x62, rng.randrange(256)))
        else:
            del b[k:]
    return bytes(b)


def junk(rng, n=24, alphabet=None):
    return bytes(rng.choice(alphabet) if alphabet else rng.randrange(256) for _ in range(rng.randrange(n)))


class Tally:
    def __init__(self, name):
        self.name, self.inputs, self.exceptions, self.lost, self.bad_accepted = name, 0, 0, 0, 0
        self.first_error = None

    def run(self, fn):
        self.inputs += 1
        try:
            fn(self)
        except Exception:
            self.exceptions += 1
            if self.first_error is None:
                self.first_error = traceback.format_exc()

    def row(self):
        return {"parser": self.name, "inputs": self.inputs, "exceptions": self.exceptions,
                "intact_lost": self.lost, "bad_check_accepted": self.bad_accepted}


# ------------------------------------------------------------------ DSP-3100 gyro frames (one burst each)
def fuzz_gyro(rng, t):
    p = dsp3100.GyroParser()
    good = bytearray(5)
    c = rng.randint(dsp3100.COUNT_MIN, dsp3100.COUNT_MAX)
    dsp3100.encode_into(good, 0, c, 1)
    bad = mutate(rng, good)
    p.on_burst(bad, len(bad))
    n_good = p.good
    # the frames of the burst that pass their checksum (recomputed here) with the valid bit
    expect = sum(1 for off in range(0, len(bad), 5) if dsp3100.checksum(*bad[off:off + 4]) == bad[off + 4]
                 and bad[off + 3] & 1) if bad and len(bad) % 5 == 0 else 0
    t.bad_accepted += max(0, n_good - expect)
    t.lost += max(0, expect - n_good)
    p.on_burst(good, 5)
    if p.good != n_good + 1 or p.count != c:
        t.lost += 1


# ------------------------------------------------------------------ ADS1282 32-bit words
def fuzz_adc(rng, t):
    w = bytes(rng.randrange(256) for _ in range(4))
    v = ads1282.decode_word(*w)
    if v != int.from_bytes(w, "big", signed=True):
        t.lost += 1


# ------------------------------------------------------------------ HMR-2300 binary samples (one burst each)
class _Port:
    def write(self, b):
        pass

    def set_baud(self, b):
        pass


def fuzz_hmr(rng, t):
    d = hmr2300.Hmr2300Driver(_Port())
    d.state = hmr2300.ST_RUNNING
    xyz = [rng.randint(-30000, 30000) for _ in range(3)]
    good = struct.pack(">hhh", *xyz) + b"\r"
    bad = mutate(rng, good)
    d.on_burst(bad, len(bad))
    d.on_burst(good, len(good))
    want = [v / 15.0 for v in xyz]
    if any(abs(a - b) > 1e-3 for a, b in zip(d.mag_mgauss, want)):
        t.lost += 1


# ------------------------------------------------------------------ NEO-6: NMEA + UBX ACK on one UART
_NMEA = [b"GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,",
         b"GPRMC,101500.20,A,5005.21999,N,01425.26010,E,27.204,130.50,200515,,,A",
         b"GNGLL,4404.14012,N,12118.85993,W,001037.00,A,A",
         b"GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1"]


def _sentence(body):
    return b"$" + body + b"*%02X\r\n" % nmea.nmea_checksum(body, 0, len(body))


def _nmea_ok(s):
    """An NMEA sentence ``$...*hh`` whose checksum matches (recomputed here)."""
    if not s.startswith(b"$") or b"*" not in s:
        return False
    body, _, ck = s[1:].partition(b"*")
    try:
        return int(ck[:2], 16) == nmea.nmea_checksum(body, 0, len(body))
    except ValueError:
        return False


def fuzz_neo6(rng, t):
    d = Neo6Driver(_Port())
    src = _sentence(rng.choice(_NMEA[:3]))
    parts = [junk(rng, 16), mutate(rng, src)]
    if rng.random() < 0.3:
        parts.append(mutate(rng, ubx.ack(6, rng.choice((0, 8)), True)))
    if rng.random() < 0.2:
        parts.append(bytes.fromhex("b562") + junk(rng, 10))
    stream = b"".join(parts)
    good0 = d.nmea.good
    d.on_burst(stream, len(stream))
    d.nmea.finish()                # the main loop's parse of what the callback queued
    accepted = d.nmea.good - good0
    if accepted:                   # what came through must be a sentence with a right checksum in the stream
        ok = [s for s in (b"$" + x for x in stream.split(b"$")[1:]) if _nmea_ok(s)]
        if len(ok) < accepted:
            t.bad_accepted += accepted - len(ok)
    intact = [_sentence(b) for b in _NMEA]
    ack = ubx.ack(6, 1, True)
    tail = b"".join(intact[:2]) + ack + b"".join(intact[2:]) + b"\r\n" * 40   # the line goes on
    g = d.nmea.good
    d.ubx.acked = -1
    d.on_burst(tail, len(tail))
    d.nmea.finish()
    # GGA, RMC, GLL are parsed, GSA skipped; the ACK is received; nothing of the tail is lost
    if d.nmea.good - g != 3 or d.ubx.acked != (6 << 8) | 1 or not d.nmea.rmc_valid:
        t.lost += 1


# ------------------------------------------------------------------ CAN frames into the navigation unit
def fuzz_can(rng, t):
    d = JsdData()
    for _ in range(4):
        cid = rng.choice([i for i, _, _ in cf.FRAMES] + [rng.randrange(0x800)])
        data = bytes(rng.randrange(256) for _ in range(rng.choice((0, 3, 8, 8, 8))))
        d.on_frame(cid, data, len(data))
    buf = bytearray(8)
    cf.pack_ff(buf, 0.25, -0.5)
    d.on_frame(cf.ID_ACC_XY, bytes(buf), 8)
    cf.pack_time(buf, 123456)
    d.on_frame(cf.ID_TIME, bytes(buf), 8)
    if d.acc[0] != 0.25 or d.acc[1] != -0.5 or d.jsd_ms != 123456 or not d.new_sample:
        t.lost += 1


# ------------------------------------------------------------------ the serial decoder (host and JN)
_LAYOUT = sf.Layout(sf.EXTENDED_FIELDS)
_ENC = sf.DataEncoder(_LAYOUT)


def _check_ok(msg):
    """A whole message (from its first byte) whose framing and checks hold, recomputed here."""
    try:
        head_end = msg.index(b";", 3) + 1
        x = int(msg[3:head_end - 1])
    except ValueError:
        return False
    content = msg[head_end:head_end + x]
    tail = msg[head_end + x:head_end + x + 4]
    if len(content) != x or len(tail) < 1 or tail[0] != sf.checksum(content, 0, x) or content[-1:] != b";":
        return False
    if msg[:1] == b"#" and x == _LAYOUT.size + 1:
        k = len(msg[:head_end]) + _LAYOUT.size - 2
        whole = msg[:head_end] + content
        return sf.crc16(whole, 0, k) == whole[k] | (whole[k + 1] << 8)
    return True


def fuzz_serial(rng, t):
    from tools.recorder import Recorder
    rec = Recorder()
    info = sf.info_message(sf.EXTENDED_FIELDS)
    rec.feed(info)
    rows = [[k] + [rng.uniform(-1e3, 1e3) for _ in range(_LAYOUT.n_values - 1)] for k in range(2)]
    msgs = [bytes(_ENC.encode(r)) for r in rows]
    status = sf.status_message(rng.choice((sf.STATUS_EKF, sf.STATUS_LOST)))
    src = rng.choice((msgs[0], status, msgs[0] + status))
    dam = mutate(rng, src)
    if rng.random() < 0.2:
        dam = b"##;512;" * rng.randrange(1, 4) + dam
    n0 = rec.n_records
    fed = junk(rng, 16) + dam
    rec.feed(fed)
    accepted = rec.n_records - n0
    if accepted:                   # each must stand intact in what was fed (junk and damage may make one)
        for got in rec.records[n0:]:
            raw = bytes(_ENC.encode(list(got[:_LAYOUT.n_values])))
            if not (raw in fed and _check_ok(raw)):
                t.bad_accepted += 1
    tt = len(rec.texts)
    rec.feed(msgs[1] + status)
    rec.decoder.flush()
    if rec.n_records < n0 + accepted + 1 or rec.records[-1][0] != 1 or len(rec.texts) < tt + 1 or \
            rec.texts[-1][1][1] != status.split(b";")[3].decode():
        t.lost += 1


PARSERS = (("DSP-3100 gyro frames", fuzz_gyro), ("ADS1282 words", fuzz_adc), ("HMR-2300 samples", fuzz_hmr),
           ("NEO-6 NMEA + UBX", fuzz_neo6), ("CAN frames (JN)", fuzz_can), ("serial decoder (host)", fuzz_serial))


def run(n, seed=1, progress=None):
    rows = []
    for name, fn in PARSERS:
        rng = random.Random(f"{seed}-{name}")
        t = Tally(name)
        t0 = time.perf_counter()
        for _ in range(n):
            t.run(lambda tally: fn(rng, tally))
        row = t.row()
        row["seconds"] = time.perf_counter() - t0
        row["first_error"] = t.first_error
        rows.append(row)
        if progress:
            progress(row)
    return rows


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    print(f"{n} mutated inputs per parser, seed {seed}")
    print(f"{'parser':24s} {'inputs':>9s} {'exceptions':>10s} {'intact lost':>11s} {'bad accepted':>12s} {'seconds':>8s}")
    bad = False

    def show(r):
        nonlocal bad
        print(f"{r['parser']:24s} {r['inputs']:9d} {r['exceptions']:10d} {r['intact_lost']:11d} "
              f"{r['bad_check_accepted']:12d} {r['seconds']:8.1f}", flush=True)
        if r["first_error"]:
            print(r["first_error"])
        bad = bad or r["exceptions"] or r["intact_lost"] or r["bad_check_accepted"]
    run(n, seed, show)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
