"""Truth trajectory on WGS-84 that obeys the strapdown equations.

A scenario's motion is a list of segments.  Each segment changes some of the
vehicle's kinematic variables smoothly (raised-cosine ramps, so rates are
continuous):

* ``static(T)`` / ``cruise(T)`` -- nothing changes (speed held).
* ``accelerate(T, dv)``  -- speed changes by ``dv`` [m/s]; acceleration A*w(t).
* ``turn(T, angle)``     -- course changes by ``angle`` [deg]; rate R*w(t).
* ``climb(T, angle)``    -- path angle moves to ``angle`` [deg] (smoothstep).
* ``rotate(T, roll, pitch, yaw)`` -- attitude offsets move to the given [deg]
  (smoothstep); for tumble tables at zero speed.

Velocity is along the path: v_n = s [cos g cos c, cos g sin c, -sin g]
(s speed, c course, g path angle); attitude is roll = phi, pitch = g + theta_o,
yaw = c + psi_o.  Everything but position is analytic in time.  Position is
integrated on a 0.5 ms grid (trapezoid; lat iterated for the radii).  From
the state the generator computes, at every node,

    f_n  = dv_n/dt + (2 w_ie + w_en) x v_n - g_n        (specific force)
    w_ib_b = w_nb_b + C_bn (w_ie + w_en)                (body rate)

with WGS-84 normal gravity, Earth rate and transport rate, and integrates
them over each 1 ms by Simpson's rule into the increments dtheta_b, dvel_b, so
a perfect strapdown integration of the increments reproduces the truth.
"""
import math

import numpy as np

from mcu_twin.nav import earth

DEG = math.pi / 180.0
S0_MPS = 0.5       # [m/s] below this speed the path's curvature fades (``sideslip_yaw``)


class Segment:
    """One piece of motion: ``kind`` in KINDS, duration ``T`` [s], parameters."""

    KINDS = ("static", "cruise", "accelerate", "turn", "climb", "rotate")

    def __init__(self, kind, T, value=0.0, roll=0.0, pitch=0.0, yaw=0.0, ramp_s=1.5):
        if kind not in self.KINDS:
            raise ValueError(f"unknown segment kind {kind!r}")
        if not T > 0:
            raise ValueError("segment duration must be > 0")
        self.kind, self.T, self.value = kind, float(T), float(value)
        self.target_att = (roll * DEG, pitch * DEG, yaw * DEG)
        self.ramp = min(ramp_s, self.T / 2.0)

    def to_dict(self):
        d = {"kind": self.kind, "T": self.T, "value": self.value}
        if self.kind == "rotate":
            d["att_deg"] = [a / DEG for a in self.target_att]
        return d


def _window(tau, T, Tr):
    """Ramp-flat-ramp window w in [0, 1] and its integral W, at local times tau."""
    tau = np.clip(tau, 0.0, T)
    w = np.ones_like(tau)
    W = np.empty_like(tau)
    k = math.pi / Tr
    a = tau < Tr
    w[a] = 0.5 * (1.0 - np.cos(k * tau[a]))
    W[a] = 0.5 * tau[a] - np.sin(k * tau[a]) / (2.0 * k)
    m = (tau >= Tr) & (tau <= T - Tr)
    W[m] = 0.5 * Tr + (tau[m] - Tr)
    b = tau > T - Tr
    r = T - tau[b]
    w[b] = 0.5 * (1.0 - np.cos(k * r))
    W[b] = (T - Tr) - (0.5 * r - np.sin(k * r) / (2.0 * k))
    return w, W


def _window_rate(tau, T, Tr):
    """dw/dtau of ``_window`` at local times tau."""
    k = math.pi / Tr
    d = np.zeros_like(tau)
    a = (tau > 0.0) & (tau < Tr)
    d[a] = 0.5 * k * np.sin(k * tau[a])
    b = (tau > T - Tr) & (tau < T)
    d[b] = -0.5 * k * np.sin(k * (T - tau[b]))
    return d


