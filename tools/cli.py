"""``tgins``: the TG-INS command line (DESIGN.md 4).

Every command turns bad input -- a bad argument, a bad ``--set`` value, an
unwritable directory -- into one line on stderr and exit status 2, before
anything runs.  A failure while running is one line and exit status 1, with the
whole traceback (of every process of the run) in ``tgins-error.log`` in the
output directory (or the current one), never on the screen.
"""
import argparse
import json
import os
import sys
import tempfile
import traceback

from tools import compiled


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (``tgins: error: ...``), not the usage block."""

    def error(self, message):
        raise CliError(f"{self.prog.split()[-1]}: {message}" if self.prog != "tgins" else message)


MIN_DURATION_S = 0.1          # [s]: the world's first truth sample is at 10 ms, its first chunk shorter than 2 s


def _key_values(items, flag):
    """``KEY=VALUE`` arguments as (item, key, value): the value JSON where it parses, else the text."""
    out = []
    for item in items or []:
        key, sep, raw = item.partition("=")
        if not sep:
            raise CliError(f"{flag} needs KEY=VALUE, got {item!r}")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        out.append((item, key.strip(), value))
    return out


def _parse_set(items, scenario):
    """Apply --set overrides to ``scenario``; returns them as a dict."""
    sets = {}
    for item, key, value in _key_values(items, "--set"):
        try:
            scenario.override(key, value)
        except (KeyError, ValueError) as e:
            raise CliError(f"--set {item}: {e.args[0]}")
        sets[key] = value
    return sets


def _params(paths):
    """The JSD firmware's parameters from --params files (``twin_params``), or None."""
    if not paths:
        return None
    from tools import twin_params
    try:
        return twin_params.load_all(paths)
    except ValueError as e:
        raise CliError(str(e))


def _out_dir(path):
    try:
        os.makedirs(path, exist_ok=True)
        probe = os.path.join(path, ".tgins-write-test")
        with open(probe, "w"):
            pass
        os.remove(probe)
    except OSError as e:
        raise CliError(f"cannot write to output directory {path!r}: {e.strerror or e}")
    return path


def _scenario_args(a):
    """The scenario, its --set overrides and a checked duration from --scenario/--duration/--seed."""
    from hil.world import scenarios
    try:
        sc = scenarios.get(a.scenario)
    except KeyError as e:
        raise CliError(str(e).strip("'\""))
    _parse_set(a.set, sc)
    duration = sc.default_duration_s if a.duration is None else a.duration
    if not (MIN_DURATION_S <= duration <= 7 * 86400):
        raise CliError(f"bad --duration {a.duration!r}: need {MIN_DURATION_S} <= S <= 604800 seconds")
    if a.seed < 0:
        raise CliError("--seed must be >= 0")
    return sc, duration


def cmd_simulate(a):
    sc, duration = _scenario_args(a)           # bad input is told before the heavy imports
    from tools import simulate
    runtime = None if a.mcu_runtime == "none" else a.mcu_runtime
    if a.sensors is not None:
        if not 0.01 <= a.sensors <= 1000.0:
            raise CliError("--sensors must be within 0.01..1000 Hz (the gyros send 1000 frames a second)")
        if runtime or a.can_log or a.params or a.can_interface:
            raise CliError("--sensors reads the sensors without the MCUs: not with --mcu-runtime, --can-log, --params "
                           "or --can-interface")
        out = _out_dir(a.out)
        summary = simulate.run_sensors(sc, duration, a.seed, out, a.sensors, noise=not a.no_noise, progress=not a.quiet)
        simulate.print_sensors_summary(summary, sys.stdout)
        print(f"wrote {out}/sensors.npz, {out}/summary.json (tgins allan {out}/sensors.npz analyses it)")
        return 0
    if a.can_log and runtime is None:
        runtime = "cpython"                     # CAN output needs the measurement unit
    if a.can_log:
        suffix = os.path.splitext(a.can_log)[1].lower()
        from can.io.logger import MESSAGE_WRITERS
        if suffix not in MESSAGE_WRITERS:
            raise CliError(f"--can-log: unknown log format {suffix!r} (python-can writes "
                           f"{', '.join(sorted(MESSAGE_WRITERS))})")
        _out_dir(os.path.dirname(os.path.abspath(a.can_log)))
    unit_kwargs = _params(a.params)
    if a.params:
        runtime = runtime or "cpython"
    _m4_ready(runtime)
    bus = None
    if a.can_interface:
        import can
        try:
            bus = can.Bus(interface=a.can_interface, channel=a.can_channel)
        except Exception as e:      # python-can raises many kinds for a missing interface or channel
            raise CliError(f"cannot open CAN interface {a.can_interface!r} channel {a.can_channel!r}: {e}")
        runtime = runtime or "cpython"
    out = _out_dir(a.out)
    try:
        summary = simulate.run(sc, duration, a.seed, out, noise=not a.no_noise, progress=not a.quiet,
                               mcu_runtime=runtime, can_log=a.can_log, can_bus=bus, unit_kwargs=unit_kwargs)
    finally:
        if bus is not None:
            bus.shutdown()
    simulate.print_summary(summary, sys.stdout)
    print(f"wrote {out}/truth.mat, {out}/streams/, {out}/summary.json")
    return 0


# the scenarios on the ideal world's vehicle (antenna at the IMU) default to its configuration
IDEAL_VEHICLE_SCENARIOS = ("ideal", "outage", "faults")


def _unit_config(path, scenario=None):
    """The navigation unit's configuration file (default: the shipped config/unit.json, or
    config/unit_ideal.json for a scenario on the ideal world's vehicle)."""
    from hil.rigs.system import DEFAULT_UNIT_CONFIG, IDEAL_UNIT_CONFIG, load_unit_config
    path = path or (IDEAL_UNIT_CONFIG if scenario in IDEAL_VEHICLE_SCENARIOS else DEFAULT_UNIT_CONFIG)
    try:
        return load_unit_config(path)
    except OSError as e:
        raise CliError(f"--unit-config: cannot read {path!r}: {e.strerror or e}")
    except ValueError as e:                     # bad JSON (json.JSONDecodeError is one) or a bad key
        raise CliError(f"--unit-config {path}: {str(e).splitlines()[0]}")


