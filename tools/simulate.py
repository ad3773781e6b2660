"""``tgins simulate``: the world -- truth + raw device byte streams -- alone or with the JSD twin.

Without ``mcu_runtime`` the world runs alone (device bring-up from the protocol
tables, hil/world/bringup.py).  With ``mcu_runtime="cpython"`` the measurement-unit
firmware (``mcu_twin.units.jsd``) runs on the world's ports and configures the
devices itself; ``can_log`` records its CAN output with python-can's writer for
the file suffix (.asc, .blf, .log = candump, .csv, ...).  ``"micropython"``
additionally replays the identical port traffic into the same firmware inside
a real MicroPython interpreter and checks that it asks the same of the
hardware and sends the same CAN frames (hil/replay/jsd.py).

Writes into DIR:
* ``truth.mat`` (100 Hz, keys in hil/world/truth.py) with the scenario metadata;
* ``streams/`` -- one raw byte stream per device with its timestamp index
  (hil/world/streams.py): ``gyro_x/y/z`` (DSP-3100 frames), ``adc_x/y/z`` (ADS1282
  words), ``mag`` (HMR-2300 output), ``gps`` (NEO-6 output), ``mcu_to_mag`` /
  ``mcu_to_gps`` (the bring-up traffic), and ``streams.json``;
* ``summary.json`` -- what was produced and how fast.
"""
import json
import os
import time

import numpy as np

from hil.replay.mpy import hal_format as hf
from hil.world import bringup
from hil.world.streams import StreamSet
from hil.world.truth import TruthRecorder
from hil.world.world import World
from mcu_twin.drivers import ads1282, dsp3100
from tools.progress import Progress

WORLD_CHUNK_S = 10.0       # [s] the world alone: its chunk
REPLAYED = ("micropython", "m4-float32")   # runtimes that replay the JSD's port traffic after the CPython run


def run(scenario, duration_s, seed, out_dir, noise=True, progress=True, chunk_s=None,
        mcu_runtime=None, can_log=None, can_bus=None, unit_kwargs=None):
    """``chunk_s``: the world's chunk [s]; by default the demo's (``system.CHUNK_S``) with the JSD
    twin -- the world's float sums run per chunk, so only the same chunks give the JSD the very
    ADC codes of the demo and a CAN log that replays into the demo's output (``tgins bench``) --
    and ``WORLD_CHUNK_S`` for the world alone."""
    rig = None
    if chunk_s is None:
        from hil.rigs.system import CHUNK_S
        chunk_s = CHUNK_S if mcu_runtime else WORLD_CHUNK_S
    if mcu_runtime:
        from hil.rigs.jsd import JsdRig
        rig = JsdRig(scenario, seed, noise=noise, can_log=can_log, can_bus=can_bus, unit_kwargs=unit_kwargs,
                     record_hal=(mcu_runtime in REPLAYED), keep_can=False)
        world = rig.world
    else:
        world = World(scenario, seed, noise=noise, gyro_mode="record")
    streams = StreamSet(os.path.join(out_dir, "streams"))
    axes = "xyz"
    gyro_recs = [streams.add("gyro_" + a, device="DSP-3100", baud=dsp3100.BAUD,
                             bits_per_char=dsp3100.BITS_PER_CHAR, framing="8O1",
                             content="5-byte frames, one burst per frame; flags = baud") for a in axes]
    if rig is None:
        world.gyro_recorders = gyro_recs
        world.adc_recorders = [streams.add("adc_" + a, device="ADS1282", interface="SPI",
                                           content="32-bit big-endian conversion words; t_ns = conversion instant; "
                                                   "flags = input channel (1 acceleration, 2 temperature)",
                                           lsb_v=ads1282.LSB_V) for a in axes]
        bringup.schedule(world)
    else:
        for line, rec in zip(world.gyro_lines, gyro_recs):
            line.recorders.append(rec)
        rig.ports.spi.recorders = [(streams.add("spi_mosi_" + a, device="ADS1282", interface="SPI",
                                                content="MOSI bytes of every transfer to this ADC; t_ns = transfer time"),
                                    streams.add("spi_miso_" + a, device="ADS1282", interface="SPI",
                                                content="MISO bytes of every transfer (4-byte words are data reads)"))
                                   for a in axes]
    for line, name, dev in ((world.mag_tx, "mag", "HMR-2300"), (world.gps_tx, "gps", "NEO-6"),
                            (world.mag_rx, "mcu_to_mag", "host->HMR-2300"), (world.gps_rx, "mcu_to_gps", "host->NEO-6")):
        line.recorders.append(streams.add(name, device=dev, bits_per_char=line.bits, framing="8N1",
                                          content="UART bursts; flags = baud of the burst"))
    truth = TruthRecorder(100)
    bar = Progress(duration_s, scenario.name)
    bar.enabled = progress
    world.observers += [truth, lambda w, c: (bar.update(c.t[-1]), streams.flush())]
    t0 = time.perf_counter()
    world.run(duration_s, chunk_s)
    wall = time.perf_counter() - t0
    bar.close()
    jsd = None
    if rig is not None:
        rig.close()
        u = rig.unit
        jsd = {"runtime": "cpython", "can_frames": rig.can.frames_sent, "cycles": u.tx.cycles,
               "ticks": u.ticks, "adc_failed": u.adc.failed, "adc_reinits": u.adc.reinits,
               "gyro_bad_checksum": [g.bad_checksum for g in u.gyro], "can_errors": u.tx.errors,
               "mag_state": u.mag.state if u.mag else None, "gps_baud_found": u.gps.baud_found if u.gps else None,
               "can_log": can_log}
        if mcu_runtime in REPLAYED:
            from hil.replay import jsd as mpy_jsd
            t1 = time.perf_counter()
            res = mpy_jsd.replay(rig, os.path.join(out_dir, "jsd_hal_events.bin"), unit_kwargs=unit_kwargs,
                                 runtime=mcu_runtime)
            jsd["micropython"] = dict(res, wall_s=time.perf_counter() - t1, runtime=mcu_runtime)
    info = streams.close()
    truth.save(os.path.join(out_dir, "truth.mat"),
               {"scenario": scenario.metadata_json(), "seed": seed, "noise": int(noise)})
    summary = {"scenario": scenario.name, "duration_s": duration_s, "seed": seed, "noise": noise,
               "wall_s": wall, "realtime_factor": duration_s / wall if wall > 0 else float("inf"),
               "streams": {k: {"bytes": v["bytes"], "bursts": v["bursts"]} for k, v in info.items()},
               "gyro_rates_hz": [g.rate_hz for g in world.gyros],
               "gyro_bad_frames": [g.bad_frames_sent for g in world.gyros],
               "mag_replies": [r.decode() for r in world.mag.replies],
               "gps_acks": world.gps.acks, "gps_baud_final": world.gps.baud,
               "events": world.clock.events_run, "jsd": jsd}
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    return summary


