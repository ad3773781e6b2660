"""Truth log at 100 Hz (``truth.mat``), decimated from the 1 kHz chunks.

Keys (DESIGN.md 4): ``t`` [s], ``lat_deg``, ``lon_deg``, ``alt_m`` (ellipsoidal),
``vel_ned_mps`` (N x 3), ``roll_deg``, ``pitch_deg``, ``yaw_deg`` (0..360),
``dtheta_b_rad``, ``dvel_b_mps`` (N x 3 body increments over the interval
ending at ``t``; row 0 is zero), plus ``scenario`` (JSON metadata), ``seed``.
"""
import math

import numpy as np
import scipy.io


class TruthRecorder:
    def __init__(self, rate_hz=100):
        self.rate_hz = rate_hz
        self.parts = []

    def __call__(self, world, chunk):
        d = int(round(1.0 / (self.rate_hz * chunk.dt)))
        first = (-chunk.k0) % d            # node index of the first multiple of d
        if chunk.k0 > 0 and first == 0:
            first = d                       # node 0 was the previous chunk's last
        idx = np.arange(first, len(chunk.t), d)
        cum_th = np.vstack([np.zeros((1, 3)), np.cumsum(chunk.dtheta, axis=0)])
        cum_dv = np.vstack([np.zeros((1, 3)), np.cumsum(chunk.dvel, axis=0)])
        lo = np.maximum(idx - d, 0)
        dth, dv = cum_th[idx] - cum_th[lo], cum_dv[idx] - cum_dv[lo]
        # an interval that began in the previous chunk: add that chunk's part
        if self.parts and len(idx) and idx[0] < d:
            dth[0] += self._tail_th
            dv[0] += self._tail_dv
        last = idx[-1] if len(idx) else 0
        self._tail_th = cum_th[-1] - cum_th[last]
        self._tail_dv = cum_dv[-1] - cum_dv[last]
        self.parts.append(dict(t=chunk.t[idx], lat=chunk.lat[idx], lon=chunk.lon[idx], h=chunk.h[idx],
                               v=chunk.vel_n[idx], r=chunk.roll[idx], p=chunk.pitch[idx], y=chunk.yaw[idx],
                               dth=dth, dv=dv))

    def arrays(self):
        cat = {k: np.concatenate([p[k] for p in self.parts]) for k in self.parts[0]}
        deg = 180.0 / math.pi
        return {"t": cat["t"], "lat_deg": cat["lat"] * deg, "lon_deg": cat["lon"] * deg, "alt_m": cat["h"],
                "vel_ned_mps": cat["v"], "roll_deg": cat["r"] * deg, "pitch_deg": cat["p"] * deg,
                "yaw_deg": np.mod(cat["y"] * deg, 360.0), "dtheta_b_rad": cat["dth"], "dvel_b_mps": cat["dv"]}

    def save(self, path, extra=None):
        d = self.arrays()
        if extra:
            d.update(extra)
        scipy.io.savemat(path, d, do_compression=True, oned_as="column")
        return d