def _publisher(a):
    """The MAVLink publisher ``--mavlink URL`` asks for (None without), its rates from ``--mavlink-rate``."""
    if not a.mavlink:
        if a.mavlink_rate:
            raise CliError("--mavlink-rate needs --mavlink URL")
        return None
    from mavlink_out.publisher import MavlinkError, Publisher, parse_rates
    try:
        return Publisher(a.mavlink, parse_rates(a.mavlink_rate))
    except (MavlinkError, ValueError) as e:
        raise CliError(str(e))


def _close(*things):
    """The terminal's keys, the web server, the MAVLink link: whichever a command opened."""
    for t in things:
        if t is not None:
            t.close()


def _mavlink_summary(pub):
    if pub is not None:
        print(f"MAVLink to {pub.url}: " + ", ".join(f"{k} {v}" for k, v in sorted(pub.sent.items()))
              + f"; inbound {sum(pub.inbound.values())} packets ({', '.join(sorted(pub.inbound)) or 'none'}), "
              f"{pub.inbound_bad} malformed dropped")


def _m4_ready(runtime):
    """For ``--mcu-runtime m4-float32``: the QEMU board's firmware (built now if need be) before the
    run, so that a missing package is told in one line before minutes of simulation."""
    if runtime != "m4-float32":
        return
    from hil.replay import qemu
    try:
        for unit in ("jsd", "jn"):
            qemu.firmware(board=qemu.board_for(unit))
        qemu.romfs()
    except (qemu.M4Unavailable, ImportError) as e:
        raise CliError(str(e) if not isinstance(e, ImportError) else f"--mcu-runtime m4-float32 needs {e.name} "
                       f"(pip install mpremote mpy-cross)")


def cmd_demo(a):
    sc, duration = _scenario_args(a)           # bad input is told before the heavy imports
    cfg = _unit_config(a.unit_config, a.scenario)
    _m4_ready(a.mcu_runtime)
    out = _out_dir(a.out)
    pub = _publisher(a)
    from tools import demo
    try:
        rep = demo.run(sc, duration, a.seed, out, progress=not a.quiet, mode=a.mode,
                       mcu_runtime=a.mcu_runtime, plot=not a.no_plots, processes=a.processes, unit_config=cfg,
                       publisher=pub)
    finally:
        if pub is not None:
            pub.close()
    demo.print_summary(rep, sys.stdout)
    _mavlink_summary(pub)
    print(f"wrote {out}/capture.bin, {out}/{rep['log']}, {out}/truth.mat, {out}/report.json"
          + ("" if a.no_plots else ", track.png, errors.png, headings.png"))
    return 0


def _input_file(path, what):
    if path is not None and not os.path.isfile(path):
        raise CliError(f"{what}: no such file {path!r}")
    return path


def cmd_bench(a):
    for path, what in ((a.can_log, "--can-log"), (a.log, "--log"), (a.truth, "--truth"), (a.imu, "--imu"),
                       (a.gnss, "--gnss")):
        _input_file(path, what)
    if (a.imu is None) != (a.gnss is None):
        raise CliError("--imu and --gnss go together")
    if a.imu is None and a.can_log is None and a.log is None:
        raise CliError("give --can-log CAN.log, --log LOG.mat (its can.log beside it) or --imu IMU.txt --gnss GNSS.txt")
    cfg = _unit_config(a.unit_config)
    out = _out_dir(a.out)
    from tools import bench
    from hil.rigs.can_replay import CanLogError
    try:
        if a.imu is not None:
            from tools import imports
            rep = imports.bench(a, cfg, out)
        else:
            rep = bench.run(out, cfg, can_log=a.can_log, log_path=a.log, truth_path=a.truth, isam2=a.isam2,
                            plot=not a.no_plots)
    except (bench.BenchError, CanLogError) as e:
        raise CliError(str(e))
    bench.print_summary(rep, sys.stdout)
    print(f"wrote {out}/bench.json, {out}/capture.bin" + ("" if a.no_plots else ", bench_errors.png, bench_ratio.png"))
    return 0


def cmd_unit_config(a):
    from tools import unit_config
    from hil.rigs.system import DEFAULT_UNIT_CONFIG
    if not (-90.0 <= a.lat <= 90.0 and -180.0 <= a.lon <= 360.0 and -500.0 <= a.alt <= 10000.0):
        raise CliError("--lat/--lon/--alt out of range (-90..90 deg, -180..360 deg, -500..10000 m)")
    try:
        date = unit_config.parse_date(a.date)
    except ValueError:
        raise CliError(f"--date {a.date!r}: need YYYY-MM-DD")
    _out_dir(os.path.dirname(os.path.abspath(a.out)))
    base = a.base or DEFAULT_UNIT_CONFIG
    _unit_config(base)
    try:
        d = unit_config.write(base, a.out, a.lat, a.lon, a.alt, date, a.mag_cal)
    except ValueError as e:
        raise CliError(str(e))
    cal = "; the magnetometer's iron calibration of " + a.mag_cal if a.mag_cal else ""
    print(f"declination {d['site']['declination_deg']:.4f} deg ({d['sources']['site.declination_deg']}){cal}; wrote {a.out}")
    return 0


def cmd_compile(a):
    if a.jobs is not None and a.jobs < 1:
        raise CliError("--jobs must be >= 1")
    if a.status:
        for name, path in compiled.status():
            print(f"{name:28s} {'compiled: ' + path if path else 'pure Python (source changed or not compiled)'}")
        return 0
    todo = [n for n, p in compiled.status() if p is None]
    if todo:
        print(f"compiling {len(todo)} modules with Cython into {compiled.cache_dir()} (about a minute on 2 cores) ...",
              flush=True)
        try:
            compiled.build(jobs=a.jobs)
        except compiled.CompileError as e:
            raise CliError(str(e))
    n = len(compiled.HOT_MODULES)
    print(f"{n - len(todo)} of {n} hot modules were compiled already, {len(todo)} compiled now; "
          f"'tgins demo' and 'tgins simulate' load them (--pure-python: not)")
    return 0


def cmd_ports(a):
    from tools.serial_port import list_ports
    ports = list_ports()
    if not ports:
        print("no serial ports found (a unit on USB shows as /dev/ttyACM* or /dev/ttyUSB*; "
              "'tgins record --port' also takes a pty or a pyserial URL)")
    for dev, desc, hwid in ports:
        print(f"{dev:24s} {desc:36s} {hwid}")
    return 0