def _smoothstep(tau, T):
    """S(tau) from 0 to 1 over T (raised cosine) and dS/dtau."""
    x = np.clip(tau / T, 0.0, 1.0)
    inside = (tau > 0) & (tau < T)
    return 0.5 * (1.0 - np.cos(math.pi * x)), np.where(inside, 0.5 * math.pi / T * np.sin(math.pi * x), 0.0)


# kinematic variables: speed s, course c, path angle g, roll phi, pitch offset th, yaw offset ps
_VARS = ("s", "c", "g", "phi", "th", "ps")


class Trajectory:
    """Segments + start point -> truth at any time, in chunks."""

    def __init__(self, segments, lat0_deg, lon0_deg, h0, yaw0_deg=0.0, speed0=0.0, body=None):
        self.segments = list(segments)
        self.body = body            # ``BodyMotion`` on top of the path (suspension, vibration, mounting), or None
        self.lat0, self.lon0, self.h0 = lat0_deg * DEG, lon0_deg * DEG, float(h0)
        self.t_start = np.zeros(len(self.segments))
        self.start_state = []
        st = {"s": float(speed0), "c": yaw0_deg * DEG, "g": 0.0, "phi": 0.0, "th": 0.0, "ps": 0.0}
        t = 0.0
        for i, seg in enumerate(self.segments):
            self.t_start[i] = t
            self.start_state.append(dict(st))
            end = self._eval_segment(i, np.array([seg.T]))
            for v in _VARS:
                st[v] = float(end[v][0])
            t += seg.T
        self.duration = t
        self.end_state = st

    # -- kinematics ---------------------------------------------------------
    def _eval_segment(self, i, tau):
        seg, st = self.segments[i], self.start_state[i]
        out = {v: np.full_like(tau, st[v]) for v in _VARS}
        out.update({v + "_dot": np.zeros_like(tau) for v in _VARS})
        out["s_ddot"] = np.zeros_like(tau)
        out["c_ddot"] = np.zeros_like(tau)
        if seg.kind == "accelerate":
            w, W = _window(tau, seg.T, seg.ramp)
            A = seg.value / (seg.T - seg.ramp)
            out["s"] = st["s"] + A * W
            out["s_dot"] = A * w
            out["s_ddot"] = A * _window_rate(tau, seg.T, seg.ramp)
        elif seg.kind == "turn":
            w, W = _window(tau, seg.T, seg.ramp)
            R = seg.value * DEG / (seg.T - seg.ramp)
            out["c"] = st["c"] + R * W
            out["c_dot"] = R * w
            out["c_ddot"] = R * _window_rate(tau, seg.T, seg.ramp)
        elif seg.kind == "climb":
            S, dS = _smoothstep(tau, seg.T)
            d = seg.value * DEG - st["g"]
            out["g"] = st["g"] + d * S
            out["g_dot"] = d * dS
        elif seg.kind == "rotate":
            S, dS = _smoothstep(tau, seg.T)
            for v, target in zip(("phi", "th", "ps"), seg.target_att):
                d = target - st[v]
                out[v] = st[v] + d * S
                out[v + "_dot"] = d * dS
        return out

    def kinematics(self, t):
        """Analytic state at times ``t`` [s] (array): dict of arrays (see _VARS)."""
        t = np.asarray(t, dtype=float)
        idx = np.clip(np.searchsorted(self.t_start, t, side="right") - 1, 0, len(self.segments) - 1)
        out = {k: np.empty_like(t) for k in list(_VARS) + [v + "_dot" for v in _VARS] + ["s_ddot", "c_ddot"]}
        for i in np.unique(idx):
            sel = idx == i
            tau = t[sel] - self.t_start[i]
            if i == len(self.segments) - 1:
                tau = np.minimum(tau, self.segments[i].T)
            seg_out = self._eval_segment(i, np.maximum(tau, 0.0))
            for k in out:
                out[k][sel] = seg_out[k]
        return out

    # -- chunks ---------------------------------------------------------------
    def chunks(self, duration, chunk_s=10.0, dt=0.001):
        """Yield ``TruthChunk``s at 1/dt covering [0, duration]; state carries across."""
        cur = self.cursor(dt)
        steps = int(round(chunk_s / dt))
        n_total = int(round(duration / dt))
        while cur.k < n_total:
            yield cur.advance_to(min(n_total, cur.k + steps))

    def cursor(self, dt=0.001):
        """A resumable producer of consecutive chunks (``TrajectoryCursor``)."""
        return TrajectoryCursor(self, dt)

    def chunk(self, k0, k1, dt, pos0):
        hstep = dt / 2.0
        j = np.arange(2 * k0, 2 * k1 + 1)
        t = j * hstep
        kin = self.kinematics(t)
        if self.body is not None:
            self.body.add(t, kin)
        s, c, g = kin["s"], kin["c"], kin["g"]
        cg, sg, cc, sc = np.cos(g), np.sin(g), np.cos(c), np.sin(c)
        u = np.stack([cg * cc, cg * sc, -sg], axis=1)
        v = s[:, None] * u
        du_dc = np.stack([-cg * sc, cg * cc, np.zeros_like(c)], axis=1)
        du_dg = np.stack([-sg * cc, -sg * sc, -cg], axis=1)
        dv = kin["s_dot"][:, None] * u + s[:, None] * (du_dc * kin["c_dot"][:, None] + du_dg * kin["g_dot"][:, None])
        if "v_vib" in kin:                      # linear vibration of the unit (NED), tiny displacements
            v = v + kin["v_vib"]
            dv = dv + kin["a_vib"]

        # position: h first (independent of lat), then lat iterated, then lon
        lat0, lon0, h0 = pos0
        h = h0 + _cumtrapz(-v[:, 2], hstep)
        lat = np.full_like(t, lat0)
        for _ in range(3):
            rm, rn = radii_np(lat)
            lat = lat0 + _cumtrapz(v[:, 0] / (rm + h), hstep)
        rm, rn = radii_np(lat)
        lon = lon0 + _cumtrapz(v[:, 1] / ((rn + h) * np.cos(lat)), hstep)

        roll, pitch, yaw = kin["phi"], g + kin["th"], c + kin["ps"]
        roll_d, pitch_d, yaw_d = kin["phi_dot"], kin["g_dot"] + kin["th_dot"], kin["c_dot"] + kin["ps_dot"]
        c_nb = dcm_from_euler(roll, pitch, yaw)
        sr, cr, sp, cp = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
        w_nb_b = np.stack([roll_d - yaw_d * sp,
                           pitch_d * cr + yaw_d * cp * sr,
                           -pitch_d * sr + yaw_d * cp * cr], axis=1)
        w_ie = np.stack([earth.OMEGA_E * np.cos(lat), np.zeros_like(lat), -earth.OMEGA_E * np.sin(lat)], axis=1)
        w_en = np.stack([v[:, 1] / (rn + h), -v[:, 0] / (rm + h), -v[:, 1] * np.tan(lat) / (rn + h)], axis=1)
        g_n = np.zeros_like(v)
        g_n[:, 2] = gravity_np(lat, h)
        f_n = dv + np.cross(2.0 * w_ie + w_en, v) - g_n
        f_b = np.einsum("nji,nj->ni", c_nb, f_n)                # C_bn = C_nb^T
        w_ib_b = w_nb_b + np.einsum("nji,nj->ni", c_nb, w_ie + w_en)

        e = slice(0, None, 2)   # 1 kHz nodes
        dtheta = (hstep / 3.0) * (w_ib_b[0:-2:2] + 4.0 * w_ib_b[1:-1:2] + w_ib_b[2::2])
        dvel = (hstep / 3.0) * (f_b[0:-2:2] + 4.0 * f_b[1:-1:2] + f_b[2::2])
        return TruthChunk(k0, dt, t[e], lat[e], lon[e], h[e], v[e], roll[e], pitch[e], yaw[e],
                          c_nb[e], w_ib_b[e], f_b[e], dtheta, dvel)


