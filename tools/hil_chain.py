"""Hardware in the loop across processes (issue 18): ``tgins twin jsd --world`` and ``tgins hil``.

``run_jsd_twin``: the measurement unit's twin on a CAN bus, its sensors from a world process
(``hil.rigs.world_feed.WorldProcess``: ptys for the UART sensors, the ADC conversions on a pipe),
both on one clock origin ``t0`` that it writes to ``DIR/clock.json``.

``run_hil``: the whole chain, every part its own process, joined only by what joins real units --

    world --ptys--> twin jsd --CAN--> [bus bridge with faults] --CAN--> twin jn --pty--> record

CAN is python-can's ``udp_multicast`` inside a private network namespace (``unshare -n``,
loopback with multicast and a 239/8 route: the only python-can bus that crosses processes here,
and the namespace keeps it off real networks).  The JN's VCP is one end of a null-modem cable
(``NullModem``: two ptys whose bytes this process carries across, as ``socat pty pty`` does):
``tgins twin jn`` opens one, ``tgins record`` the other -- and this process stamps each byte's
arrival for the timing figures (output period, latency behind the world).  At the end the
recorded ``.mat`` is scored against the world's truth with the demo's metrics into
``report.json`` -- the files ``tgins demo`` writes, so both compare run for run.
"""
import glob
import json
import os
import shlex
import subprocess
import sys
import time

import numpy as np

from hil.rigs.pty_end import PtyEnd

START_S = 0.5               # [s] of wall time from the twin's start to unit time 0 (its ports open first)
GROUP_JSD = "239.74.163.1"  # the JSD's bus (and the JN's, without a bridge)
GROUP_JN = "239.74.163.2"   # the JN's bus behind a bridge
PORT_JN = 43114             # its UDP port: not the JSD bus's (python-can's 43113), or Linux loops the bridge
NETNS = "ip link set lo up && ip link set lo multicast on && ip route add 239.0.0.0/8 dev lo"
LINGER_S = 1.0              # [s] the cable is carried on after the units stop (the last bytes)


class ChainError(RuntimeError):
    """The chain cannot run or broke: one line for the user."""


def run_jsd_twin(scenario, seed, noise, bus, duration_s, speed, out_dir, unit_kwargs=None, stop=(False,),
                 can_log=None):
    """``tgins twin jsd --world``: returns the twin's counters with the world's line counters."""
    import can
    from hil.rigs.jsd_twin import JsdTwin
    from hil.rigs.world_feed import WorldProcess
    from tools.serial_port import PortError, open_port
    wp = WorldProcess(scenario, seed, noise, duration_s, speed, out_dir)
    ports, logger, twin = {}, None, None
    try:
        try:
            for name, path in wp.paths.items():
                ports[name] = open_port(path, 9600, read_timeout_s=0, write_timeout_s=0)
        except PortError as e:
            raise ChainError(str(e))
        t0 = time.monotonic() + START_S
        twin = JsdTwin(bus, ports, scenario, seed, noise, wp.conn, speed, t0, unit_kwargs)
        if can_log:
            logger = can.Logger(can_log)
            twin.ports.can.listeners.append(logger)
        with open(os.path.join(out_dir, "clock.json"), "w") as f:
            json.dump({"t0_monotonic": t0, "speed": speed, "sensor_ports": wp.paths}, f)
        wp.go(t0)
        print("twin jsd: world %s seed %d, sensors on %s, %g x real time" % (
            scenario.name, seed, " ".join(wp.paths[n] for n in sorted(wp.paths)), speed), flush=True)
        try:
            twin.run(duration_s, lambda: stop[0])
        except KeyboardInterrupt:
            pass
    finally:
        world = wp.finish()
        for p in ports.values():
            p.close()
        if logger is not None:
            logger.stop()
    c = twin.counters()
    c["world"] = world
    with open(os.path.join(out_dir, "twin_jsd.json"), "w") as f:
        json.dump(c, f)
    return c


class NullModem:
    """Two ptys joined: what one side's program writes, the other's reads.  ``a`` for the unit,
    ``b`` for the host; ``tap(data, t)`` sees every unit byte with its arrival (``time.monotonic``)."""

    def __init__(self, tap=None):
        self.a, self.b = PtyEnd(), PtyEnd()
        self.tap = tap

    def pump(self):
        """Carry what is waiting across; returns the bytes carried."""
        n = 0
        data = self.a.read()
        if data:
            if self.tap is not None:
                self.tap(data, time.monotonic())
            self.b.write(data)
            n += len(data)
        data = self.b.read()
        if data:
            self.a.write(data)
            n += len(data)
        return n

    def close(self):
        self.a.close()
        self.b.close()