def _web_args(a):
    if not (0 <= a.web_port <= 65535):
        raise CliError(f"--web-port {a.web_port}: need 0..65535")


def _views(a, state):
    from tools.live import make_views
    try:
        views, web = make_views(state, a.view, a.web, a.web_host, a.web_port)
    except OSError as e:
        raise CliError(f"--web: cannot serve on {a.web_host}:{a.web_port}: {e.strerror or e}")
    if web is not None:
        print(f"live view in the browser: {web.url}", flush=True)
    return views, web


def cmd_record(a):
    if a.baud <= 0 or a.tries < 1 or a.answer_s <= 0 or (a.duration is not None and a.duration <= 0):
        raise CliError("--baud, --tries, --answer-s and --duration must be positive")
    _web_args(a)
    out = _out_dir(a.out)
    from tools import record
    from tools.live.state import LiveState
    from tools.serial_port import PortError
    try:
        port = record.open_port(a.port, a.baud)
    except PortError as e:
        raise CliError(str(e))
    state = LiveState(a.port, "record")
    pub = _publisher(a)
    views, web = _views(a, state)
    from tools.live.terminal import Keys
    keys = Keys() if a.view in ("auto", "terminal") else None
    s = record.Session(a.port, out, a.baud, a.tries, a.answer_s, a.duration, views, state, port=port,
                       listeners=[pub] if pub else [], keys=keys)
    try:
        s.run()
    except record.NoAnswer as e:
        print(f"tgins: error: {e}; the bytes received are in {s.capture_path}", file=sys.stderr)
        return 1
    finally:
        _close(keys, web, pub)
    _mavlink_summary(pub)
    c = s.rec.counters()
    print(f"recording ended: {s.ended}")
    print(f"{c['data_messages']} data messages, {c['text_messages']} text messages, {c['bad_frames']} bad frames, "
          f"{c['crc_errors']} CRC errors, {c['skipped']} skipped, {c['bytes']} bytes")
    print(f"wrote {s.capture_path}, {s.log_path}")
    return 0


def cmd_parse(a):
    _input_file(a.capture, "CAPTURE")
    _out_dir(os.path.dirname(os.path.abspath(a.output)))
    from tools import capture_parser, matlog
    try:
        rec = capture_parser.parse_file(a.capture)
    except OSError as e:
        raise CliError(f"cannot read {a.capture!r}: {e.strerror or e}")
    if rec.decoder.text == 0 and rec.decoder.data == 0:
        raise CliError(f"{a.capture}: no TG-INS serial message in it ({rec.bytes_fed} bytes): not a capture")
    matlog.save_recording(a.output, rec)
    c = rec.counters()
    print(f"{c['data_messages']} data messages, {c['text_messages']} text messages, {c['bad_frames']} bad frames, "
          f"{c['crc_errors']} CRC errors, {c['skipped']} skipped (before any info message), {c['bytes']} bytes")
    if rec.layout is None:
        print("no info message in the capture: its data messages cannot be decoded (a host decodes by the info message)")
    print(f"wrote {a.output}")
    return 0


def cmd_replay(a):
    _input_file(a.log, "LOG.mat")
    try:
        speed = float("inf") if a.speed == "max" else float(a.speed)
    except ValueError:
        speed = -1.0
    if not speed > 0 or a.start < 0:
        raise CliError("--speed must be > 0 (or max) and --start >= 0")
    _web_args(a)
    from tools import matlog, replay
    from tools.live.state import LiveState
    from tools.live.terminal import Keys
    state = LiveState(a.log, "replay")
    try:
        player = replay.Player(a.log, speed, a.start, state=state)
    except matlog.LogError as e:
        raise CliError(str(e))
    pub = _publisher(a)
    if pub is not None:
        pub.set_layout(player.names)
        player.listeners.append(pub)
    views, web = _views(a, state)
    player.views = views
    keys = Keys() if a.view in ("auto", "terminal") else None
    player.keys = keys
    try:
        n = player.run()
    finally:
        _close(keys, web, pub)
    _mavlink_summary(pub)
    print(f"replayed {a.log}: up to record {n} of {len(player.t)}, unit time {player.state.t_unit:.2f} s")
    return 0


def cmd_allan(a):
    if a.rate is not None and not a.rate > 0:
        raise CliError("--rate must be > 0 Hz")
    if (a.min_tau is not None and a.min_tau < 0) or (a.skip is not None and a.skip < 0):
        raise CliError("--min-tau and --skip must be >= 0 s")
    _input_file(a.data, "DATA")
    out = _out_dir(a.out)
    from tools import allan_report
    try:
        res = allan_report.run(a.data, out, a.rate, a.column, a.min_tau, plot=not a.no_plots, skip_s=a.skip)
    except allan_report.AllanInputError as e:
        raise CliError(str(e))
    allan_report.print_summary(res, sys.stdout)
    print(f"wrote {out}/allan.json" + ("" if a.no_plots else f", {out}/allan.png"))
    return 0


def cmd_calibrate(a):
    from tools import calibrate
    try:
        if a.what == "export":
            _input_file(a.data, "CAN_LOG")
            out = _out_dir(a.out or "out/calibration")
            if not (a.threshold > 0 and a.min_static > 0 and a.trim >= 0):
                raise CliError("--threshold and --min-static must be > 0, --trim >= 0")
            sem_acc = None
            if a.params:
                from tools import twin_params
                try:
                    sem_acc = twin_params.load_all(a.params).get("sem_acc")
                except ValueError as e:
                    raise CliError(str(e))
            n, paths = calibrate.export(a.data, out, a.threshold, a.min_static, a.trim, sem_acc)
            print(f"{n} static positions; wrote {', '.join(paths)}")
            return 0
        if a.output is None:
            raise CliError(f"calibrate {a.what}: -o PARAMS.json is required")
        if a.what == "temperature":
            _input_file(a.data, "DATA")
            _out_dir(os.path.dirname(os.path.abspath(a.output)))
            r = calibrate.fit_temperature(a.data)
            calibrate.write(r, a.output)
            calibrate.print_temperature_report(r, sys.stdout)
            print(f"wrote {a.output} (tgins simulate --params {a.output} loads its temperature model into the JSD)")
            return 0
        if a.lat is not None and not -90.0 <= a.lat <= 90.0:
            raise CliError("--lat must be within -90..90 deg")
        if a.what == "mag":
            return _calibrate_mag(a, calibrate)
        _input_file(a.data, "DATA")
        _out_dir(os.path.dirname(os.path.abspath(a.output)))
        r = calibrate.fit(a.what, a.data, a.lat, a.alt)
    except calibrate.CalibrationError as e:
        raise CliError(str(e))
    calibrate.write(r, a.output)
    calibrate.print_report(r, sys.stdout)
    print(f"wrote {a.output} (tgins simulate --params {a.output} loads it into the JSD twin)")
    return 0