class BodyMotion:
    """What a car body adds to the path's attitude: suspension roll and pitch from the lateral and
    longitudinal accelerations, sideslip (the velocity at the IMU turned from the body's axis in a
    turn), the body's road-excited oscillation (growing with speed), engine
    and road vibration (sums of sinusoids, tens of Hz: rates and specific force the 51-tap FIR and
    the decimation must handle; their frequencies wander as the engine speed and the road do --
    exactly constant integer-Hz lines would phase-lock with the JSD's 1 Hz temperature reading and
    rectify into a steady accelerometer bias no car gives), and a constant IMU-to-vehicle mounting
    misalignment.  All analytic
    in time (angles and their rates exactly), so the truth still obeys the strapdown equations.

    ``params``: ``scenarios.VehicleParams``; ``mount_rad``: (roll, pitch, yaw) offsets [rad]."""

    def __init__(self, params, mount_rad=(0.0, 0.0, 0.0)):
        self.p = params
        self.mount = mount_rad
        # deterministic phases: each vibration line its own, per axis (the car, not the unit)
        self.phases = [[(0.61803398875 * (7 * i + 3 * ax + 1)) % 1.0 * 2 * math.pi for ax in range(6)]
                       for i in range(len(params.vibration))]

    def add(self, t, kin):
        p = self.p
        s, sd, sdd, cd, cdd = kin["s"], kin["s_dot"], kin["s_ddot"], kin["c_dot"], kin["c_ddot"]
        lat_a, lat_ad = s * cd, sd * cd + s * cdd          # lateral acceleration [m/s^2] and its rate
        roll = -p.roll_per_lat_acc_deg * DEG * lat_a       # the body leans out of the turn
        roll_d = -p.roll_per_lat_acc_deg * DEG * lat_ad
        pitch = p.pitch_per_lon_acc_deg * DEG * sd         # squat when accelerating, dive when braking
        pitch_d = p.pitch_per_lon_acc_deg * DEG * sdd
        yaw, yaw_d = sideslip_yaw(p, s, sd, cd, cdd)
        if any(p.body_osc_deg):
            q = s / (s + p.body_osc_speed_mps)                # road excitation grows with speed
            qd = p.body_osc_speed_mps / (s + p.body_osc_speed_mps) ** 2 * sd
            for k, (amp, f, ph) in enumerate(((p.body_osc_deg[0], p.body_osc_hz[0], 0.3),
                                              (p.body_osc_deg[1], p.body_osc_hz[1], 1.7))):
                w = 2 * math.pi * f
                sn, cs = np.sin(w * t + ph), np.cos(w * t + ph)
                a = amp * DEG
                if k == 0:
                    roll, roll_d = roll + a * q * sn, roll_d + a * (qd * sn + q * w * cs)
                else:
                    pitch, pitch_d = pitch + a * q * sn, pitch_d + a * (qd * sn + q * w * cs)
        v_vib = np.zeros((len(t), 3))
        a_vib = np.zeros((len(t), 3))
        ang, ang_d = [roll, pitch, yaw], [roll_d, pitch_d, yaw_d]
        depth, period = p.vibration_fm
        for i, (f, rate_dps, acc) in enumerate(p.vibration):
            w = 2 * math.pi * f
            # the line's frequency wanders: w (1 + depth sin(2 pi t / T_i + psi_i)), T_i around
            # ``period``; the phase is its integral, so angles and velocities stay exact derivatives
            tm, psi = period * (0.8 + 0.4 * ((0.38196601125 * (i + 1)) % 1.0)), 2.3 * i
            wm = 2 * math.pi / tm
            phase = w * (t - depth / wm * np.cos(wm * t + psi))
            rate = 1.0 + depth * np.sin(wm * t + psi)                  # d(phase)/dt / w
            for ax in range(3):
                ph = self.phases[i][ax]
                a = rate_dps[ax] * DEG
                ang[ax] = ang[ax] + a / w * np.sin(phase + ph)
                ang_d[ax] = ang_d[ax] + a * rate * np.cos(phase + ph)
                ph = self.phases[i][3 + ax]
                v_vib[:, ax] += -acc[ax] / w * np.cos(phase + ph)
                a_vib[:, ax] += acc[ax] * rate * np.sin(phase + ph)
        for name, a, ad, m in zip(("phi", "th", "ps"), ang, ang_d, self.mount):
            kin[name] = kin[name] + a + m
            kin[name + "_dot"] = kin[name + "_dot"] + ad
        if p.vibration:
            kin["v_vib"], kin["a_vib"] = v_vib, a_vib