class OutputTiming:
    """A ``Recorder`` listener: each data message's arrival against its time stamp."""

    def __init__(self):
        self.k = None
        self.rx, self.t_ms = [], []

    def set_layout(self, names):
        self.k = list(names).index("time[ms]") if "time[ms]" in names else None

    def record(self, values, t):
        if self.k is not None:
            self.rx.append(t)
            self.t_ms.append(values[self.k])

    def status(self, text, t):
        pass

    def summary(self, t0, speed, t_from_s=0.0):
        """Output period [ms of unit time] between arrivals, and latency [ms of wall time]: arrival
        minus the wall time at which the world was at the message's time stamp."""
        rx, tm = np.asarray(self.rx), np.asarray(self.t_ms, dtype=float)
        keep = tm / 1000.0 >= t_from_s
        rx, tm = rx[keep], tm[keep]
        if len(rx) < 3:
            return {}
        period = np.diff(rx) * speed * 1000.0
        lat = (rx - (t0 + tm / 1000.0 / speed)) * 1000.0
        stamp = np.diff(tm)

        def stats(x):
            return {"mean": float(np.mean(x)), "p99": float(np.percentile(x, 99)), "max": float(np.max(x)),
                    "min": float(np.min(x))}
        return {"messages": int(len(rx)), "arrival_period_ms": stats(period), "latency_ms": stats(lat),
                "stamp_period_ms": stats(stamp), "stamp_gaps": int(np.sum(stamp > 1.5 * np.median(stamp)))}


