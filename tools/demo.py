"""``tgins demo``: the whole system in simulation (DESIGN.md 4).

world -> JSD twin -> CAN -> JN twin -> serial bytes -> host decoder, on the
deterministic clock.  Writes into DIR:
* ``capture.bin``: exactly the bytes the unit sent on its USB VCP port (the
  extended layout; ``uart_capture.bin``: the RS-232 port, thesis layout);
* ``log_YYYY-mm-dd_hhmmss.mat``: the decoded data, one array per announced field
  (tools/matlog.py), named by the recording's start (the scenario's UTC start);
* ``can.csv``: the JSD's CAN stream as a bus logger on it records it (python-can's CSV, whose
  float stamps keep the ns; ``tgins bench`` replays it into the JN twin, byte-exact, and feeds
  it to the smoother);
* ``truth.mat``, ``report.json`` (DESIGN.md 4 keys + counters), ``nees.npz`` (the EKF's NEES,
  errors and 9x9 covariances per epoch, for ensembles over runs and the tuning bound), plots
  ``track.png``, ``errors.png`` (with the filter's 3-sigma), ``headings.png``.
The world ends at the unit's ports; the host end is ``tools.recorder`` (the same code a
recording from a real port uses).  With ``mcu_runtime="micropython"`` both units also run inside
a real MicroPython on the identical port traffic (hil/replay/): the JSD's CAN
frames and the JN's serial output must equal the CPython run's within float32
rounding (float64 fields to 1e-12).
"""
import datetime
import json
import os
import time

import numpy as np

from estimator import metrics
from hil.rigs.system import SystemRig
from hil.world.truth import TruthRecorder
from tools import compiled, matlog, plots
from tools.progress import Progress
from tools.recorder import CaptureFile, Recorder

# the JSD's CAN stream, in the output directory: python-can's CSV keeps the stamps' float seconds
# (ns here; candump's .log and .asc round to the us, and the JN's receipt ticks then move by one)
CAN_LOG = "can.csv"
NEES_FILE = "nees.npz"      # the EKF's NEES per epoch (t >= 90 s): t [s], nees, dof, err (n x 9), P (n x 9 x 9)