def sideslip_yaw(p, s, sd, cd, cdd):
    """The body's heading less the path's course at the IMU [rad], and its rate [rad/s], in a turn
    (bicycle model, steady state; docs/simulation.md): the rear tyres slip outward by
    ``slip_per_lat_acc_deg`` per m/s^2 of lateral acceleration ``a = s c'`` (the nose points into
    the turn), and the IMU, ``rear_axle_m`` ahead of the rear axle, moves along a path of its own
    that is turned into the turn by ``atan(l k)`` from the body's axis (``k = c' / s``, the path's
    curvature): ``psi = K a - atan(l k)``.  The two cancel at ``s = sqrt(l / K)`` (~14 m/s for the
    realistic car); slower, the IMU's velocity points into the turn, faster out of it.  The
    curvature is taken as ``c' s / (s^2 + s0^2)`` (``S0_MPS``): a car does not turn on the spot, and
    the angle stays analytic at a standstill."""
    K, l = p.slip_per_lat_acc_deg * DEG, p.rear_axle_m
    a, ad = s * cd, sd * cd + s * cdd
    yaw, yaw_d = K * a, K * ad
    if l:
        q = s * s + S0_MPS * S0_MPS
        k = cd * s / q
        kd = ((cdd * s + cd * sd) * q - cd * s * 2.0 * s * sd) / (q * q)
        yaw = yaw - np.arctan(l * k)
        yaw_d = yaw_d - l * kd / (1.0 + (l * k) ** 2)
    return yaw, yaw_d