def netns_ok():
    """Whether a private network namespace with a multicast loopback can be made here."""
    try:
        return subprocess.run(["unshare", "-n", "sh", "-c", NETNS], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def _cli(*args):
    return [sys.executable, "-m", "tools.cli", *args]


def run_hil(scenario, seed, duration_s, speed, out_dir, sets=(), bus_faults=None, netns=True, unit_config=None,
            progress=None, plot=True):
    """``tgins hil``: the chain above for ``duration_s`` of unit time; returns the report."""
    from tools.recorder import Recorder
    if netns and not netns_ok():
        raise ChainError("cannot make a private network namespace (unshare -n; needs CAP_SYS_ADMIN or a user "
                         "namespace): the CAN bus (udp_multicast) needs one -- or --no-netns where the host's "
                         "loopback routes multicast")
    out_dir = os.path.abspath(out_dir)
    for old in glob.glob(os.path.join(out_dir, "log_*.mat")) + glob.glob(os.path.join(out_dir, "bridge.json")):
        os.remove(old)                       # this run's files are the ones scored
    timing = OutputTiming()
    tap_rec = Recorder()
    tap_rec.listeners.append(timing)
    cable = NullModem(lambda data, t: tap_rec.feed(data, t))
    sets_args = [x for s in sets for x in ("--set", s)]
    jsd_group = GROUP_JSD
    jn_group = GROUP_JN if bus_faults else GROUP_JSD
    jsd = _cli("twin", "jsd", "--world", "--scenario", scenario.name, "--seed", str(seed), *sets_args,
               "--duration", repr(duration_s), "--speed", repr(speed), "--can-interface", "udp_multicast",
               "--can-channel", jsd_group, "--out", out_dir)
    jn = _cli("twin", "jn", "--can-interface", "udp_multicast", "--can-channel", jn_group, "--vcp", cable.a.path,
              *(["--can-option", "port=%d" % PORT_JN] if bus_faults else []),
              "--speed", repr(speed), "--clock-out", os.path.join(out_dir, "jn_clock.json"),
              *(["--unit-config", unit_config] if unit_config else []))
    bridge = [sys.executable, "-m", "hil.rigs.can_bridge", "--from", jsd_group, "--to", jn_group,
              "--to-port", str(PORT_JN), "--counters-out", os.path.join(out_dir, "bridge.json"),
              *bus_faults] if bus_faults else None
    logs = {n: os.path.join(out_dir, n + ".txt") for n in ("jsd", "jn", "bridge", "record")}
    q = lambda c: " ".join(shlex.quote(x) for x in c)          # noqa: E731
    script = ("%s & JN=$!; %ssleep 1; %s > %s 2>&1; RC=$?; sleep %g; %skill -TERM $JN 2>/dev/null; wait $JN; "
              "JNRC=$?; [ $RC -ne 0 ] && exit $RC; exit $JNRC") % (
        q(jn) + " > " + shlex.quote(logs["jn"]) + " 2>&1",
        (q(bridge) + " > " + shlex.quote(logs["bridge"]) + " 2>&1 & BR=$!; ") if bridge else "",
        q(jsd), shlex.quote(logs["jsd"]), LINGER_S, "kill -TERM $BR; " if bridge else "")
    cmd = ["unshare", "-n", "sh", "-c", NETNS + " && " + script] if netns else ["sh", "-c", script]
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
    record_out = open(logs["record"], "w")
    record = subprocess.Popen(_cli("record", "--port", cable.b.path, "--out", out_dir, "--view", "none",
                                   "--tries", "60", "--answer-s", "1"),
                              stdout=record_out, stderr=subprocess.STDOUT, env=env, cwd=root)
    record_out.close()                   # the recorder has its own copy
    # the chain starts once the recorder has the port open (its first GET info comes through): a
    # port opened later would flush what the unit said first, as a real one does
    t_wait = time.monotonic() + 30.0
    while cable.b.received == 0 and time.monotonic() < t_wait and record.poll() is None:
        cable.pump()
        time.sleep(0.005)
    if cable.b.received == 0:
        cable.close()
        record.kill()
        raise ChainError("the recorder did not open its port (%s)" % logs["record"])
    chain = subprocess.Popen(cmd, env=env, cwd=root)
    t_start = time.monotonic()
    next_bar = t_start
    try:
        while chain.poll() is None:
            if not cable.pump():
                time.sleep(0.001)
            if progress is not None and time.monotonic() >= next_bar:
                next_bar += 0.5
                progress(min(duration_s, (time.monotonic() - t_start) * speed))
        t_end = time.monotonic() + LINGER_S
        while time.monotonic() < t_end:
            if not cable.pump():
                time.sleep(0.005)
    except KeyboardInterrupt:
        chain.terminate()
        raise
    finally:
        cable.close()                    # the host's end goes: the recorder ends and writes its log
        try:
            record.wait(60)
        except subprocess.TimeoutExpired:
            record.kill()
        if chain.poll() is None:
            chain.kill()
    tap_rec.close()
    cable_counts = {"carried": cable.b.sent, "lost": cable.b.lost, "from_host": cable.b.received}
    texts = {n: (open(p).read() if os.path.exists(p) else "") for n, p in logs.items()}
    if chain.returncode != 0:
        last = [ln for ln in texts["jsd"].splitlines() + texts["jn"].splitlines() if ln.strip()]
        raise ChainError("the chain failed (exit %d): %s" % (chain.returncode, last[-1] if last else "no word"))
    rep = _report(scenario, seed, duration_s, speed, out_dir, texts, timing, time.monotonic() - t_start, plot,
                  cable_counts)
    return rep


def _report(scenario, seed, duration_s, speed, out_dir, texts, timing, wall_s, plot, cable_counts):
    from estimator import metrics
    from tools import matlog
    logs = sorted(glob.glob(os.path.join(out_dir, "log_*.mat")))
    if not logs:
        raise ChainError("the recorder wrote no log (%s)" % (texts["record"].strip().splitlines() or ["no word"])[-1])
    log, meta = matlog.load_recording(logs[-1])
    truth = metrics.load_truth(os.path.join(out_dir, "truth.mat"))
    with open(os.path.join(out_dir, "clock.json")) as f:
        clock = json.load(f)
    with open(os.path.join(out_dir, "world.json")) as f:
        world = json.load(f)
    with open(os.path.join(out_dir, "jn_clock.json")) as f:
        jn_clock = json.load(f)
    jn_t0 = jn_clock["t0_monotonic"]
    # the JN stamps its output with its uptime: onto the world's time by the two power-ups (one clock)
    shift_ms = int(round((jn_t0 - clock["t0_monotonic"]) * speed * 1000.0))
    if "time[ms]" in log:
        log["time[ms]"] = np.asarray(log["time[ms]"], dtype=np.int64) + shift_ms
    rep = {"scenario": scenario.name, "seed": seed, "duration_s": float(duration_s), "speed": speed,
           "wall_s": wall_s, "processes": ["world", "twin jsd", "twin jn", "record"], "log": os.path.basename(logs[-1]),
           "data_messages": int(len(log.get("time[ms]", []))), "status_messages": [t for _, t in meta["status"]],
           "recorder": meta.get("counters", {}), "world_lines": world.get("lines", {})}
    if rep["data_messages"] and log["time[ms]"][-1] / 1000.0 > metrics.T_FROM:
        e = metrics.nav_errors(log, truth)
        rep.update(metrics.report(log, truth, errors=e))
        rep.update(metrics.aiding_report(log, truth, scenario.windows, errors=e))
        rep.update(metrics.raw_gps(world.get("gps_fix_errors", [])))
        if "gps_raw_h_rmse_m" in rep:
            rep["pos_h_over_gps_raw"] = rep["pos_h_rmse_m"] / rep["gps_raw_h_rmse_m"]
    rep["jn_power_up_after_world_s"] = shift_ms / 1000.0
    with open(os.path.join(out_dir, "twin_jsd.json")) as f:
        rep["jsd"] = json.load(f)
    rep["jn"] = jn_clock.get("counters", {})
    rep["cable"] = cable_counts             # the null-modem's unit -> host bytes: carried, lost (nobody read)
    if os.path.exists(os.path.join(out_dir, "bridge.json")) and texts["bridge"]:
        with open(os.path.join(out_dir, "bridge.json")) as f:
            rep["bridge"] = json.load(f)
    rep["timing"] = timing.summary(jn_t0, speed, t_from_s=1.0)
    for name in ("jsd", "jn", "bridge"):
        lines = [ln for ln in texts[name].splitlines() if "stopped" in ln or "frames" in ln]
        if lines:
            rep[name + "_summary"] = lines[-1]
    with open(os.path.join(out_dir, "report.json"), "w") as f:
        json.dump(rep, f, indent=1)
    if plot and rep["data_messages"]:               # the demo's plots
        from tools import plots
        plots.track(log, truth, os.path.join(out_dir, "track.png"))
        plots.errors(log, truth, os.path.join(out_dir, "errors.png"))
        plots.headings(log, truth, os.path.join(out_dir, "headings.png"))
    return rep