def run(scenario, duration_s, seed, out_dir, progress=True, mode="ekf", mcu_runtime="cpython", plot=True,
        processes=2, unit_config=None, publisher=None, can_log=True):
    """``processes=2``: the world's events and the JSD in a second process (the same bytes, ~1.2-1.35x
    faster on two cores); the MicroPython check needs one.  ``publisher``: a
    ``mavlink_out.publisher.Publisher`` fed with the decoded stream (its clock: simulated time).
    ``can_log=False``: no ``can.csv`` (a caller that scores the run only: ~14 % faster)."""
    cap = os.path.join(out_dir, "capture.bin")
    jn_kw = {"layout": "extended", "mode": mode}
    mpy = mcu_runtime in ("micropython", "m4-float32")
    rig = SystemRig(scenario, seed, jn_kwargs=jn_kw, jsd_kwargs={"keep_can": False}, record_hal=mpy,
                    parallel=(processes > 1 and not mpy), unit_config=unit_config,
                    can_log=os.path.join(out_dir, CAN_LOG) if can_log else None)
    rec = Recorder(cap)                                   # the host end: what `tgins record` does on a port
    rig.connect("vcp", lambda t_ns, data: rec.feed(data, t_ns / 1e9))
    uart_cap = CaptureFile(os.path.join(out_dir, "uart_capture.bin"))
    rig.connect("uart", lambda t_ns, data: uart_cap.write(data))
    truth = TruthRecorder(100)
    bar = Progress(duration_s, "demo " + scenario.name)
    bar.enabled = progress
    rig.world.observers += [truth, lambda w, c: bar.update(c.t[-1])]
    if publisher is not None:
        rec.listeners.append(publisher)
        rig.world.observers.append(lambda w, c: publisher.tick(c.t[-1], rec.counters()))
    t0 = time.perf_counter()
    rig.run(duration_s)
    wall = time.perf_counter() - t0
    bar.close()
    rig.close()
    rec.close()
    uart_cap.close()
    start = datetime.datetime(*[int(x) for x in scenario.gps.start_utc[:6]])
    log_path = os.path.join(out_dir, start.strftime("log_%Y-%m-%d_%H%M%S.mat"))
    log = matlog.save_recording(log_path, rec, start, rx_origin=0.0)     # as `tgins record` writes it
    t = truth.save(os.path.join(out_dir, "truth.mat"), {"scenario": scenario.metadata_json(), "seed": seed})
    rep = {"duration_s": float(duration_s), "realtime_factor": duration_s / wall if wall > 0 else float("inf"),
           "compiled_modules": len(compiled.loaded())}
    if rec.n_records and log["time[ms]"][-1] / 1000.0 > 90.0:
        e = metrics.nav_errors(log, t)
        rep.update(metrics.report(log, t, errors=e))
        rep.update(metrics.aiding_report(log, t, scenario.windows, errors=e))
        rep.update(metrics.raw_gps((rig.jsd_stats or {}).get("gps_fix_errors", [])))
        if "gps_raw_h_rmse_m" in rep:
            rep["pos_h_over_gps_raw"] = rep["pos_h_rmse_m"] / rep["gps_raw_h_rmse_m"]
    if rig.probe.samples:
        # per epoch, for an ensemble over runs (tgins montecarlo) and the tuning bound
        # (benchmarks/accuracy_drive.py tuning): the errors and the covariances beside the NEES
        te, err, cov = metrics.nav_error_vectors(rig.probe.arrays(), t)
        vals = metrics.nees_of(err, cov)
        rep["nees_in_bounds_frac"] = metrics.in_band_frac(vals, metrics.nees_band())
        rep["nees_mean"] = float(vals.mean()) if len(vals) else float("nan")
        np.savez(os.path.join(out_dir, NEES_FILE), t=te, nees=vals, dof=9,
                 err=err.astype(np.float32), P=cov.astype(np.float32))
    c = rig.unit_counters()
    rep.update({"mode": mode, "seed": seed, "scenario": scenario.name, "data_messages": rec.n_records,
                "status_messages": rec.status_messages(),
                "gps_updates": c["gps_updates"], "heading_updates": c["heading_updates"],
                "speed_updates": c["speed_updates"], "zupt_updates": c["zupt_updates"], "nhc_updates": c["nhc_updates"],
                "rejected_updates": c["rejected_updates"], "rejected_by_source": c["rejected_by_source"],
                "decoder_bad": rec.decoder.bad, "capture_bytes": os.path.getsize(cap),
                "log": os.path.basename(log_path)})
    if mcu_runtime == "m4-float32":
        from hil.replay import jn as mpy_jn, jsd as mpy_jsd
        t1 = time.perf_counter()
        a = mpy_jsd.replay(rig.jsd, os.path.join(out_dir, "jsd_hal_events.bin"), runtime=mcu_runtime)
        b = mpy_jn.replay_jn(rig, os.path.join(out_dir, "jn_hal_events.bin"), unit_kwargs=jn_kw, runtime=mcu_runtime)
        rep["m4_float32"] = {"jsd": a, "jn": b, "wall_s": time.perf_counter() - t1}
    elif mcu_runtime == "micropython":
        from hil.replay import jn as mpy_jn, jsd as mpy_jsd
        t1 = time.perf_counter()
        a = mpy_jsd.replay(rig.jsd, os.path.join(out_dir, "jsd_hal_events.bin"))
        b = mpy_jn.replay_jn(rig, os.path.join(out_dir, "jn_hal_events.bin"), unit_kwargs=jn_kw)
        rep["micropython"] = {"jsd_can_frames": a["can_frames"], "jsd_identical_frames": a["identical_frames"],
                              "jsd_max_abs_diff": a["max_abs_diff"], "jn_within_float32": b["within_float32"],
                              "jn_messages": b["messages"], "jn_identical_messages": b["identical_messages"],
                              "jn_max_rel_diff": b["max_rel_diff"], "wall_s": time.perf_counter() - t1}
    with open(os.path.join(out_dir, "report.json"), "w") as f:
        json.dump(rep, f, indent=1)
    if plot and rec.n_records:
        plots.track(log, t, os.path.join(out_dir, "track.png"))
        plots.errors(log, t, os.path.join(out_dir, "errors.png"))
        plots.headings(log, t, os.path.join(out_dir, "headings.png"))
    return rep


