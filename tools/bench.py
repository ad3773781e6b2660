"""``tgins bench``: the onboard EKF against the reference smoother on the same data (issue 13).

Inputs (docs/smoother.md):
* ``can_log``: a JSD CAN stream (python-can's formats; ``tgins simulate --can-log`` writes one,
  ``tgins demo`` writes ``can.csv`` beside its log, a bus logger on a real JSD another; a
  format that keeps the stamps to the ns -- python-can's CSV -- replays a simulation bit-exact,
  candump's and ASC's round them to the us).  It is
  replayed into the JN twin -- the same firmware, its EKF, bit-exact and faster than real time
  (``hil.rigs.can_replay``) -- and the same frames give the smoother its sensor record;
* ``log``: the unit's recorded output (``LOG.mat``): the EKF scored is what the unit sent; the
  replay checks it (``log_matches_replay``) and gives the covariance for its NEES (the unit
  sends standard deviations only).  Its CAN stream: ``can_log``, or ``can.csv`` beside it;
* ``truth``: ``truth.mat``; without it both are compared with each other only;
* ``record`` (``tools.imports``): another's data through the twin's EKF (``estimator.ekf_run``).

Writes into ``out_dir``: ``bench.json`` (DESIGN.md 4 keys for the EKF, ``smoother_*`` for the
smoother, the ratios, NEES of both, timings), ``capture.bin`` (the replayed JN's serial bytes),
``bench_errors.png`` (errors of both with their 3-sigma envelopes) and ``bench_ratio.png``.
"""
import json
import os
import time

import numpy as np

from estimator import metrics, smoother
from estimator.sensor_record import CanTap
from hil.rigs.can_replay import CanReplayRig, read_log
from tools import matlog, plots
from tools.recorder import Recorder

CAN_LOGS = ("can.csv", "can.log")      # what ``tgins demo`` writes (and a candump beside a log)
JN_KWARGS = {"layout": "extended", "mode": "ekf"}
FORWARD_EVERY = 5      # iSAM2's forward estimates read once a second (5 Hz states): docs/smoother.md


class BenchError(ValueError):
    """Input the bench cannot use: one line for the user."""


def replay(can_log, cfg, out_dir, until_s=None):
    """The CAN stream through the JN twin: (its output log, its filter's samples with covariance,
    the sensor record, wall time [s])."""
    tap = CanTap(cfg.get("gps", "min_speed_mps"))
    rig = CanReplayRig(read_log(can_log), cfg, JN_KWARGS, taps=[tap])
    rec = Recorder(os.path.join(out_dir, "capture.bin"))
    rig.connect("vcp", lambda t_ns, data: rec.feed(data, t_ns / 1e9))
    t0 = time.perf_counter()
    rig.run(until_s)
    wall = time.perf_counter() - t0
    rec.close()
    if not rec.n_records:
        raise BenchError("%s: the navigation unit sent no data on this CAN stream (%d frames): not a JSD stream?"
                         % (can_log, rig.frames_in))
    return rec.arrays(free=True), rig.probe.arrays(), tap.record(os.path.basename(can_log)), wall, rig.last_ns / 1e9


def same_log(a, b):
    """The recorded log and the replay's are the same messages (the fields both have)."""
    keys = [k for k in a if k in b]
    return bool(keys) and all(len(a[k]) == len(b[k]) and np.array_equal(a[k], b[k], equal_nan=True) for k in keys)


def run(out_dir, cfg, can_log=None, log_path=None, truth_path=None, isam2=False, plot=True):
    if can_log is None:
        if log_path is None:
            raise BenchError("give --can-log, or --log with its can.log beside it")
        here = os.path.dirname(os.path.abspath(log_path))
        found = [os.path.join(here, n) for n in CAN_LOGS if os.path.exists(os.path.join(here, n))]
        if not found:
            raise BenchError(f"{log_path}: no {' or '.join(CAN_LOGS)} beside it -- the smoother needs the sensor "
                             f"stream (--can-log)")
        can_log = found[0]
    truth = metrics.load_truth(truth_path) if truth_path else None
    until = float(truth["t"][-1]) if truth is not None else None
    ekf_log, probe, record, jn_wall, span_s = replay(can_log, cfg, out_dir, until)
    rep = {"input": os.path.abspath(can_log), "duration_s": until if until is not None else span_s,
           "jn_replay_realtime_factor": span_s / jn_wall if jn_wall > 0 else float("inf")}
    if log_path:
        unit_log = matlog.load(log_path)
        rep["log_matches_replay"] = same_log(unit_log, ekf_log)
        ekf_log = unit_log
    return compare(out_dir, cfg, record.check(), ekf_log, probe, truth, rep, isam2=isam2, plot=plot)


def compare(out_dir, cfg, record, ekf_log, probe, truth, rep, isam2=False, plot=True, init_s=60.0):
    """The smoother on ``record`` (initial values: the EKF's output ``ekf_log``), both scored
    (``probe``: the EKF's covariance samples), ``rep`` completed and written as ``bench.json``,
    the plots.  ``init_s``: how long the record starts still (0: it starts moving)."""
    guide = smoother.guide_of(ekf_log)
    sm = smoother.Smoother(cfg, init_s=init_s)
    sol = sm.batch(record, guide)
    rep.update(smoother_keys("smoother_", sm, sol))
    sol_i = None
    if isam2:
        si = smoother.Smoother(cfg, init_s=init_s)
        sol_i = si.incremental(record, guide, forward_every=FORWARD_EVERY)
        rep.update(smoother_keys("isam2_", si, sol_i))
        rep["isam2_realtime_factor"] = record.duration_s / si.timing["solve_s"]
    rep.update(score(ekf_log, probe, sol, truth, sol_i, si.filtered if isam2 else None))
    with open(os.path.join(out_dir, "bench.json"), "w") as f:
        json.dump(rep, f, indent=1)
    if plot:
        plots.bench(ekf_log, sol, truth, os.path.join(out_dir, "bench_errors.png"), os.path.join(out_dir, "bench_ratio.png"))
    return rep