def _calibrate_mag(a, calibrate):
    if a.lon is not None and not -180.0 <= a.lon <= 360.0:
        raise CliError("--lon must be within -180..360 deg")
    if a.field_nT is not None and not 1000.0 <= a.field_nT <= 100000.0:
        raise CliError("--field-nT must be within 1000..100000 nT (the Earth's field is 22 000-67 000 nT)")
    date = None
    if a.date is not None:
        from tools import unit_config
        try:
            date = unit_config.parse_date(a.date)
        except ValueError:
            raise CliError(f"--date {a.date!r}: need YYYY-MM-DD")
    _input_file(a.data, "DATA")
    _out_dir(os.path.dirname(os.path.abspath(a.output)))
    try:
        r = calibrate.fit_mag(a.data, a.lat, a.lon, a.alt, date, a.field_nT)
    except ValueError as e:              # CalibrationError, and WMM's "no model for that date"
        raise CliError(str(e))
    calibrate.write(r, a.output)
    calibrate.print_mag_report(r, sys.stdout)
    print(f"wrote {a.output} (tgins unit-config --mag-cal {a.output} puts it into a unit configuration)")
    return 0


def _can_bus(a):
    """The python-can bus of --can-interface/--can-channel/--can-bitrate, or one line."""
    import can
    kw = {"bitrate": a.can_bitrate} if a.can_bitrate else {}
    for item, key, value in _key_values(a.can_option, "--can-option"):
        if not key:
            raise CliError(f"--can-option needs KEY=VALUE, got {item!r}")
        kw[key] = value
    try:
        return can.Bus(interface=a.can_interface, channel=a.can_channel, **kw)
    except Exception as e:          # python-can raises many kinds for a missing interface or channel
        raise CliError(f"cannot open CAN interface {a.can_interface!r} channel {a.can_channel!r}: {e}")


def cmd_twin(a):
    """``tgins twin jn|jsd``: a unit on real ports in wall-clock time (issue 18)."""
    if a.speed <= 0 or (a.duration is not None and a.duration <= 0) or a.baud <= 0:
        raise CliError("--speed, --duration and --baud must be positive")
    if a.unit == "jsd":
        return _twin_jsd(a)
    if not a.vcp:
        raise CliError("twin jn needs --vcp PORT (the unit's USB VCP)")
    cfg = _unit_config(a.unit_config)
    pub = _publisher(a)
    from tools.serial_port import PortError, open_port
    try:
        bus = _can_bus(a)
    except CliError:
        _close(pub)
        raise
    ports = []
    try:
        for url in [a.vcp] + ([a.uart] if a.uart else []):
            ports.append(open_port(url, a.baud, read_timeout_s=0, write_timeout_s=0))
    except PortError as e:
        _close(pub, *ports)
        bus.shutdown()
        raise CliError(str(e))
    from hil.rigs.jn_twin import JnTwin
    taps, rec = [], None
    if pub is not None:
        from tools.recorder import Recorder
        rec = Recorder()
        rec.listeners.append(pub)
        taps.append(lambda data: rec.feed(data, twin.clock.seconds()))
    twin = JnTwin(bus, ports[0], ports[1] if len(ports) > 1 else None, cfg, a.speed,
                  {"layout": a.layout, "mode": a.mode}, taps)
    if a.clock_out:                          # the unit's power-up on the host's monotonic clock (tgins hil)
        with open(a.clock_out, "w") as f:
            json.dump({"t0_monotonic": twin.clock.t0, "speed": a.speed}, f)
    stop = _stop_flag()
    last = [0.0]

    def tick():
        t = twin.clock.seconds()
        if pub is not None and t - last[0] >= 0.02:
            last[0] = t
            pub.tick(t, rec.counters())
        return stop[0]
    print(f"twin jn: CAN {a.can_interface}:{a.can_channel}, VCP {a.vcp}" + (f", UART {a.uart}" if a.uart else "")
          + f", {a.speed:g}x real time" + (f", MAVLink to {pub.url}" if pub else ""), flush=True)
    try:
        twin.run(a.duration, tick)
    except KeyboardInterrupt:
        pass
    finally:
        twin.drain()
        bus.shutdown()
        _close(pub, *ports)
    c = twin.counters()
    if a.clock_out:                          # and at the end what it took and sent
        with open(a.clock_out, "w") as f:
            json.dump({"t0_monotonic": twin.clock.t0, "speed": a.speed, "counters": c}, f)
    _mavlink_summary(pub)
    print(f"twin jn stopped at {twin.clock.seconds():.1f} s: {c['can_frames']} CAN frames in, {c['vcp_bytes']} VCP bytes "
          f"out, {c['host_bytes']} host bytes in, {c['gps_updates']} GPS updates")
    return 0


def _twin_jsd(a):
    """``tgins twin jsd --world``: the measurement unit on a CAN bus, its sensors the world's (ptys)."""
    if not a.world:
        raise CliError("twin jsd needs --world: its ADCs sit on SPI, which a host has not -- the world process "
                       "drives them and its sensors' serial lines")
    sc, duration = _scenario_args(a)
    out = _out_dir(a.out)
    unit_kwargs = _params(a.params)
    from tools import hil_chain
    bus = _can_bus(a)
    try:
        c = hil_chain.run_jsd_twin(sc, a.seed, not a.no_noise, bus, duration, a.speed, out, unit_kwargs,
                                   stop=_stop_flag(), can_log=a.can_log)
    except hil_chain.ChainError as e:
        raise CliError(str(e))
    finally:
        bus.shutdown()
    print(f"twin jsd stopped: {c['can_frames']} CAN frames out ({c['can_errors']} errors), {c['cycles']} cycles, "
          f"gyro frames {'/'.join(map(str, c['gyro_good']))}, {c['sensor_bytes']} sensor bytes; wrote {out}/truth.mat")
    return 0