class TrajectoryCursor:
    """Produces consecutive chunks on demand: ``advance_to(k)`` returns nodes k_prev..k."""

    def __init__(self, traj, dt):
        self.traj, self.dt = traj, dt
        self.k = 0
        self.pos = (traj.lat0, traj.lon0, traj.h0)

    def advance_to(self, k1):
        if k1 <= self.k:
            raise ValueError("a trajectory cursor only moves forward")
        ch = self.traj.chunk(self.k, k1, self.dt, self.pos)
        self.pos = (ch.lat[-1], ch.lon[-1], ch.h[-1])
        self.k = k1
        return ch


class TruthChunk:
    """Truth at 1 kHz nodes k0..k1 inclusive (node 0 is the previous chunk's last).

    ``dtheta``/``dvel`` [rad, m/s] have one row fewer: row i integrates
    (t[i], t[i+1]].  ``w_ib_b`` [rad/s] and ``f_b`` [m/s^2] are instantaneous.
    """

    def __init__(self, k0, dt, t, lat, lon, h, vel_n, roll, pitch, yaw, c_nb, w_ib_b, f_b, dtheta, dvel):
        self.k0, self.dt = k0, dt
        self.t, self.lat, self.lon, self.h, self.vel_n = t, lat, lon, h, vel_n
        self.roll, self.pitch, self.yaw, self.c_nb = roll, pitch, yaw, c_nb
        self.w_ib_b, self.f_b, self.dtheta, self.dvel = w_ib_b, f_b, dtheta, dvel