def smoother_keys(prefix, sm, sol):
    out = {prefix + k: v for k, v in sm.timing.items()}
    out[prefix + "latency_s"] = sm.latency_s
    out[prefix + "states"] = sm.counts["states"]
    if sol.mount is not None:
        out[prefix + "mount_deg"] = [float(np.degrees(x)) for x in sol.mount]
    return out


def score(ekf_log, probe, sol, truth, sol_i=None, sol_f=None):
    """The metrics of both against the truth, or against each other without one; ``sol_i``: the
    iSAM2 smoother's, ``sol_f``: its forward (filtered) estimates' -- the best a filter of the
    smoother's model reaches on these data, beside the EKF (``*_ratio_to_forward``)."""
    out = {}
    if truth is None:
        e = metrics.nav_errors(ekf_log, metrics.as_truth(sol.log()))
        out.update({"ekf_vs_smoother_" + k: v for k, v in metrics.report(None, None, errors=e).items()})
        return out
    e = metrics.nav_errors(ekf_log, truth)
    out.update(metrics.report(ekf_log, truth, errors=e))
    s = metrics.report(sol.log(), truth)
    out.update({"smoother_" + k: v for k, v in s.items()})
    if sol_i is not None:
        out.update({"isam2_" + k: v for k, v in metrics.report(sol_i.log(), truth).items()})
    if sol_f is not None:
        f = metrics.report(sol_f.log(), truth)
        out.update({"isam2_forward_" + k: v for k, v in f.items()})
    for k in ("pos_h_rmse_m", "yaw_rmse_deg"):
        out[k.split("_rmse")[0] + "_ratio"] = out[k] / s[k] if s[k] > 0 else float("inf")
        if sol_f is not None:
            out[k.split("_rmse")[0] + "_ratio_to_forward"] = out[k] / f[k] if f[k] > 0 else float("inf")
    if len(probe["t"]):
        vals, frac, _ = metrics.nees(probe, truth)
        out["nees_in_bounds_frac"], out["nees_mean"] = frac, float(vals.mean())
    if sol.P is not None:
        vals, frac, _ = metrics.nees(sol.nees_input(), truth)
        out["smoother_nees_in_bounds_frac"], out["smoother_nees_mean"] = frac, float(vals.mean())
    return out


def print_summary(rep, stream):
    how = ("the twin's EKF on the samples at %.0fx real time" % rep["ekf_realtime_factor"] if "ekf_realtime_factor" in rep
           else "the JN twin, replayed at %.0fx real time" % rep["jn_replay_realtime_factor"])
    stream.write("EKF (%s) against the GTSAM smoother (%.1f s, %d states)\n" % (
        how, rep["smoother_solve_s"], rep["smoother_states"]))
    if "log_matches_replay" in rep:
        stream.write("the recorded log %s the replay's output\n" % ("equals" if rep["log_matches_replay"] else "DIFFERS FROM"))
    rows = (("horizontal RMSE", "pos_h_rmse_m", "m"), ("vertical RMSE", "pos_v_rmse_m", "m"),
            ("velocity RMSE", "vel_rmse_mps", "m/s"), ("roll RMSE", "roll_rmse_deg", "deg"),
            ("pitch RMSE", "pitch_rmse_deg", "deg"), ("yaw RMSE", "yaw_rmse_deg", "deg"),
            ("max horizontal", "pos_h_max_m", "m"), ("NEES in 95 % band", "nees_in_bounds_frac", ""))
    if "pos_h_rmse_m" in rep:
        stream.write("%-20s %10s %10s %8s\n" % ("metric (t >= 90 s)", "EKF", "smoother", "ratio"))
        for label, k, unit in rows:
            a, b = rep.get(k), rep.get("smoother_" + k)
            if a is None or b is None:
                continue
            stream.write("%-20s %10.4f %10.4f %8.2f %s\n" % (label, a, b, a / b if b else float("inf"), unit))
        stream.write("goals: EKF horizontal <= 1.3x the smoother's (%.2f), yaw <= 1.5x (%.2f)\n" % (
            rep["pos_h_ratio"], rep["yaw_ratio"]))
        if "isam2_forward_pos_h_rmse_m" in rep:
            stream.write("iSAM2 %.0fx real time; its forward estimates (the data up to each state): horizontal %.4f m "
                         "(EKF / forward %.2f), yaw %.4f deg (%.2f)\n" % (
                             rep["isam2_realtime_factor"], rep["isam2_forward_pos_h_rmse_m"], rep["pos_h_ratio_to_forward"],
                             rep["isam2_forward_yaw_rmse_deg"], rep["yaw_ratio_to_forward"]))
    else:
        stream.write("no truth: EKF - smoother differences\n")
        for label, k, unit in rows[:7]:
            if "ekf_vs_smoother_" + k in rep:
                stream.write("%-20s %10.4f %s\n" % (label, rep["ekf_vs_smoother_" + k], unit))
    stream.write("smoother: GPS latency %.0f ms, mounting pitch/yaw %s deg\n" % (
        rep["smoother_latency_s"] * 1000, ", ".join("%.3f" % x for x in rep.get("smoother_mount_deg", []))))