def cmd_hil(a):
    """``tgins hil``: world -> twin jsd -> CAN -> twin jn -> pty -> record, each its own process."""
    sc, duration = _scenario_args(a)
    if a.speed <= 0:
        raise CliError("--speed must be positive")
    out = _out_dir(a.out)
    faults = None
    if a.bus_faults:
        from hil.rigs import can_bridge
        try:
            faults = can_bridge.fault_args(a.bus_faults)
        except ValueError as e:
            raise CliError(f"--bus-faults: {e}")
    cfg = a.unit_config
    if cfg is not None:
        _unit_config(cfg)                       # told now if it is bad
    from tools import hil_chain
    from tools.progress import Progress
    bar = Progress(duration, "hil " + sc.name)
    bar.enabled = not a.quiet
    try:
        rep = hil_chain.run_hil(sc, a.seed, duration, a.speed, out, a.set or (), faults, not a.no_netns, cfg,
                                progress=bar.update, plot=not a.no_plots)
    except hil_chain.ChainError as e:
        raise CliError(str(e)) from None
    finally:
        bar.close()
    from tools.demo import print_summary_hil
    print_summary_hil(rep, sys.stdout)
    print(f"wrote {out}/report.json, {rep['log']}, truth.mat, capture.bin" + ("" if a.no_plots else ", plots"))
    return 0


def cmd_board(a):
    """``tgins board deploy``: a unit's firmware onto a MicroPython board (issue 17)."""
    if a.board_command not in ("deploy", "qemu"):
        raise CliError("tgins board: an action is needed: deploy or qemu")
    if a.unit_config and a.unit != "jn":
        raise CliError("--unit-config is the JN's: use it with --unit jn")
    if a.unit_config:
        _unit_config(a.unit_config)             # a bad file is told now, in one line
    from tools import board
    try:
        if a.board_command == "deploy":
            board.deploy(a.unit, a.port, a.mpy, a.dry_run, a.unit_config)
        else:
            if not 0.1 <= a.seconds <= 600:
                raise CliError("--seconds must be 0.1 ... 600")
            from hil.replay.qemu import M4Error, M4Unavailable
            try:
                r = board.qemu_check(a.unit, a.seconds, unit_config=a.unit_config)
            except (M4Error, M4Unavailable) as e:
                raise CliError(str(e)) from None
            board.print_check(a.unit, r, sys.stdout)
    except board.BoardError as e:
        raise CliError(str(e)) from None
    return 0


def cmd_montecarlo(a):
    """``tgins montecarlo``: many seeds and scenarios as Dask tasks, the statistics over them (issue 19)."""
    if a.runs < 1 or a.workers < 1 or a.seed_start < 0:
        raise CliError("--runs and --workers must be >= 1, --seed-start >= 0")
    if a.duration is not None and not (90.0 < a.duration <= 7 * 86400):
        raise CliError("--duration must be > 90 s (the filter is scored from 90 s) and at most a week")
    sets = {}
    if a.set:
        from hil.world import scenarios
        for name in a.scenario or ["drive"]:
            try:
                probe = scenarios.get(name)
            except KeyError as e:
                raise CliError(str(e).strip("'\""))
            sets = _parse_set(a.set, probe)      # told now if a key or value is bad
    out = _out_dir(a.out)
    from tools import montecarlo
    try:
        ran, summ = montecarlo.campaign(out, a.runs, a.scenario or ["drive"], a.duration, a.smoother, a.grade, sets,
                                        a.scheduler, a.workers, a.resume, a.seed_start, progress=not a.quiet)
    except montecarlo.CampaignError as e:
        raise CliError(str(e)) from None
    montecarlo.print_summary(summ, ran, sys.stdout)
    print(f"wrote {out}/runs.csv, {out}/summary.json, plots")
    return 0


def _stop_flag():
    """[False] that SIGTERM sets (Ctrl-C raises KeyboardInterrupt as usual)."""
    import signal
    flag = [False]
    try:
        signal.signal(signal.SIGTERM, lambda *_: flag.__setitem__(0, True))
    except ValueError:              # not the main thread (a test calling main in a thread)
        pass
    return flag


_PURE_HELP = "run the pure-Python modules even where 'tgins compile' has compiled them"


