"""Make the tiny example dataset of ``examples/kfgins/`` in KF-GINS's text formats (issue 13).

From a simulated drive's truth (``tgins simulate --duration 180 --out DIR``: 60 s still, then
driving; ``truth.mat`` has the IMU's true increments): a tactical-grade IMU's errors added
(white noise at the unit configuration's ARW/VRW, a constant bias drawn once), GNSS fixes at
1 Hz of an antenna on a lever arm with RTK-like noise, and the truth as a ``.nav`` reference.

    python examples/make_kfgins_example.py DIR examples/kfgins
"""
import gzip
import math
import os
import sys

import numpy as np
import scipy.io
from scipy.spatial.transform import Rotation

ARW = 0.0667 * math.pi / 180 / 60         # [rad/sqrt(s)]
VRW = 0.012671 / 60                        # [m/s/sqrt(s)]
LEVER = np.array([0.5, -0.1, -1.0])        # [m] antenna from the IMU, FRD
GNSS_STD = (0.02, 0.02, 0.04)              # [m] N, E, D
T_WEEK0 = 356400.0                         # [s] a GPS time of week for the first sample


def main(src, dst):
    m = scipy.io.loadmat(os.path.join(src, "truth.mat"))
    t = m["t"].ravel()
    dth, dv = m["dtheta_b_rad"], m["dvel_b_mps"]
    rng = np.random.default_rng(2015)
    dt = np.diff(t, prepend=t[0] - 0.01)
    bg = rng.normal(0.0, 1.0 * math.pi / 180 / 3600, 3)      # 1 deg/h
    ba = rng.normal(0.0, 150e-6 * 9.80665, 3)               # 150 ug
    dth = dth + bg * dt[:, None] + rng.normal(0.0, 1.0, dth.shape) * ARW * np.sqrt(dt)[:, None]
    dv = dv + ba * dt[:, None] + rng.normal(0.0, 1.0, dv.shape) * VRW * np.sqrt(dt)[:, None]
    os.makedirs(dst, exist_ok=True)
    tw = t + T_WEEK0
    with gzip.open(os.path.join(dst, "imu.txt.gz"), "wt") as f:
        f.write("% TG-INS example: KF-GINS IMU text, t [s of GPS week], dtheta x y z [rad], dv x y z [m/s], FRD\n")
        for k in range(1, len(t)):
            f.write("%.3f %.6e %.6e %.6e %.6e %.6e %.6e\n" % ((tw[k],) + tuple(dth[k]) + tuple(dv[k])))
    lat, lon, h = np.radians(m["lat_deg"].ravel()), np.radians(m["lon_deg"].ravel()), m["alt_m"].ravel()
    rot = Rotation.from_euler("ZYX", np.stack([m["yaw_deg"].ravel(), m["pitch_deg"].ravel(),
                                               m["roll_deg"].ravel()], axis=1), degrees=True)
    lev = rot.apply(LEVER)                                  # NED
    a, e2 = 6378137.0, 6.69437999014e-3
    s = np.sin(lat)
    rn = a / np.sqrt(1 - e2 * s * s)
    rm = rn * (1 - e2) / (1 - e2 * s * s)
    with open(os.path.join(dst, "gnss.txt"), "w") as f:
        f.write("# TG-INS example: KF-GINS GNSS text, t [s], lat [deg], lon [deg], h [m], std N E D [m]\n")
        for k in range(100, len(t), 100):
            n = lev[k] + rng.normal(0.0, 1.0, 3) * GNSS_STD
            la = lat[k] + n[0] / (rm[k] + h[k])
            lo = lon[k] + n[1] / ((rn[k] + h[k]) * math.cos(lat[k]))
            f.write("%.3f %.9f %.9f %.4f %.3f %.3f %.3f\n" % ((tw[k], math.degrees(la), math.degrees(lo), h[k] - n[2])
                                                             + GNSS_STD))
    with open(os.path.join(dst, "truth.nav"), "w") as f:
        vel = m["vel_ned_mps"]
        for k in range(0, len(t), 10):
            f.write("0 %.3f %.9f %.9f %.4f %.4f %.4f %.4f %.5f %.5f %.5f\n" % (
                tw[k], m["lat_deg"].ravel()[k], m["lon_deg"].ravel()[k], h[k], vel[k, 0], vel[k, 1], vel[k, 2],
                m["roll_deg"].ravel()[k], m["pitch_deg"].ravel()[k], m["yaw_deg"].ravel()[k] % 360.0))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
