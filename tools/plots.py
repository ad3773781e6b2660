"""Demo plots: track, errors with the filter's 3-sigma bounds, heading sources (thesis Fig. 48)."""
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt   # noqa: E402
import numpy as np                # noqa: E402

from estimator import metrics    # noqa: E402
from mcu_twin.nav import earth    # noqa: E402


def track(log, truth, path):
    lat0, lon0 = truth["lat_deg"][0], truth["lon_deg"][0]
    k = 111320.0
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot((truth["lon_deg"] - lon0) * k * math.cos(math.radians(lat0)), (truth["lat_deg"] - lat0) * k,
            "k-", lw=2, label="truth")
    ax.plot((log["LON[deg]"] - lon0) * k * math.cos(math.radians(lat0)), (log["LAT[deg]"] - lat0) * k,
            "r-", lw=0.8, label="TG-INS (JN output)")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.axis("equal")
    ax.legend()
    ax.set_title("Track")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def errors(log, truth, path):
    e = metrics.nav_errors(log, truth)
    t = e["t"]
    rows = [("north [m]", e["n"], "STD_N[m]"), ("east [m]", e["e"], "STD_E[m]"), ("down [m]", e["d"], "STD_D[m]"),
            ("roll [deg]", e["roll"], "STD_ROLL[deg]"), ("pitch [deg]", e["pitch"], "STD_PITCH[deg]"),
            ("yaw [deg]", e["yaw"], "STD_YAW[deg]")]
    fig, axs = plt.subplots(len(rows), 1, figsize=(9, 12), sharex=True)
    for ax, (label, err, std) in zip(axs, rows):
        ax.plot(t, err, "b-", lw=0.7, label="error")
        if std in log:
            ax.plot(t, 3 * log[std], "r--", lw=0.7, label="3 sigma")
            ax.plot(t, -3 * log[std], "r--", lw=0.7)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axs[0].legend(loc="upper right")
    axs[-1].set_xlabel("time [s]")
    fig.suptitle("Navigation errors against truth, with the filter's 3-sigma bounds")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def headings(log, truth, path):
    """Heading sources: navigation, magnetometer, gyro integration, GPS course (thesis Fig. 48)."""
    t = np.asarray(log["time[ms]"], dtype=float) / 1000.0
    nav = np.asarray(log["YAW[deg]"])
    start = np.argmax(nav != 0.0)
    roll, pitch = np.radians(log["ROLL[deg]"]), np.radians(log["PITCH[deg]"])
    lat = math.radians(truth["lat_deg"][0])
    rate = (np.radians(log["GYRy[deg/s]"]) * np.sin(roll) + np.radians(log["GYRz[deg/s]"]) * np.cos(roll)) \
        / np.cos(pitch) + earth.OMEGA_E * math.sin(lat)          # minus the Earth rate's vertical part
    gyro = np.full_like(nav, np.nan)
    gyro[start:] = nav[start] + np.degrees(np.concatenate([[0.0], np.cumsum(rate[start + 1:] * np.diff(t[start:]))]))
    fig, ax = plt.subplots(figsize=(10, 5))
    ax.plot(truth["t"], truth["yaw_deg"], "k-", lw=2, label="truth")
    ax.plot(t, nav, "r-", lw=0.8, label="navigation (EKF)")
    if "MAG_HEADING[deg]" in log:
        ax.plot(t, log["MAG_HEADING[deg]"], "g.", ms=1, label="magnetometer")
        ax.plot(t, log["GPS_COURSE[deg]"], "m.", ms=1, label="GPS course")
    ax.plot(t, gyro % 360.0, "b-", lw=0.8, label="gyro integration")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("heading [deg]")
    ax.legend()
    ax.set_title("Heading sources")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def bench(ekf_log, sol, truth, path_errors, path_ratio):
    """``tgins bench``: the EKF's and the smoother's errors with their 3-sigma envelopes (the EKF's
    from its standard deviations, the smoother's from its marginals), and the EKF/smoother ratio
    of the horizontal error over time (60 s RMS windows).  Without a truth: their difference."""
    ref = truth if truth is not None else metrics.as_truth(sol.log())
    ee = metrics.nav_errors(ekf_log, ref)
    es = metrics.nav_errors(sol.log(), ref)
    rows = [("north [m]", "n", "STD_N[m]", 0), ("east [m]", "e", "STD_E[m]", 1), ("down [m]", "d", "STD_D[m]", 2),
            ("yaw [deg]", "yaw", "STD_YAW[deg]", 8)]
    fig, axs = plt.subplots(len(rows), 1, figsize=(10, 10), sharex=True)
    for ax, (label, k, std, i) in zip(axs, rows):
        ax.plot(ee["t"], ee[k], "b-", lw=0.6, label="EKF")
        if std in ekf_log:
            ax.plot(ee["t"], 3 * ekf_log[std], "b:", lw=0.6, label="EKF 3 sigma")
            ax.plot(ee["t"], -3 * ekf_log[std], "b:", lw=0.6)
        if truth is not None:
            ax.plot(es["t"], es[k], "r-", lw=0.6, label="smoother")
            if sol.P is not None:
                sg = 3 * np.sqrt(sol.P[:, i, i]) * (180.0 / math.pi if i >= 6 else 1.0)
                ax.plot(sol.t_P, sg, "r:", lw=0.6, label="smoother 3 sigma")
                ax.plot(sol.t_P, -sg, "r:", lw=0.6)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        scored = ee["t"] >= metrics.T_FROM                    # the scale of the scored span, not the start's
        lim = [np.max(np.abs(ee[k][scored]))] if scored.any() else []
        if std in ekf_log and scored.any():
            lim.append(3 * np.max(np.asarray(ekf_log[std])[scored]))
        if lim and max(lim) > 0:
            ax.set_ylim(-1.2 * max(lim), 1.2 * max(lim))
    axs[0].legend(loc="upper right", fontsize=7)
    axs[-1].set_xlabel("time [s]")
    fig.suptitle("Errors against truth" if truth is not None else "EKF - smoother")
    fig.savefig(path_errors, dpi=100, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 4))
    if truth is not None:
        t = np.arange(max(ee["t"][0], es["t"][0]), min(ee["t"][-1], es["t"][-1]), 1.0)
        he = np.interp(t, ee["t"], np.hypot(ee["n"], ee["e"]))
        hs = np.interp(t, es["t"], np.hypot(es["n"], es["e"]))
        w = np.ones(60) / 60.0
        ratio = np.sqrt(np.convolve(he ** 2, w, "same") / np.maximum(np.convolve(hs ** 2, w, "same"), 1e-12))
        ax.plot(t, ratio, "k-", lw=0.8)
        ax.axhline(1.3, color="r", ls="--", lw=0.8, label="goal 1.3")
        ax.set_ylabel("EKF / smoother, horizontal (60 s RMS)")
        ax.legend()
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    fig.savefig(path_ratio, dpi=100, bbox_inches="tight")
    plt.close(fig)


def allan(results, path):
    """Allan deviation of each analysed signal (log-log, the points' 1-sigma bands), the fitted
    model and its terms (SPEC 4.3); one panel per unit."""
    from estimator import allan as av
    units = sorted({r["unit"] for r in results.values()})
    fig, axes = plt.subplots(1, len(units), figsize=(6.5 * len(units), 5), squeeze=False)
    for ax, unit in zip(axes[0], units):
        for name, r in results.items():
            if r["unit"] != unit:
                continue
            tau, s, e = (np.array(r[k]) for k in ("tau_s", "adev", "adev_rel_err"))
            line = ax.errorbar(tau, s, yerr=s * e, fmt="o", ms=3, capsize=2, label=name)[0]
            fit, parts = av.model(tau, r)
            ax.plot(tau, fit, "-", color=line.get_color(), lw=1)
            for t, y in parts.items():
                if r[t] > 0:
                    ax.plot(tau, y, ":", color=line.get_color(), lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel("tau [s]")
        ax.set_ylabel("Allan deviation [%s]" % (unit or "input units"))
        ax.legend(fontsize=8)
        ax.set_title("Allan deviation (points, 1-sigma), fit (line) and its terms (dotted)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