def build_parser():
    from hil.world import scenarios
    p = Parser(prog="tgins", description="TG-INS: tactical-grade INS twin, world and tools")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    s = sub.add_parser("simulate", help="the world alone: truth + raw device byte streams")
    s.add_argument("--scenario", default="drive", help="one of: " + ", ".join(scenarios.SCENARIOS))
    s.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--no-noise", action="store_true", help="random errors off; SEM, temperature drift, quantisation stay")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario parameter (JSON value)")
    s.add_argument("--can-log", default=None, metavar="FILE",
                   help="run the JSD twin and log its CAN output; format by suffix (.asc, .blf, .log, .csv)")
    s.add_argument("--can-interface", default=None, metavar="NAME",
                   help="also send the JSD's CAN frames on this python-can interface (virtual, socketcan, ...)")
    s.add_argument("--can-channel", default="tgins", metavar="CH", help="channel for --can-interface")
    s.add_argument("--params", action="append", metavar="PARAMS.json",
                   help="firmware parameters (SEM, temperature polynomials, FIR) replacing the thesis defaults")
    s.add_argument("--mcu-runtime", default="none", choices=["none", "cpython", "micropython", "m4-float32"],
                   help="run the JSD firmware twin on the world (micropython: also replayed in a real MicroPython; "
                        "m4-float32: in the float32 Cortex-M4F MicroPython in QEMU, with its budgets)")
    s.add_argument("--sensors", type=float, default=None, metavar="HZ",
                   help="only the inertial sensors, decoded at their outputs and averaged to HZ, into sensors.npz "
                        "(no byte streams, no MCU, no truth.mat: long static records for tgins allan)")
    s.add_argument("--out", required=True, help="output directory")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--pure-python", action="store_true", help=_PURE_HELP)
    s.set_defaults(func=cmd_simulate)
    d = sub.add_parser("demo", help="the whole system: world -> JSD -> CAN -> JN -> serial -> host, with a report")
    d.add_argument("--scenario", default="drive", help="one of: " + ", ".join(scenarios.SCENARIOS))
    d.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    d.add_argument("--seed", type=int, default=1)
    d.add_argument("--out", default="out/demo", help="output directory (default out/demo)")
    d.add_argument("--mode", default="ekf", choices=["ekf", "cf"], help="navigation filter (cf: complementary)")
    d.add_argument("--mcu-runtime", default="cpython", choices=["cpython", "micropython", "m4-float32"],
                   help="micropython: also run both units in a real MicroPython (WebAssembly, double) and compare; "
                        "m4-float32: in the float32 Cortex-M4F MicroPython in QEMU, compared, with the handlers' budgets")
    d.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario parameter (JSON value)")
    _mavlink_args(d)
    d.add_argument("--processes", type=int, default=2, choices=[1, 2],
                   help="2 (default): the world's events and the JSD in a second process, identical output "
                        "(1 with --mcu-runtime micropython)")
    d.add_argument("--unit-config", default=None, metavar="UNIT.json",
                   help="the navigation unit's configuration (default: config/unit.json; config/unit_ideal.json for "
                        "ideal, outage, faults; 'tgins unit-config' writes one)")
    d.add_argument("--no-plots", action="store_true")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.add_argument("--pure-python", action="store_true", help=_PURE_HELP)
    d.set_defaults(func=cmd_demo)
    b = sub.add_parser("bench", help="the JN twin's EKF against the GTSAM smoother on a CAN stream, a log or others' data")
    b.add_argument("--can-log", default=None, metavar="CAN.log", help="a JSD CAN stream (python-can: .log, .asc, .blf, ...)")
    b.add_argument("--log", default=None, metavar="LOG.mat", help="the unit's recorded output (its can.log beside it)")
    b.add_argument("--truth", default=None, metavar="TRUTH.mat", help="the truth (tgins demo/simulate write truth.mat)")
    b.add_argument("--imu", default=None, metavar="IMU.txt", help="IMU increments (KF-GINS text, or CSV: docs/smoother.md)")
    b.add_argument("--gnss", default=None, metavar="GNSS.txt", help="GNSS positions (KF-GINS text, or CSV)")
    b.add_argument("--imu-kind", default="increments", choices=["increments", "rates"],
                   help="--imu columns: angle/velocity increments (KF-GINS, default) or rates")
    b.add_argument("--axes", default="frd", choices=["frd", "flu", "rfu"], help="--imu axes (turned to forward-right-down)")
    b.add_argument("--imu-rate", type=float, default=None, metavar="HZ", help="--imu nominal rate (checked)")
    b.add_argument("--lever", default=None, metavar="X,Y,Z", help="--gnss antenna lever arm from the IMU, body FRD [m]")
    b.add_argument("--init-att", default=None, metavar="R,P,Y",
                   help="--imu data that starts moving: the attitude at the first fix [deg] (else a static alignment)")
    b.add_argument("--init-vel", default=None, metavar="VN,VE,VD", help="with --init-att: the velocity then [m/s]")
    b.add_argument("--align-s", type=float, default=60.0, help="--imu data: seconds of still data to align on (default 60)")
    b.add_argument("--unit-config", default=None, metavar="UNIT.json", help="the unit's configuration (default: config/unit.json)")
    b.add_argument("--isam2", action="store_true", help="also run the incremental smoother (iSAM2), time it, and score its forward "
                   "estimates (each state on the data up to it: the best a filter of its model reaches)")
    b.add_argument("--out", default="out/bench", help="output directory (default out/bench)")
    b.add_argument("--no-plots", action="store_true")
    b.set_defaults(func=cmd_bench)
    u = sub.add_parser("unit-config", help="write a unit configuration with the site's WMM declination")
    u.add_argument("--lat", type=float, required=True, help="site latitude [deg]")
    u.add_argument("--lon", type=float, required=True, help="site longitude [deg]")
    u.add_argument("--alt", type=float, default=0.0, help="site height [m]")
    u.add_argument("--date", required=True, help="date of the drive, YYYY-MM-DD")
    u.add_argument("--base", default=None, metavar="UNIT.json", help="start from this configuration (default: the shipped one)")
    u.add_argument("--mag-cal", default=None, metavar="PARAMS.json", help="the magnetometer's hard and soft iron "
                                                                        "('tgins calibrate mag' result)")
    u.add_argument("--out", required=True, metavar="UNIT.json")
    u.set_defaults(func=cmd_unit_config)
    c = sub.add_parser("compile", help="compile the simulation's hot modules with Cython (same sources, ~1.4x faster)")
    c.add_argument("--status", action="store_true", help="list which modules have a compiled copy of their current source")
    c.add_argument("--jobs", type=int, default=None, help="parallel compiler jobs (default: CPUs)")
    c.set_defaults(func=cmd_compile)
    ca = sub.add_parser("calibrate", help="the sensor error model from static positions; the positions from a run")
    ca.add_argument("what", choices=["accel", "gyro", "temperature", "mag", "export"],
                    help="accel/gyro: the SEM from a positions CSV (x,y,z,n); temperature: F(tau) from a static "
                         "record CSV; mag: hard and soft iron from a record turned through many orientations; "
                         "export: the positions and temperature CSVs from a JSD CAN log")
    ca.add_argument("data", metavar="DATA", help="positions CSV (accel, gyro), a JSD CAN log, .mat log or CSV (mag), "
                                                 "a JSD CAN log (export)")
    ca.add_argument("-o", "--output", default=None, metavar="PARAMS.json", help="the fitted parameters")
    ca.add_argument("--lat", type=float, default=None, help="accel: site latitude [deg] for the local gravity (default: "
                                                            "G = 1 g); mag: the site for the WMM field")
    ca.add_argument("--lon", type=float, default=None, help="mag: site longitude [deg]")
    ca.add_argument("--date", default=None, help="mag: date of the record, YYYY-MM-DD (the WMM epoch)")
    ca.add_argument("--field-nT", type=float, default=None, help="mag: the field magnitude [nT] instead of WMM's")
    ca.add_argument("--alt", type=float, default=0.0, help="accel, mag: site height [m]")
    ca.add_argument("--out", default=None, help="export: output directory (default out/calibration)")
    ca.add_argument("--threshold", type=float, default=0.5, metavar="DEG_S", help="export: static below this rate")
    ca.add_argument("--min-static", type=float, default=10.0, metavar="S", help="export: shortest static window [s]")
    ca.add_argument("--trim", type=float, default=2.0, metavar="S", help="export: left out at each end of a window [s]")
    ca.add_argument("--params", action="append", metavar="PARAMS.json",
                    help="export: the parameters the unit ran with (its accelerometer SEM; default the thesis')")
    ca.set_defaults(func=cmd_calibrate)
    al = sub.add_parser("allan", help="Allan deviation and noise parameters (N, B, K, Q, R) of sensor records")
    al.add_argument("data", metavar="DATA", help="a JSD CAN log, a .mat log, or a CSV with a header (docs/allan.md)")
    al.add_argument("--rate", type=float, default=None, metavar="HZ", help="sample rate (default: from the time column)")
    al.add_argument("--column", action="append", metavar="NAME", help="a signal to analyse (repeatable)")
    al.add_argument("--min-tau", type=float, default=None, metavar="S",
                    help="leave out clusters shorter than S seconds (default 0.1 for the unit's filtered output, 0 for CSV)")
    al.add_argument("--skip", type=float, default=None, metavar="S",
                    help="leave out the first S seconds (default 1 for the unit's output: its FIR's start, 0 for CSV)")
    al.add_argument("--out", default="out/allan", help="output directory (default out/allan)")
    al.add_argument("--no-plots", action="store_true")
    al.set_defaults(func=cmd_allan)
    tw = sub.add_parser("twin", help="a firmware unit on real ports in wall-clock time (HIL)")
    tw.add_argument("unit", choices=["jn", "jsd"], help="jn: the navigation unit (CAN in, serial out); jsd: the "
                                                         "measurement unit (sensors in, CAN out), with --world")
    tw.add_argument("--can-interface", required=True, metavar="NAME",
                    help="python-can interface (socketcan, pcan, slcan, serial, udp_multicast, ...)")
    tw.add_argument("--can-channel", default=None, metavar="CH", help="its channel (can0, /dev/ttyACM0, 239.0.0.1, ...)")
    tw.add_argument("--can-bitrate", type=int, default=None, help="bitrate where the interface takes one (1000000)")
    tw.add_argument("--can-option", action="append", metavar="KEY=VALUE",
                    help="another python-can bus argument (JSON value), e.g. port=43114 for udp_multicast")
    tw.add_argument("--vcp", default=None, metavar="PORT", help="jn: the unit's USB VCP: a serial port or pyserial URL")
    tw.add_argument("--uart", default=None, metavar="PORT", help="the unit's RS-232 port (default: not connected)")
    tw.add_argument("--baud", type=int, default=115200)
    tw.add_argument("--layout", default="extended", choices=["extended", "thesis"], help="the VCP's layout")
    tw.add_argument("--mode", default="ekf", choices=["ekf", "cf"])
    tw.add_argument("--unit-config", default=None, metavar="UNIT.json", help="default: config/unit.json")
    tw.add_argument("--speed", type=float, default=1.0, help="the unit's clock this many times real time "
                                                             "(a recorded stream played faster)")
    tw.add_argument("--duration", type=float, default=None, help="stop after this much unit time [s] (default: "
                                                                 "Ctrl-C or SIGTERM)")
    _mavlink_args(tw)
    tw.add_argument("--clock-out", default=None, metavar="FILE",
                    help="jn: write its power-up instant on the host's monotonic clock here (JSON; its time stamps "
                         "are its uptime), at the end with its counters")
    tw.add_argument("--world", action="store_true", help="jsd: its sensors from the simulated world in another "
                                                         "process, in wall-clock time (ptys for the UART sensors)")
    tw.add_argument("--scenario", default="drive", help="jsd --world: one of: " + ", ".join(scenarios.SCENARIOS))
    tw.add_argument("--seed", type=int, default=1, help="jsd --world: the unit and the day")
    tw.add_argument("--set", action="append", metavar="KEY=VALUE", help="jsd --world: override a scenario parameter")
    tw.add_argument("--no-noise", action="store_true", help="jsd --world: random errors off")
    tw.add_argument("--params", action="append", metavar="PARAMS.json", help="jsd: firmware parameters (SEM, ...)")
    tw.add_argument("--can-log", default=None, metavar="FILE", help="jsd: also log the CAN frames it sends")
    tw.add_argument("--out", default="out/twin", help="jsd --world: where truth.mat and world.json go (default out/twin)")
    tw.set_defaults(func=cmd_twin)
    h = sub.add_parser("hil", help="the units as processes on real ports: world -> twin jsd -> CAN -> twin jn -> "
                                   "pty -> record, scored as the demo is")
    h.add_argument("--scenario", default="drive", help="one of: " + ", ".join(scenarios.SCENARIOS))
    h.add_argument("--duration", type=float, default=None, help="unit seconds (default: the scenario's)")
    h.add_argument("--speed", type=float, default=1.0, help="times real time (default 1)")
    h.add_argument("--seed", type=int, default=1)
    h.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario parameter (JSON value)")
    h.add_argument("--unit-config", default=None, metavar="UNIT.json", help="the JN's (default: config/unit.json)")
    h.add_argument("--bus-faults", default=None, metavar="SPEC",
                   help="a CAN bridge process between the units: e.g. drop=0.01,delay_ms=3,delay_p=0.05,"
                        "reorder=0.01,burst_s=2,burst_every_s=60 (docs/hil.md)")
    h.add_argument("--no-netns", action="store_true", help="use the host's network (its loopback must route "
                                                           "239.0.0.0/8) instead of a private namespace")
    h.add_argument("--out", default="out/hil", help="output directory (default out/hil)")
    h.add_argument("--no-plots", action="store_true")
    h.add_argument("--quiet", action="store_true", help="no progress bar")
    h.set_defaults(func=cmd_hil)
    mc = sub.add_parser("montecarlo", help="many seeds and scenarios as Dask tasks: RMSE distributions, ensemble "
                                           "NEES, EKF/smoother ratios, failures")
    mc.add_argument("--runs", type=int, required=True, help="runs (seeds) per scenario")
    mc.add_argument("--scenario", action="append", metavar="S", help="a scenario (repeatable; default drive)")
    mc.add_argument("--grade", default="tactical", help="the sensor grade (unit configuration + world): tactical")
    mc.add_argument("--duration", type=float, default=None, help="unit seconds per run (default: the scenario's)")
    mc.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario parameter in every run")
    mc.add_argument("--smoother", action="store_true", help="also the GTSAM smoother over each run (tgins bench)")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786); "
                                                                         "default: a LocalCluster on this machine")
    mc.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    mc.add_argument("--seed-start", type=int, default=1, help="the first seed (default 1)")
    mc.add_argument("--resume", action="store_true", help="run only the runs DIR/runs.csv does not have")
    mc.add_argument("--out", required=True, help="output directory")
    mc.add_argument("--quiet", action="store_true", help="no progress bar")
    mc.set_defaults(func=cmd_montecarlo)
    bo = sub.add_parser("board", help="the firmware on a MicroPython board (deploy with mpremote)")
    bsub = bo.add_subparsers(dest="board_command", metavar="ACTION")
    bd = bsub.add_parser("deploy", help="copy one unit's firmware and main.py to a board with mpremote")
    bd.add_argument("--unit", required=True, choices=["jsd", "jn"])
    bd.add_argument("--port", default=None, metavar="PORT", help="the board's serial port (default: mpremote's auto)")
    bd.add_argument("--mpy", action="store_true", help="copy mpy-cross output for the Cortex-M4F (-march=armv7emsp)")
    bd.add_argument("--dry-run", action="store_true", help="list what would be copied; needs no board")
    bd.add_argument("--unit-config", default=None, metavar="UNIT.json",
                    help="jn: its configuration, copied as unit.json (default: config/unit.json)")
    bq = bsub.add_parser("qemu", help="boot one unit's deploy on QEMU's emulated STM32F405 (float32) and report")
    bq.add_argument("--unit", required=True, choices=["jsd", "jn"])
    bq.add_argument("--seconds", type=float, default=3.0, help="the chip's seconds of main loop (default 3)")
    bq.add_argument("--unit-config", default=None, metavar="UNIT.json", help="jn: its configuration")
    bo.set_defaults(func=cmd_board)
    pp = sub.add_parser("ports", help="list serial ports")
    pp.set_defaults(func=cmd_ports)
    r = sub.add_parser("record", help="live session with a unit: GET info, decode, live view, capture, .mat on stop")
    r.add_argument("--port", required=True, help="serial port (/dev/ttyACM0, COM3, a pty) or pyserial URL")
    r.add_argument("--baud", type=int, default=115200)
    r.add_argument("--out", default="out/record", help="output directory (default out/record)")
    r.add_argument("--duration", type=float, default=None, help="stop after S seconds (default: Ctrl-C or end of stream)")
    r.add_argument("--tries", type=int, default=5, help="GET info requests before giving up (default 5)")
    r.add_argument("--answer-s", type=float, default=1.0, help="seconds to wait for each answer (default 1)")
    _mavlink_args(r)
    _view_args(r)
    r.set_defaults(func=cmd_record)
    pa = sub.add_parser("parse", help="raw serial capture -> .mat")
    pa.add_argument("capture", metavar="CAPTURE")
    pa.add_argument("-o", "--output", required=True, metavar="LOG.mat")
    pa.set_defaults(func=cmd_parse)
    rp = sub.add_parser("replay", help="play a .mat log as if live, with seeking")
    rp.add_argument("log", metavar="LOG.mat")
    rp.add_argument("--speed", default="1", help="times real time (default 1), or max: as fast as it goes")
    rp.add_argument("--start", type=float, default=0.0, help="start S seconds after the log's first record")
    _mavlink_args(rp)
    _view_args(rp)
    rp.set_defaults(func=cmd_replay)
    return p