def run_sensors(scenario, duration_s, seed, out_dir, rate_hz, noise=True, progress=True):
    """The world's inertial sensors alone (``hil.rigs.sensor_tap``), averaged to ``rate_hz``, into
    ``DIR/sensors.npz`` (``t_s``, the six channels, ``rate_hz``) and ``DIR/summary.json`` (with the
    noise figures the world drew for this unit: the truth an Allan analysis is compared with)."""
    from hil.rigs import sensor_tap
    bar = Progress(duration_s, scenario.name + " sensors")
    bar.enabled = progress
    t0 = time.perf_counter()
    tap, world = sensor_tap.record(scenario, duration_s, seed, rate_hz, noise, progress=bar.update)
    wall = time.perf_counter() - t0
    bar.close()
    cols = tap.columns()
    np.savez(os.path.join(out_dir, "sensors.npz"), rate_hz=np.float64(rate_hz), **cols)
    summary = {"scenario": scenario.name, "duration_s": duration_s, "seed": seed, "noise": noise, "rate_hz": rate_hz,
               "samples": int(len(cols["t_s"])), "wall_s": wall,
               "realtime_factor": duration_s / wall if wall > 0 else float("inf"),
               "gyro_bad_frames": tap.bad_frames, "gyro_rates_hz": [g.rate_hz for g in world.gyros],
               "unit_truth": sensor_tap.unit_truth(world), "scenario_metadata": scenario.metadata()}
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1, default=list)
    return summary


def print_sensors_summary(s, stream):
    stream.write("scenario %s  duration %.1f s  seed %d  noise %s: %d samples at %g Hz of the six inertial sensors "
                 "and the three temperature channels\n" % (
        s["scenario"], s["duration_s"], s["seed"], "on" if s["noise"] else "off", s["samples"], s["rate_hz"]))
    stream.write("wall %.2f s  -> %.1fx real time; gyro frames dropped (checksum, valid bit): %s\n" % (
        s["wall_s"], s["realtime_factor"], s["gyro_bad_frames"]))


TAG_NAMES = {chr(t): name for t, name in hf.INPUT_NAMES.items()}