class RunningIntegral:
    """Mean body rate or specific force over any short interval, across chunk boundaries.

    Keeps, for the nodes of the current chunk plus the last nodes of the
    previous one, the exact Simpson increment of each 1 ms interval and the
    instantaneous derivative at each node (``w_ib_b`` for ``which='w'``,
    ``f_b`` for ``'f'``).  The integral over (a, b] is the increments of the
    whole node intervals it spans plus cubic-Hermite pieces at both ends:
    O(dt^4) error, far below one gyro LSB, and -- because no running sum is
    involved -- the same to the last bit however the run is cut into chunks.
    Intervals must be shorter than two node spacings.
    """

    KEEP = 8

    def __init__(self, which):
        self.which = which
        self.t = None
        self._memo = None

    def extend(self, chunk):
        inc = chunk.dtheta if self.which == "w" else chunk.dvel
        der = chunk.w_ib_b if self.which == "w" else chunk.f_b
        if self.t is None:
            self.t, self.inc, self.der = chunk.t, inc, der
        else:
            k = self.KEEP
            self.t = np.concatenate([self.t[-k:-1], chunk.t])
            self.inc = np.vstack([self.inc[-(k - 1):], inc])
            self.der = np.vstack([self.der[-k:-1], der])

    def _locate(self, tq):
        dt = self.t[1] - self.t[0]
        u = (tq - self.t[0]) / dt
        i = np.clip(np.floor(u).astype(np.int64), 0, len(self.t) - 2)
        return i, (u - i)[:, None], dt

    def _partial(self, i, x, dt):
        """Integral from node i to t_i + x dt (Hermite with end values 0 and inc[i])."""
        x2 = x * x
        inc, der = self.inc, self.der                   # np.take: the same rows, ~7x faster than inc[i]
        return (x2 * (3.0 - 2.0 * x) * np.take(inc, i, axis=0)
                + dt * (x * (1.0 - x) ** 2 * np.take(der, i, axis=0) - x2 * (1.0 - x) * np.take(der, i + 1, axis=0)))

    def mean(self, t_end, length):
        """Mean over (t_end - length, t_end] [rad/s or m/s^2], arrays of ends."""
        t_end = np.asarray(t_end, dtype=float)
        ia, xa, dt = self._locate(t_end - length)
        ib, xb, _ = self._locate(t_end)
        span = ib - ia
        if span.size and span.max() > 2:
            raise ValueError("RunningIntegral intervals must be shorter than two node spacings")
        inc = self.inc
        whole = np.where((span >= 1)[:, None], np.take(inc, ia, axis=0), 0.0) \
            + np.where((span >= 2)[:, None], np.take(inc, np.minimum(ia + 1, len(inc) - 1), axis=0), 0.0)
        return (whole - self._partial(ia, xa, dt) + self._partial(ib, xb, dt)) / length

    def means_contiguous(self, t_first_start, period, n):
        """Means over n back-to-back intervals of ``period`` starting at ``t_first_start``.

        The last result is kept: the three ADCs share one conversion clock and
        ask for the same intervals.
        """
        key = (t_first_start, period, n, len(self.t), self.t[-1])
        if self._memo is None or self._memo[0] != key:
            self._memo = (key, self.mean(t_first_start + period * np.arange(1, n + 1), period))
        return self._memo[1]


def _cumtrapz(y, h):
    out = np.empty_like(y)
    out[0] = 0.0
    np.cumsum(0.5 * h * (y[1:] + y[:-1]), out=out[1:])
    return out


def radii_np(lat):
    """Vectorised ``earth.radii``."""
    s = np.sin(lat)
    w = 1.0 - earth.E2 * s * s
    rn = earth.A / np.sqrt(w)
    return rn * (1.0 - earth.E2) / w, rn


def gravity_np(lat, h):
    """Vectorised ``earth.gravity``."""
    s2 = np.sin(lat) ** 2
    g = earth.GAMMA_E * (1.0 + earth.K_SOMIGLIANA * s2) / np.sqrt(1.0 - earth.E2 * s2)
    return g * (1.0 - 2.0 / earth.A * (1.0 + earth.F + earth.M_RATIO - 2.0 * earth.F * s2) * h
                + 3.0 * h * h / (earth.A * earth.A))


def dcm_from_euler(roll, pitch, yaw):
    """C_nb (body -> NED) for ZYX Euler angles [rad]; arrays -> (N, 3, 3)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    m = np.empty(np.shape(roll) + (3, 3))
    m[..., 0, 0] = cp * cy
    m[..., 0, 1] = sr * sp * cy - cr * sy
    m[..., 0, 2] = cr * sp * cy + sr * sy
    m[..., 1, 0] = cp * sy
    m[..., 1, 1] = sr * sp * sy + cr * cy
    m[..., 1, 2] = cr * sp * sy - sr * cy
    m[..., 2, 0] = -sp
    m[..., 2, 1] = sr * cp
    m[..., 2, 2] = cr * cp
    return m
