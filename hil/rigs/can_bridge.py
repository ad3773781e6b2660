"""A CAN bridge with a real bus's timing faults, as its own process between two python-can buses
(issue 18): frames from one bus onto the other, some lost, late or out of order.

``python -m hil.rigs.can_bridge --from CH_A --to CH_B [--interface udp_multicast] [faults]``:
* ``--drop P``: each frame lost with probability P (a frame corrupted and not retransmitted);
* ``--delay-ms D --delay-p P``: each frame, with probability P, held D ms (a node that loses
  arbitration under load, a gateway's queue) -- the frames behind it overtake it;
* ``--reorder P``: with probability P a frame swaps places with the next one;
* ``--burst-s S --burst-every-s T``: every T seconds nothing passes for S seconds (a connector
  that lets go, a bus-off and recovery), the first ``T`` after the start.
Seeded (``--seed``): a run's faults are the same each time for the same frame order.  Ends on
SIGTERM or Ctrl-C with one line of counters.
"""
import argparse
import heapq
import random
import signal
import sys
import time

FAULT_KEYS = {"drop": "--drop", "delay_ms": "--delay-ms", "delay_p": "--delay-p", "reorder": "--reorder",
              "burst_s": "--burst-s", "burst_every_s": "--burst-every-s", "seed": "--seed"}


def fault_args(spec):
    """``"drop=0.01,delay_ms=3"`` -> the bridge's arguments; a ValueError names what is wrong."""
    args = []
    for item in spec.split(","):
        if not item.strip():
            continue
        key, _, value = item.partition("=")
        key = key.strip()
        if key not in FAULT_KEYS:
            raise ValueError("unknown fault %r (one of %s)" % (key, ", ".join(FAULT_KEYS)))
        try:
            v = float(value)
        except ValueError:
            raise ValueError("%s needs a number, got %r" % (key, value))
        if v < 0 or (key in ("drop", "delay_p", "reorder") and v > 1):
            raise ValueError("%s=%s is out of range" % (key, value))
        args += [FAULT_KEYS[key], value.strip()]
    return args


class Bridge:
    def __init__(self, rx, tx, drop=0.0, delay_ms=0.0, delay_p=0.0, reorder=0.0, burst_s=0.0, burst_every_s=0.0,
                 seed=1):
        self.rx, self.tx = rx, tx
        self.drop, self.delay_s, self.delay_p, self.reorder = drop, delay_ms / 1000.0, delay_p, reorder
        self.burst_s, self.burst_every_s = burst_s, burst_every_s
        self.rng = random.Random(seed)
        self.held = []              # (due [monotonic s], seq, message)
        self.swap = None            # a frame waiting to go out after the next one
        self.seq = 0
        self.n = {"in": 0, "out": 0, "dropped": 0, "delayed": 0, "reordered": 0, "burst_lost": 0}
        self.t0 = None

    def _in_burst(self, now):
        if not (self.burst_s and self.burst_every_s):
            return False
        k = (now - self.t0) / self.burst_every_s
        return k >= 1.0 and (k - int(k)) * self.burst_every_s < self.burst_s

    def _send(self, msg):
        self.tx.send(msg)
        self.n["out"] += 1

    def step(self, timeout_s=0.0005):
        msg = self.rx.recv(timeout_s)
        now = time.monotonic()
        if self.t0 is None:
            self.t0 = now
        while self.held and self.held[0][0] <= now:
            self._send(heapq.heappop(self.held)[2])
        if msg is None:
            if self.swap is not None and now - self.swap[0] > 0.005:     # nothing came after it: it goes
                self._send(self.swap[1])
                self.swap = None
            return
        self.n["in"] += 1
        r = self.rng.random()
        if self._in_burst(now):
            self.n["burst_lost"] += 1
        elif r < self.drop:
            self.n["dropped"] += 1
        elif r < self.drop + self.delay_p:
            self.seq += 1
            heapq.heappush(self.held, (now + self.delay_s, self.seq, msg))
            self.n["delayed"] += 1
        elif self.swap is None and r < self.drop + self.delay_p + self.reorder:
            self.swap = (now, msg)
            self.n["reordered"] += 1
        else:
            self._send(msg)
            if self.swap is not None:
                self._send(self.swap[1])
                self.swap = None

    def summary(self):
        return "bridge stopped: %(in)d frames in, %(out)d out, %(dropped)d dropped, %(delayed)d delayed, " \
               "%(reordered)d reordered, %(burst_lost)d lost in bursts" % self.n


def main(argv=None):
    import can
    ap = argparse.ArgumentParser(prog="python -m hil.rigs.can_bridge", description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="src", required=True, metavar="CH")
    ap.add_argument("--to", dest="dst", required=True, metavar="CH")
    ap.add_argument("--interface", default="udp_multicast")
    ap.add_argument("--from-port", type=int, default=None, help="udp_multicast: the first bus's UDP port")
    ap.add_argument("--to-port", type=int, default=None,
                    help="udp_multicast: the second bus's (another port than the first: Linux hands a socket "
                         "every group's datagrams on its port, so one port would loop the bridge's own output back)")
    ap.add_argument("--counters-out", default=None, metavar="FILE", help="the counters as JSON at the end")
    for key, flag in FAULT_KEYS.items():
        ap.add_argument(flag, dest=key, type=int if key == "seed" else float, default=1 if key == "seed" else 0.0)
    a = ap.parse_args(argv)
    try:
        rx = can.Bus(interface=a.interface, channel=a.src, **({"port": a.from_port} if a.from_port else {}))
        tx = can.Bus(interface=a.interface, channel=a.dst, **({"port": a.to_port} if a.to_port else {}))
    except Exception as e:          # python-can raises many kinds for a missing interface or channel
        print("can_bridge: error: cannot open %s %s/%s: %s" % (a.interface, a.src, a.dst, e), file=sys.stderr)
        return 2
    stop = [False]
    signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__(0, True))
    b = Bridge(rx, tx, a.drop, a.delay_ms, a.delay_p, a.reorder, a.burst_s, a.burst_every_s, a.seed)
    print("bridge: %s -> %s" % (a.src, a.dst), flush=True)
    try:
        while not stop[0]:
            b.step()
    except KeyboardInterrupt:
        pass
    finally:
        rx.shutdown()
        tx.shutdown()
    print(b.summary(), flush=True)
    if a.counters_out:
        import json
        with open(a.counters_out, "w") as f:
            json.dump(b.n, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
