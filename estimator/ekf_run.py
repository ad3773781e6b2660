"""The twin's own EKF on a sensor record: ``mcu_twin.nav.ekf`` fed with samples, not CAN frames.

Other people's data (``tools.imports``: KF-GINS text, CSV) has no JSD and no CAN, so the JN's
wiring (``mcu_twin.units.jn``) does not apply; its filter does, unchanged: the same ``Ekf`` and
``EkfParams`` from the unit configuration, started from the JN's own static alignment
(``nav.align``, over ``align_s`` of still data) or from a given attitude (``init_att``: data
that starts moving), predicted with every IMU sample, the GPS fixes fused at the filter's
covariance steps at their epoch (receipt - the filter's latency estimate), as ``nav.aiding.gps``
does.  Returns the output (``tools.matlog`` field names, ``output_hz``) and the filter's own
state and covariance once a second (``hil.rigs.probe``'s arrays, for NEES).
"""
import math

import numpy as np

from mcu_twin.nav import earth
from mcu_twin.nav.align import Align
from mcu_twin.nav.attitude import quat_from_euler, quat_to_dcm
from mcu_twin.nav.ekf import CEP_TO_SIGMA, Ekf, EkfParams
from mcu_twin.nav.mechanisation import IA, IP

DEG = math.pi / 180.0
G0 = 9.80665
N9 = 9


def run(rec, cfg, init_att=None, init_vel=(0.0, 0.0, 0.0), align_s=60.0, output_hz=10.0):
    ti, gyr, acc = rec.imu["t"], rec.imu["gyr"], rec.imu["acc"]
    gps = rec.gps
    f = Ekf(EkfParams(cfg))
    if init_att is None:                         # the JN's static alignment
        a = Align(cfg.get("gyro", "turn_on_bias_deg_h") / 3600.0, 0.0)
        i0 = 0
        while i0 < len(ti) and ti[i0] - ti[0] < align_s:
            a.add(acc[i0] / G0, gyr[i0] / DEG, None)
            i0 += 1
        use = gps["t_rx"] <= ti[i0 - 1] if i0 else gps["t_rx"] <= ti[0]
        use = use if use.any() else np.arange(len(gps["t_rx"])) == 0
        lat, lon, h = (float(np.mean(gps[k][use])) for k in ("lat", "lon", "h"))     # [rad], [m]
        a.solve(lat, cfg.get("site", "declination_deg") * DEG)
        roll, pitch, yaw = a.roll, a.pitch, a.yaw
        bg = [b * DEG for b in a.gyro_bias]
        sig_att = (max(a.sigma_roll, 2e-5), max(a.sigma_pitch, 2e-5), a.sigma_yaw)
        vel0 = (0.0, 0.0, 0.0)
    else:                                        # a given attitude at the first fix
        i0 = int(np.searchsorted(ti, gps["t_rx"][0]))
        lat, lon, h = (float(gps[k][0]) for k in ("lat", "lon", "h"))
        roll, pitch, yaw = (x * DEG for x in init_att)
        bg = [0.0, 0.0, 0.0]
        sig_att = (0.1 * DEG, 0.1 * DEG, 1.0 * DEG)
        vel0 = tuple(init_vel)
    if i0 >= len(ti):
        raise ValueError("the IMU record ends before the filter can start (%.1f s of data)" % (ti[-1] - ti[0]))
    # the fixes are of the antenna: the IMU is the lever arm away from it
    c = quat_to_dcm(quat_from_euler(roll, pitch, yaw))
    lv = cfg.get("install", "gps_antenna_m")
    ln = [c[i][0] * lv[0] + c[i][1] * lv[1] + c[i][2] * lv[2] for i in range(3)]
    rm, rn = earth.radii(lat)
    lat, lon, h = lat - ln[0] / (rm + h), lon - ln[1] / ((rn + h) * math.cos(lat)), h + ln[2]
    s = cfg.get("gps", "cep_m") * CEP_TO_SIGMA
    f.init(float(ti[i0]), lat, lon, h, roll, pitch, yaw, bg, (s, s, 2.0 * s), 0.05 if init_att is None else 0.5, sig_att)
    if init_att is not None:
        f.nav.v[0], f.nav.v[1], f.nav.v[2] = vel0
    vel = {float(t): (vn, ve) for t, vn, ve in zip(rec.vel["t_rx"], rec.vel["vn"], rec.vel["ve"])}
    fix_t, fix = gps["t_rx"], (gps["lat"], gps["lon"], gps["h"])
    j = int(np.searchsorted(fix_t, ti[i0], side="right"))
    dt_fix = float(np.median(np.diff(fix_t))) if len(fix_t) > 1 else 1.0
    out_dt, cov_dt = 1.0 / output_hz, 1.0
    t_out, t_cov = float(ti[i0]), float(ti[i0])
    rows, probe = [], []
    nav = f.nav
    for i in range(i0 + 1, len(ti)):
        t = float(ti[i])
        w = (float(gyr[i][0]), float(gyr[i][1]), float(gyr[i][2]))
        f.predict(t, w, (float(acc[i][0]), float(acc[i][1]), float(acc[i][2])))
        if f.at_step():
            while j < len(fix_t) and fix_t[j] <= t:
                t_fix = float(fix_t[j]) - f.gps_latency
                f.update_gps(t_fix, float(fix[0][j]), float(fix[1][j]), float(fix[2][j]), dt_fix)
                m = vel.get(float(fix_t[j]))
                if m is not None:
                    bg_ = nav.bg
                    f.update_velocity(t_fix, m[0], m[1], (w[0] - bg_[0], w[1] - bg_[1], w[2] - bg_[2]))
                j += 1
        if t >= t_out:
            t_out += out_dt
            r, p_, y = nav.euler()
            rows.append((t * 1000.0, nav.lat / DEG, nav.lon / DEG, nav.h, nav.v[0], nav.v[1], nav.v[2],
                         r / DEG, p_ / DEG, y / DEG % 360.0,
                         f.sigma(IP), f.sigma(IP + 1), f.sigma(IP + 2), f.sigma(IA) / DEG, f.sigma(IA + 1) / DEG,
                         f.sigma(IA + 2) / DEG))
        if t >= t_cov:
            t_cov += cov_dt
            P = np.frombuffer(f.covariance(), dtype=np.float32).reshape(-1, int(round(len(f.covariance()) ** 0.5)))
            probe.append((t, nav.lat, nav.lon, nav.h, list(nav.v), list(nav.q), P[:N9, :N9].astype(float)))
    names = ("time[ms]", "LAT[deg]", "LON[deg]", "ALT[m]", "SPEEDx[m/s]", "SPEEDy[m/s]", "SPEEDz[m/s]",
             "ROLL[deg]", "PITCH[deg]", "YAW[deg]", "STD_N[m]", "STD_E[m]", "STD_D[m]", "STD_ROLL[deg]",
             "STD_PITCH[deg]", "STD_YAW[deg]")
    arr = np.array(rows, dtype=float).reshape(-1, len(names))
    log = {n: arr[:, k] for k, n in enumerate(names)}
    pr = {"t": np.array([x[0] for x in probe]), "lat": np.array([x[1] for x in probe]),
          "lon": np.array([x[2] for x in probe]), "h": np.array([x[3] for x in probe]),
          "vel_ned": np.array([x[4] for x in probe]).reshape(-1, 3), "q_nb": np.array([x[5] for x in probe]).reshape(-1, 4),
          "P": np.array([x[6] for x in probe]).reshape(-1, N9, N9)}
    return log, pr, {"gps_updates": f.gps_updates, "speed_updates": f.speed_updates, "rejected": f.rejected}