def _mavlink_args(p):
    p.add_argument("--mavlink", default=None, metavar="URL",
                   help="publish MAVLink 2 to a ground station (pymavlink URL, e.g. udpout:127.0.0.1:14550)")
    p.add_argument("--mavlink-rate", action="append", metavar="NAME=HZ",
                   help="a message's rate (e.g. ATTITUDE=25; 0: off); defaults in docs/mavlink.md")


def _view_args(p):
    p.add_argument("--view", default="auto", choices=["auto", "terminal", "plain", "none"],
                   help="terminal dashboard, plain lines, or none (auto: the dashboard on a terminal)")
    p.add_argument("--web", action="store_true", help="also serve the live view to a browser")
    p.add_argument("--web-host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--web-port", type=int, default=8765, help="port to serve on (default 8765; 0: any free)")




def main(argv=None):
    args = sys.argv[1:] if argv is None else list(argv)
    if args[:1] in (["demo"], ["simulate"], ["bench"]) and "--pure-python" not in args:
        compiled.activate()         # before the parser imports the hot modules (tools/compiled.py)
    parser = build_parser()
    try:
        a = parser.parse_args(argv)
    except CliError as e:
        print(f"tgins: error: {e}", file=sys.stderr)
        return 2
    except SystemExit as e:         # --help
        return int(e.code or 0)
    if not getattr(a, "func", None):
        parser.print_help()
        return 2
    try:
        return a.func(a)
    except CliError as e:
        print(f"tgins: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tgins: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:         # the reader of stdout went away (| head): not an error of ours
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 141
    except Exception as e:  # a failure while running: one line, the traceback in a log file
        log = _error_log(getattr(a, "out", None), e)
        print(f"tgins: error: {_one_line(e)} (traceback in {log})", file=sys.stderr)
        return 1


def _one_line(e):
    """The last line of what went wrong: for an error in another process of the run, its own."""
    inner = getattr(e, "child_traceback", None)
    text = inner.strip().splitlines()[-1] if inner else f"{type(e).__name__}: {e}"
    return text.strip().splitlines()[0] if text.strip() else type(e).__name__


def _error_log(out_dir, e):
    """Write the traceback(s) of ``e`` to tgins-error.log (the output directory, else here, else a temp file)."""
    text = "".join(traceback.format_exception(type(e), e, e.__traceback__))
    inner = getattr(e, "child_traceback", None)
    if inner:
        text += "\nin the process it came from:\n" + inner
    for d in ([out_dir] if out_dir else []) + [os.getcwd(), tempfile.gettempdir()]:
        try:
            path = os.path.join(d, "tgins-error.log")
            with open(path, "w") as f:
                f.write(text)
            return path
        except OSError:
            continue
    return "(nowhere: no writable directory)"


if __name__ == "__main__":
    sys.exit(main())