def print_budget(b, stream):
    """The QEMU board's handler costs [thousand instructions] and heap use (issue 17); with a
    locked steady state (``hil.replay.jsd.run_m4``) its calls' mean and worst too."""
    locked = any(h.get("steady", {}).get("calls") for h in b["handlers"].values())
    stream.write("  %-20s %9s %12s %11s %14s %10s %11s %10s" % (
        "handler", "calls", "mean kinsn", "max kinsn", "alloc B/call", "alloc max", "allocating", "collected"))
    stream.write(" %13s %12s %11s\n" % ("locked calls", "locked mean", "locked max") if locked else "\n")
    for tag, h in sorted(b["handlers"].items()):
        stream.write("  %-20s %9d %12.1f %11.1f %14.1f %10d %11d %10d" % (
            TAG_NAMES.get(tag, tag), h["calls"], h["mean_kinsn"], h["max_kinsn"], h["alloc_bytes_per_call"],
            h["alloc_max_bytes"], h.get("allocating_calls", 0), h.get("collected", 0)))
        st = h.get("steady", {})
        stream.write(" %13d %12.1f %11.1f\n" % (st["calls"], st["mean_kinsn"], st["max_kinsn"]) if locked else "\n")
    timer = b["handlers"].get("T", {}).get("steady", {}).get("calls", 0)
    whole = all(h.get("steady", {}).get("calls") for h in b["handlers"].values())
    if locked and timer and whole:      # every handler's work per timer period, not only the tick's
        load = sum(h["steady"]["calls"] * h["steady"]["mean_kinsn"] for h in b["handlers"].values()) / timer
        stream.write("  load: %.1f k instructions per timer period in the steady state (all handlers' sum / "
                     "%d timer calls)\n" % (load, timer))
    elif b["handlers"].get("T", {}).get("calls"):       # a run not locked whole (the JN): over all of it, collections included
        timer = b["handlers"]["T"]["calls"]
        load = sum(h["calls"] * h["mean_kinsn"] for h in b["handlers"].values()) / timer
        stream.write("  load: %.1f k instructions per timer period over the run (all handlers' sum / %d timer "
                     "calls, the garbage collections included)\n" % (load, timer))
    hp = b["heap"]
    stream.write("  heap: %d B in use after boot, %d after setup, %d at the end, of %d\n" % (
        hp["boot_bytes"], hp["after_setup_bytes"], hp["at_end_bytes"], hp["heap_bytes"]))


def print_summary(summary, stream):
    s = summary
    stream.write("scenario %s  duration %.1f s  seed %d  noise %s\n" % (
        s["scenario"], s["duration_s"], s["seed"], "on" if s["noise"] else "off"))
    stream.write("wall %.2f s  -> %.1fx real time  (%d clock events)\n" % (s["wall_s"], s["realtime_factor"], s["events"]))
    stream.write("%-12s %12s %10s\n" % ("stream", "bytes", "bursts"))
    for k, v in s["streams"].items():
        stream.write("%-12s %12d %10d\n" % (k, v["bytes"], v["bursts"]))
    stream.write("gyro rates [Hz]: %s\n" % ", ".join("%.2f" % r for r in s["gyro_rates_hz"]))
    stream.write("magnetometer replies: %s\n" % " | ".join(r.strip() for r in s["mag_replies"]))
    stream.write("GPS: %d ACKs, final baud %d\n" % (s["gps_acks"], s["gps_baud_final"]))
    j = s.get("jsd")
    if j:
        stream.write("JSD twin: %d CAN frames in %d cycles, ADC failed mask %d, ADC re-inits %d, gyro bad checksums %s, "
                     "CAN errors %d, GPS baud found %s\n" % (j["can_frames"], j["cycles"], j["adc_failed"], j["adc_reinits"],
                                                             j["gyro_bad_checksum"], j["can_errors"], j["gps_baud_found"]))
        if j.get("can_log"):
            stream.write("CAN log: %s\n" % j["can_log"])
        m = j.get("micropython")
        if m:
            stream.write("MicroPython replay (%s): %d events, %d CAN frames (%d identical), max float difference %.3g "
                         "(%.1f float32 ulps), %.1f s wall (%.2fx real time)\n" % (
                             m.get("runtime", "micropython"), m["events"], m["can_frames"], m["identical_frames"],
                             m["max_abs_diff"], m["max_ulps"], m["wall_s"], s["duration_s"] / m["wall_s"]))
            if m.get("budget"):
                print_budget(m["budget"], stream)