def print_summary(rep, stream):
    n = rep.get("compiled_modules", 0)
    stream.write("scenario %s  seed %d  %.0f s simulated  %.1fx real time (%s)  mode %s\n" % (
        rep["scenario"], rep["seed"], rep["duration_s"], rep["realtime_factor"],
        "%d modules compiled" % n if n else "pure Python; 'tgins compile' makes it ~1.4x faster", rep["mode"]))
    stream.write("status: %s\n" % " -> ".join(rep["status_messages"]))
    print_metrics(rep, stream)
    stream.write("%d data messages, %d GPS / %d velocity / %d heading / %d standstill / %d car-constraint updates, "
                 "%d rejected (%s)\n" % (
        rep["data_messages"], rep["gps_updates"], rep["speed_updates"], rep["heading_updates"], rep["zupt_updates"],
        rep["nhc_updates"],
        rep["rejected_updates"], ", ".join("%s %d" % kv for kv in rep["rejected_by_source"].items())))
    _print_mcu_runtimes(rep, stream)


def print_metrics(rep, stream):
    """The scored metrics of a report (demo, hil) with their goals."""
    rows = [("horizontal position RMSE", "pos_h_rmse_m", "m", None), ("vertical position RMSE", "pos_v_rmse_m", "m", None),
            ("velocity RMSE", "vel_rmse_mps", "m/s", None), ("roll RMSE", "roll_rmse_deg", "deg", 0.05),
            ("pitch RMSE", "pitch_rmse_deg", "deg", 0.05), ("yaw RMSE", "yaw_rmse_deg", "deg", 0.3),
            ("max horizontal error", "pos_h_max_m", "m", None), ("NEES in 95 % band", "nees_in_bounds_frac", "", 0.9),
            ("raw GPS fixes, horiz. RMSE", "gps_raw_h_rmse_m", "m", None),
            ("navigation / raw GPS", "pos_h_over_gps_raw", "", 0.8),
            ("magnetometer heading RMSE", "mag_heading_rmse_deg", "deg", None),
            ("tunnel drift (60 s)", "tunnel_drift_m", "m", 5.0)]
    if "pos_h_rmse_m" not in rep:
        stream.write("no navigation to score: the filter starts after the 60 s alignment and is scored from "
                     "t = 90 s; this run was %g s (--duration > 90)\n" % rep["duration_s"])
    else:
        stream.write("%-26s %10s  %s\n" % ("metric (t >= 90 s)", "value", "goal"))
    for label, key, unit, goal in rows:
        if key in rep:
            g = "" if goal is None else ((">= " if key.startswith("nees") else "<= ") + str(goal))
            stream.write("%-26s %10.4f %-4s %s\n" % (label, rep[key], unit, g))


def _print_mcu_runtimes(rep, stream):
    m4 = rep.get("m4_float32")
    if m4:
        from tools.simulate import print_budget
        a, b = m4["jsd"], m4["jn"]
        stream.write("float32 Cortex-M4F (QEMU): JSD %d/%d CAN frames identical, max difference %.3g; JN %d/%d messages "
                     "identical, positions up to %.3f m apart (%.1f s)\n" % (
                         a["identical_frames"], a["can_frames"], a["max_abs_diff"], b["identical_messages"],
                         b["messages"], b["pos_diff_m"], m4["wall_s"]))
        for name, r in (("JSD", a), ("JN", b)):
            stream.write(" %s on the board:\n" % name)
            print_budget(r["budget"], stream)
    m = rep.get("micropython")
    if m:
        stream.write("MicroPython: JSD %d/%d CAN frames identical; JN %d/%d messages identical, all within float32 "
                     "rounding (max relative difference %.2g) (%.1f s)\n" % (
                         m["jsd_identical_frames"], m["jsd_can_frames"], m["jn_identical_messages"], m["jn_messages"],
                         m["jn_max_rel_diff"], m["wall_s"]))


def print_summary_hil(rep, stream):
    """``tgins hil``'s report: the demo's metrics, the chain's timing."""
    stream.write("hil: scenario %s  seed %d  %.0f s at %gx real time (%.0f s wall), four processes\n" % (
        rep["scenario"], rep["seed"], rep["duration_s"], rep["speed"], rep["wall_s"]))
    stream.write("status: %s\n" % " -> ".join(rep["status_messages"]))
    print_metrics(rep, stream)
    t = rep.get("timing") or {}
    if t:
        stream.write("%d data messages; output period %.2f ms mean, %.2f ms p99; latency behind the world %.2f ms "
                     "mean, %.2f ms p99 (wall); %d gaps in the time stamps\n" % (
                         t["messages"], t["arrival_period_ms"]["mean"], t["arrival_period_ms"]["p99"],
                         t["latency_ms"]["mean"], t["latency_ms"]["p99"], t["stamp_gaps"]))
    for name in ("jsd", "bridge", "jn"):
        if name + "_summary" in rep:
            stream.write("  %s\n" % rep[name + "_summary"])
