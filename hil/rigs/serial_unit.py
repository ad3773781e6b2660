"""The simulated unit behind a real serial port: world -> JSD -> CAN -> JN, the JN's port on a pty.

For the PC program's tests and for anyone without the hardware: ``tgins record --port`` on the
pty's other end talks to the JN twin exactly as to a unit on a USB cable (GET info in, the
unit's bytes out).  The whole-system rig (``system.SystemRig``) runs paced to the wall clock,
``speed`` times real time; host bytes read from the pty go to the JN's port, the JN's bytes go
out on it.  While nobody has the port open, what the unit sends is lost, as on a real line.

Faults a real unit and cable show, for the recorder's tests:
* ``deaf_s``: host bytes are thrown away for ``deaf_s`` seconds of wall time from the first the
  unit hears (a unit that answers GET info late: still booting, or the wrong baud rate for a
  while) -- counted from the host's first request, not from the unit's start, so that a host
  slow to start on a loaded machine still meets the same deaf time;
* ``junk_every_s``: a burst of random bytes on the line every so many simulated seconds;
* ``stop_s``: at that simulated time the unit disappears (the port closes mid-stream).

``python -m hil.rigs.serial_unit [--duration S] [--speed X] [--seed N] ...`` prints the pty's
path on its first line (``PORT /dev/pts/N``) and runs until the duration or ``stop_s``.
"""
import argparse
import random
import sys
import time

from hil.rigs.pty_end import PtyEnd

STEP_S = 0.05               # [s] simulated between looks at the port
LINGER_S = 0.5              # [s] of wall time the port stays open after the run's end (not after ``stop_s``)


class SerialUnit:
    def __init__(self, scenario, seed=1, speed=1.0, port_kind="vcp", deaf_s=0.0, junk_every_s=None, stop_s=None,
                 tap=None, unit_config=None, jn_kwargs=None):
        from hil.rigs.system import SystemRig
        self.line = PtyEnd()
        self.port = self.line.path
        kw = {"layout": "extended" if port_kind == "vcp" else "thesis"}
        kw.update(jn_kwargs or {})
        self.rig = SystemRig(scenario, seed, jn_kwargs=kw, jsd_kwargs={"keep_can": False}, unit_config=unit_config)
        self.port_kind = port_kind
        self.out = bytearray()
        self.rig.connect(port_kind, lambda t_ns, data: self.out.extend(data))
        self.speed, self.deaf_s, self.junk_every_s, self.stop_s = speed, deaf_s, junk_every_s, stop_s
        self.tap = open(tap, "wb") if tap else None
        self.rng = random.Random(seed)
        self.sent = self.lost = self.host_bytes = self.ignored = 0
        self.heard_wall_s = None        # [s] wall time of the first host bytes

    def run(self, duration_s):
        t_wall0 = time.monotonic()
        t = 0.0
        next_junk = self.junk_every_s
        end = duration_s if self.stop_s is None else min(duration_s, self.stop_s)
        try:
            while t < end:
                t = min(t + STEP_S, end)
                self._host_bytes(time.monotonic() - t_wall0)
                self.rig.run(t)
                if next_junk is not None and t >= next_junk:
                    self.out += bytes(self.rng.randrange(256) for _ in range(self.rng.randint(20, 300)))
                    next_junk += self.junk_every_s
                self._send()
                lag = t / self.speed - (time.monotonic() - t_wall0)
                if lag > 0:
                    time.sleep(lag)
            if self.stop_s is None or self.stop_s > duration_s:
                time.sleep(LINGER_S)          # a unit switched off at the end: the line drains first
        finally:
            self.close()

    def _host_bytes(self, wall_s):
        data = self.line.read(4096)
        if not data:
            return
        self.host_bytes += len(data)
        if self.heard_wall_s is None:
            self.heard_wall_s = wall_s
        if wall_s - self.heard_wall_s < self.deaf_s:
            self.ignored += len(data)
            return
        self.rig.send(self.port_kind, data)

    def _send(self):
        if not self.out:
            return
        data = bytes(self.out)
        self.out.clear()
        if self.tap:
            self.tap.write(data)
        k = self.line.write(data)           # the line's buffer full (nobody reads): the rest is lost
        self.lost += len(data) - k
        self.sent += k

    def close(self):
        if self.tap:
            self.tap.close()
            self.tap = None
        self.line.close()
        self.rig.close()


def main(argv=None):
    from hil.rigs.system import load_unit_config, DEFAULT_UNIT_CONFIG
    from hil.world import scenarios
    p = argparse.ArgumentParser(prog="python -m hil.rigs.serial_unit", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="drive")
    p.add_argument("--duration", type=float, default=120.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--speed", type=float, default=1.0, help="times real time")
    p.add_argument("--port-kind", default="vcp", choices=["vcp", "uart"], help="vcp: extended layout; uart: thesis")
    p.add_argument("--init-s", type=float, default=None, help="the JN's alignment time [s] (default 60)")
    p.add_argument("--deaf-s", type=float, default=0.0)
    p.add_argument("--junk-every-s", type=float, default=None)
    p.add_argument("--stop-s", type=float, default=None)
    p.add_argument("--tap", default=None, help="also write every byte sent to this file")
    a = p.parse_args(argv)
    sc = scenarios.get(a.scenario)
    jn_kw = {} if a.init_s is None else {"init_s": a.init_s}
    u = SerialUnit(sc, a.seed, a.speed, a.port_kind, a.deaf_s, a.junk_every_s, a.stop_s, a.tap,
                   load_unit_config(DEFAULT_UNIT_CONFIG), jn_kw)
    print("PORT", u.port, flush=True)
    u.run(a.duration)
    print("SENT %d LOST %d HOST %d IGNORED %d" % (u.sent, u.lost, u.host_bytes, u.ignored), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
