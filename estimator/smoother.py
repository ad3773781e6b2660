"""The reference smoother: a GTSAM factor graph over a whole record (issue 13; docs/smoother.md).

What the data allow when every measurement, past and future, is used at once -- the yardstick
for the onboard EKF, which sees only the past.  It knows what the EKF knows: the unit
configuration (its noise figures through ``mcu_twin.nav.ekf.EkfParams``, the same derivation)
and the sensor record (``estimator.sensor_record``), never the scenario.

The graph, one state per GPS epoch (5 Hz) from the first IMU sample to the last:
* ``X(k)`` Pose3 (IMU body to navigation frame, position), ``V(k)`` velocity, joined by
  ``ImuFactor`` (preintegration between epochs; the gyro scale-factor and misalignment residuals
  as extra rate noise in proportion to the angle turned) with ``B(j)``, the IMU biases, one a
  second (``SLOW_STEP_S``), walking between by the bias instability in time, the accelerometers'
  moving with their measured temperature by the thermal slopes ``S(j)`` (constants, a chain) --
  as the EKF's model, ``nav.process_noise`` and ``nav.covariance.thermal_shear`` (a bias per
  state, ``CombinedImuFactor``, gave the same RMSE 1.4x slower);
* the Earth: the navigation frame is the local north-east-down, position in metres along the
  route (``RouteFrame``); Earth rate as ``omegaCoriolis``, the transport rate taken off the gyro
  input, WGS-84 normal gravity at each interval's latitude and height;
* GPS position ``z = p - v d + C l + e + n``: lever arm ``l`` from the configuration, ``e(j)`` the
  receiver's slow error (Gauss-Markov, one Point3 a second), ``n`` its fast error inflated for its
  correlation at the fix rate, ``d(j)`` how much later than the configuration's latency the fix's
  epoch is (the configuration's sigma its prior, the EKF's slow walk between seconds);
* GPS velocity (speed and course over ground, of the antenna: ``v - a d + C (w x l)``);
* the car's non-holonomic constraint where the JN applies it, with the IMU-to-vehicle mounting
  (pitch, yaw) a state a second, all but constant; zero velocity during the initialisation (the unit is still, as the
  JN's alignment assumes) and where the JN's standstill test says so -- both errors correlated over
  the configuration's ``nhc_corr_s`` / ``zupt_corr_s``, each state's sigma inflated for it at the
  5 Hz state rate as the EKF inflates its 10 Hz updates (``nav.aiding.correlated``);
* magnetometer heading once a second, ``z = yaw + m(j) + n``: ``m`` the magnetometer's
  correlated error (Gauss-Markov, the EKF's state), ``n`` white at the EKF's inflated sigma;
* priors: the first state loose (the graph levels itself), the configuration's turn-on biases.

The custom factors (GPS, velocity, NHC, heading, the Markov chains) are Python ``CustomFactor``s;
GTSAM's optimisers would call them with a copy of all values on every call (a 30 min graph: ~100
s an iteration), so they are linearised from Python at the initial values -- another estimate of
the run, the onboard EKF's output -- and handed over as ``LinearContainerFactor``s (``passes``
relinearises at the solution; a second pass changed the 30 min drive's RMSE by < 2 %).  Batch:
Levenberg-Marquardt, QR (Cholesky finds the IMU's tight factors indeterminate), marginal
covariances of position, velocity and attitude once a second.  Incremental: iSAM2 (QR) over the
same factors, added state by state in time order.
"""
import math
import time

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, D, E, M, N, S, V, X

from mcu_twin.nav import earth
from mcu_twin.nav.attitude import euler_from_dcm, heading_of
from mcu_twin.nav.aiding.correlated import variance_factor
from mcu_twin.nav.ekf import EkfParams
from mcu_twin.nav.mag_cal import MagCalibration
from mcu_twin.nav.process_noise import ROT_WINDOW_S, TemperatureSteps, rotation_noise

DEG = math.pi / 180.0
G0 = 9.80665
SLOW_STEP_S = 1.0       # [s] one state a second of what changes over minutes: the biases, the GPS slow error,
                        # the latency, the mounting
MAG_STEP_S = 1.0        # [s] one magnetometer heading per second
COV_STEP_S = 1.0        # [s] marginal covariances once a second (as the EKF's probe)
INIT_POS_SIGMA_M = 10.0     # [m] the first state's position prior (the fixes then decide)
INIT_ROLL_PITCH_SIGMA = 2.0 * DEG    # levelling comes from the graph (gravity against the biases)
INIT_YAW_SIGMA = 30.0 * DEG          # heading from the magnetometer factors and the motion
MOUNT_WALK_S = 36000.0  # [s] the IMU-to-vehicle mounting may wander by its sigma in 10 h (it is all but constant)
RELIN_ROT = 0.01        # [rad] iSAM2 relinearises a state whose attitude moved more than this
RELIN_FREE = 1e9        # ... and never for the rest (linear in the factors)
INTEGRATION_COV = 1e-8     # [m^2/s] position integration noise: well below the VRW's effect, keeps the factorisation sound


class RouteFrame:
    """Local NED metres along the route: consecutive fixes' latitude/longitude steps scaled by the
    radii there, so metres in this frame are metres of the local north-east-down the inertial
    equations run in (transport rate off the gyros), over any distance."""

    def __init__(self, t, lat, lon, h):
        self.t, self.lat, self.lon, self.h = t, lat, lon, h
        lat_m, h_m = 0.5 * (lat[1:] + lat[:-1]), 0.5 * (h[1:] + h[:-1])
        rm, rn = _radii(lat_m)
        dn = np.diff(lat) * (rm + h_m)
        de = np.diff(lon) * (rn + h_m) * np.cos(lat_m)
        self.n = np.concatenate([[0.0], np.cumsum(dn)])
        self.e = np.concatenate([[0.0], np.cumsum(de)])
        self.d = -(h - h[0])

    def _near(self, t):
        return np.clip(np.searchsorted(self.t, t), 0, len(self.t) - 1)

    def from_lla(self, t, lat, lon, h):
        """Positions at times ``t`` [s] (lat, lon [rad], h [m]) -> n, e, d [m] in this frame."""
        i = self._near(t)
        rm, rn = _radii(self.lat[i])
        return (self.n[i] + (lat - self.lat[i]) * (rm + h), self.e[i] + (lon - self.lon[i]) * (rn + h) * np.cos(self.lat[i]),
                -(h - self.h[0]))

    def to_lla(self, t, n, e, d):
        """Positions at times ``t`` [s] in this frame -> lat, lon [rad], h [m] (from the fix nearest in time)."""
        i = self._near(t)
        la0, h = self.lat[i], self.h[0] - d
        rm, rn = _radii(la0)
        lat = la0 + (n - self.n[i]) / (rm + h)
        lon = self.lon[i] + (e - self.e[i]) / ((rn + h) * np.cos(la0))      # as from_lla: exact inverses
        return lat, lon, h


def _radii(lat):
    """``earth.radii`` over an array of latitudes [rad] -> (R_M, R_N) [m]."""
    s = np.sin(lat)
    w = 1.0 - earth.E2 * s * s
    rn = earth.A / np.sqrt(w)
    return rn * (1.0 - earth.E2) / w, rn


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _gps_factor(lever, z):
    """z = p - v d + R l + e: keys X(k), V(k), E(j), D(k) -- the state at the fix's assumed epoch,
    ``d`` [s] how much later than assumed the receiver's epoch really is."""
    sk = _skew(lever)

    def err(this, values, H):
        k = this.keys()
        pose = values.atPose3(k[0])
        R = pose.rotation().matrix()
        v = values.atVector(k[1])
        d = values.atDouble(k[3])
        e = pose.translation() - v * d + R @ lever + values.atPoint3(k[2]) - z
        if H is not None:
            H[0] = np.hstack([-R @ sk, R])
            H[1] = -d * np.eye(3)
            H[2] = np.eye(3)
            H[3] = -v.reshape(3, 1)
        return e
    return err


def _velocity_factor(z, acc):
    """z = v - a d (horizontal): keys V(k), D(k); ``acc`` [m/s^2] the acceleration then (a constant)."""
    a2 = np.asarray(acc[:2], dtype=float)

    def err(this, values, H):
        v = values.atVector(this.keys()[0])
        d = values.atDouble(this.keys()[1])
        if H is not None:
            H[0] = np.hstack([np.eye(2), np.zeros((2, 1))])
            H[1] = -a2.reshape(2, 1)
        return v[:2] - a2 * d - z
    return err


def _markov3(phi):
    def err(this, values, H):
        a, b = values.atPoint3(this.keys()[0]), values.atPoint3(this.keys()[1])
        if H is not None:
            H[0] = -phi * np.eye(3)
            H[1] = np.eye(3)
        return b - phi * a
    return err


def _markov1(phi):
    def err(this, values, H):
        a, b = values.atDouble(this.keys()[0]), values.atDouble(this.keys()[1])
        if H is not None:
            H[0] = np.array([[-phi]])
            H[1] = np.array([[1.0]])
        return np.array([b - phi * a])
    return err


def _thermal_bias_factor(dtemp, prior=False):
    """The accelerometer bias moves with the temperature by the thermal slope: keys B(j-1), B(j),
    S(j-1), error [b_a(j) - b_a(j-1) - dT s, b_g(j) - b_g(j-1)] (``dtemp`` [K] per axis); ``prior``:
    keys B(0), S(0), error [b_a(0) + dtemp s, b_g(0)] (``dtemp`` = -(first temperature - reference))."""
    ds = np.zeros((6, 3))
    ds[:3, :] = -np.diag(dtemp)
    def err(this, values, H):
        k = this.keys()
        if prior:
            b, s = values.atConstantBias(k[0]).vector(), values.atVector(k[1])
            if H is not None:
                H[0] = np.eye(6)
                H[1] = -ds
            return b - ds @ s
        a, b, s = values.atConstantBias(k[0]).vector(), values.atConstantBias(k[1]).vector(), values.atVector(k[2])
        if H is not None:
            H[0] = -np.eye(6)
            H[1] = np.eye(6)
            H[2] = ds
        return b - a + ds @ s
    return err


def _nhc_factor(this, values, H):
    """The vehicle's velocity across and up is zero: keys X(k), V(k), N(k) (the mounting: pitch,
    yaw [rad]); v_b = R^T v, v_v = v_b - mu x v_b, mu = (0, pitch, yaw) (``nav.measurements.nhc``)."""
    pose = values.atPose3(this.keys()[0])
    R = pose.rotation().matrix()
    v = values.atVector(this.keys()[1])
    mp, my = values.atVector(this.keys()[2])
    vb = R.T @ v
    L = np.array([[-my, 1.0, 0.0], [mp, 0.0, 1.0]])
    if H is not None:
        H[0] = np.hstack([L @ _skew(vb), np.zeros((2, 3))])      # R' = R Exp(w): v_b' = v_b + v_b x w
        H[1] = L @ R.T
        H[2] = np.array([[0.0, -vb[0]], [vb[0], 0.0]])
    return L @ vb


def _heading_factor(z):
    """z = yaw + m: keys X(k), M(j); d yaw / d (body rotation) = (0, sin r, cos r) / cos p."""
    def err(this, values, H):
        roll, pitch, yaw = euler_from_dcm(values.atPose3(this.keys()[0]).rotation().matrix())
        d = yaw + values.atDouble(this.keys()[1]) - z
        d = math.atan2(math.sin(d), math.cos(d))
        if H is not None:
            cp = max(math.cos(pitch), 1e-6)
            H[0] = np.array([[0.0, math.sin(roll) / cp, math.cos(roll) / cp, 0.0, 0.0, 0.0]])
            H[1] = np.array([[1.0]])
        return np.array([d])
    return err


class Smoother:
    """``Smoother(cfg).batch(record)`` / ``.incremental(record)`` -> a ``Solution``."""

    def __init__(self, cfg, init_s=60.0, passes=1, verbose=False):
        self.cfg = cfg
        self.verbose = verbose
        self.p = EkfParams(cfg)
        self.init_s = init_s
        self.passes = passes
        self.lever = np.array(cfg.get("install", "gps_antenna_m"), dtype=float)
        self.declination = cfg.get("site", "declination_deg") * DEG
        self.mag_latency = cfg.get("mag", "latency_s")
        self.mag_cal = MagCalibration(cfg)          # the JN's iron calibration, the same numbers
        self.mag_sigma = cfg.get("mag", "heading_sigma_deg") * DEG * math.sqrt(cfg.get("mag", "heading_corr_s") / MAG_STEP_S)
        self.zupt_sigma = cfg.get("filter", "zupt_sigma_mps")
        self.zupt = (cfg.get("filter", "zupt_gps_speed_mps"), cfg.get("filter", "zupt_gyro_dps") * DEG,
                     cfg.get("filter", "zupt_acc_g") * G0)
        self.timing = {}
        self.filtered = None        # incremental(..., forward_every=k): states as first estimated

    # ------------------------------------------------------------------ the data onto states
    def _epochs(self, rec, latency):
        """State times: the IMU start, then every fix epoch (receipt - latency) within the IMU's span."""
        ti = rec.imu["t"]
        tf = rec.gps["t_rx"] - latency
        keep = (tf > ti[0] + 1e-3) & (tf < ti[-1])
        return np.concatenate([[ti[0]], tf[keep]]), np.nonzero(keep)[0]

    def _inputs(self, rec, frame):
        """Gyro rates less the transport rate [rad/s] (from the fixes' velocity and the course), specific forces."""
        ti, gyr, acc = rec.imu["t"], rec.imu["gyr"], rec.imu["acc"]
        v = rec.vel
        if len(v["t_rx"]) >= 2:
            vn, ve = np.interp(ti, v["t_rx"], v["vn"]), np.interp(ti, v["t_rx"], v["ve"])
            yaw = np.interp(ti, v["t_rx"], np.unwrap(np.arctan2(v["ve"], v["vn"])))
            lat = np.interp(ti, frame.t, frame.lat)
            h = np.interp(ti, frame.t, frame.h)
            rm, rn = _radii(lat)
            w_en = np.stack([ve / (rn + h), -vn / (rm + h), -ve * np.tan(lat) / (rn + h)], axis=1)
            cy, sy = np.cos(yaw), np.sin(yaw)          # level: the body's x, y from north, east by the yaw
            w_b = np.stack([cy * w_en[:, 0] + sy * w_en[:, 1], -sy * w_en[:, 0] + cy * w_en[:, 1], w_en[:, 2]], axis=1)
            gyr = gyr - w_b
        return ti, gyr, acc

    def _params(self, lat, h, extra_g):
        p = self.p
        prm = gtsam.PreintegrationParams.MakeSharedD(earth.gravity(lat, h))
        prm.setOmegaCoriolis(np.array(earth.earth_rate_n(lat)))
        prm.setGyroscopeCovariance(np.diag([p.q_g + extra_g[0], p.q_g + extra_g[1], p.q_g + extra_g[2]]))
        prm.setAccelerometerCovariance(np.eye(3) * p.q_a)
        prm.setIntegrationCovariance(np.eye(3) * INTEGRATION_COV)
        return prm

    def _preintegrate(self, rec, frame, tk):
        """One ``PreintegratedImuMeasurements`` per state interval, the IMU samples split at the state
        times; and per slow step the biases' walk [variance: accelerometers 3, gyros 3] -- the bias
        instability in time (as the EKF's process noise); the accelerometers' measured temperature
        change per slow step [K] (3), and the first reading less the reference (``u0``, None for
        an axis that sent none): the thermal slopes move the bias by them."""
        ti, gyr, acc = self._inputs(rec, frame)
        # the samples are point values at their times (FIR-smoothed): over [t(i-1), t(i)] the mean
        # is the trapezoid of the two, as the EKF's mechanisation takes it
        gyr = np.concatenate([gyr[:1], 0.5 * (gyr[1:] + gyr[:-1])])
        acc = np.concatenate([acc[:1], 0.5 * (acc[1:] + acc[:-1])])
        turn = gyr * np.diff(ti, prepend=ti[0])[:, None]    # the angle each sample turns [rad]
        rot = [0.0, 0.0, 0.0, 0.0]      # the net turn over the EKF's window [rad] and its time [s] (process_noise.rotation_noise)
        p = self.p
        thermal = TemperatureSteps()
        tt = rec.temp
        it = 0
        pims = []
        walk = np.zeros((_slow(tk, tk[-1]) + 1, 6))
        dtemp = np.zeros((len(walk), 3))
        u0 = [None, None, None]
        i = int(np.searchsorted(ti, tk[0], side="right"))
        t_prev = tk[0]
        lat_k = np.interp(tk, frame.t, frame.lat)
        h_k = np.interp(tk, frame.t, frame.h)
        for k in range(1, len(tk)):
            t_end = tk[k]
            j = int(np.searchsorted(ti, t_end, side="left"))      # samples i..j-1 end before t_end
            dr = turn[i:min(j + 1, len(ti))].sum(axis=0)
            while it < len(tt["t_rx"]) and tt["t_rx"][it] <= t_end:
                a = int(tt["axis"][it])
                thermal.temperature(a, float(tt["c"][it]))
                if u0[a] is None:
                    u0[a] = float(tt["c"][it]) - p.t_ref
                it += 1
            T = max(t_end - t_prev, 1e-6)
            for a in range(3):
                rot[a] += float(dr[a])
            rot[3] += T
            q_h = q_v = 0.0
            if rot[3] >= ROT_WINDOW_S - 1e-6:
                q_h, q_v = rotation_noise(p, rot)
            w = walk[_slow(tk, t_prev)]
            for a in range(3):
                if thermal.seen & (1 << a):
                    w[a] += p.q_ba_bi * T
                    dtemp[_slow(tk, t_prev), a] += thermal.take(a)
                else:
                    w[a] += p.q_ba[a] * T
                w[3 + a] += p.q_bg * T
            pim = gtsam.PreintegratedImuMeasurements(self._params(lat_k[k], h_k[k], (q_h / T, q_h / T, q_v / T)),
                                                     gtsam.imuBias.ConstantBias())
            t = t_prev
            while i < len(ti) and ti[i] <= t_end:
                dt = ti[i] - t
                if dt > 0:
                    pim.integrateMeasurement(acc[i], gyr[i], dt)
                t = ti[i]
                i += 1
            if i < len(ti) and t_end > t:                         # the part of the next sample up to t_end
                pim.integrateMeasurement(acc[i], gyr[i], t_end - t)
            pims.append(pim)
            t_prev = t_end
        return pims, walk, dtemp, u0

    # ------------------------------------------------------------------ the graph
    def _build(self, rec, latency, guide=None, guess=None):
        """The graph for the record: built-in factors in ``g``, the custom ones (GPS position,
        magnetometer heading, the Markov chains) in ``custom`` (evaluated from Python only:
        ``_linearised``), initial values ``v0``.  ``guide``/``guess``: initial values (``_initial``)."""
        p = self.p
        t0 = time.perf_counter()
        frame = RouteFrame(rec.gps["t_rx"] - latency, rec.gps["lat"], rec.gps["lon"], rec.gps["h"])
        tk, fix_idx = self._epochs(rec, latency)
        n = len(tk)
        pims, walk, dtemp, u0 = self._preintegrate(rec, frame, tk)
        js = [_slow(tk, t) for t in tk]              # each state's slow step (biases, GPS error, latency, mounting)
        ns = js[-1] + 1
        t1 = time.perf_counter()
        self.timing["preintegration_s"] = self.timing.get("preintegration_s", 0.0) + t1 - t0
        g, custom, v0 = gtsam.NonlinearFactorGraph(), [], gtsam.Values()
        init = self._initial(rec, frame, tk, guide, guess)
        for k in range(n):
            v0.insert(X(k), init["pose"][k])
            v0.insert(V(k), init["vel"][k])
        for k in range(n - 1):
            g.add(gtsam.ImuFactor(X(k), V(k), X(k + 1), V(k + 1), B(js[k]), pims[k]))
        # the biases one a second, walking between (a second's walk is ~1e-3 of their sigma)
        # and with the accelerometers' temperature by the thermal slopes S(j) (a chain, as the
        # latency's, its sigma's walk in 10 h: the EKF's)
        thermal = all(u is not None for u in u0)
        for j in range(ns):
            v0.insert(B(j), init["bias"][j] if j < len(init["bias"]) else gtsam.imuBias.ConstantBias())
            if thermal:
                v0.insert(S(j), np.array(guess["slope"][j]) if guess is not None else np.zeros(3))
            if not j:
                continue
            bn = gtsam.noiseModel.Diagonal.Sigmas(np.sqrt(walk[j - 1]) + 1e-12)
            if thermal and np.any(dtemp[j - 1]):
                custom.append(gtsam.CustomFactor(bn, [B(j - 1), B(j), S(j - 1)], _thermal_bias_factor(dtemp[j - 1])))
            else:
                g.add(gtsam.BetweenFactorConstantBias(B(j - 1), B(j), gtsam.imuBias.ConstantBias(), bn))
            if thermal:
                g.add(gtsam.BetweenFactorVector(S(j - 1), S(j), np.zeros(3), gtsam.noiseModel.Diagonal.Sigmas(
                    np.sqrt(np.array(p.sig_slope) ** 2 * p.q_slope_rel * SLOW_STEP_S) + 1e-12)))
        g.add(gtsam.PriorFactorPose3(X(0), init["pose"][0], gtsam.noiseModel.Diagonal.Sigmas(np.array(
            [INIT_ROLL_PITCH_SIGMA, INIT_ROLL_PITCH_SIGMA, INIT_YAW_SIGMA] + [INIT_POS_SIGMA_M] * 3))))
        if thermal:          # the bias at the start: turn-on + slope x (first temperature - reference)
            g.add(gtsam.PriorFactorVector(S(0), np.zeros(3), gtsam.noiseModel.Diagonal.Sigmas(np.array(p.sig_slope) + 1e-12)))
            sb = np.array([p.sig_ba_on] * 3 + [p.sig_bg0] * 3)
            custom.append(gtsam.CustomFactor(gtsam.noiseModel.Diagonal.Sigmas(sb), [B(0), S(0)],
                                             _thermal_bias_factor(-np.array(u0), prior=True)))
        else:
            sb = np.concatenate([p.sig_ba0, [p.sig_bg0] * 3])
            g.add(gtsam.PriorFactorConstantBias(B(0), gtsam.imuBias.ConstantBias(), gtsam.noiseModel.Diagonal.Sigmas(sb)))
        # GPS position: the slow error per second, the fast one inflated for its correlation at the fix rate
        dt_fix = float(np.median(np.diff(tk[1:]))) if n > 2 else 0.2
        infl = variance_factor(dt_fix, p.gps_tc_fast)
        phi_e = math.exp(-SLOW_STEP_S / p.gps_tc_slow)
        ss = np.array(p.gps_sig_slow)
        g.add(gtsam.PriorFactorPoint3(E(0), np.zeros(3), gtsam.noiseModel.Diagonal.Sigmas(ss)))
        mk3 = _markov3(phi_e)
        qn = gtsam.noiseModel.Diagonal.Sigmas(ss * math.sqrt(1.0 - phi_e * phi_e))
        for j in range(ns):
            v0.insert(E(j), guess["e"][j] if guess is not None else np.zeros(3))
            if j:
                custom.append(gtsam.CustomFactor(qn, [E(j - 1), E(j)], mk3))
        # the latency's rest [s]: a prior of the configuration's sigma
        # (a chain of states, not one variable: the graph stays banded, iSAM2 stays incremental)
        g.add(gtsam.PriorFactorDouble(D(0), 0.0, gtsam.noiseModel.Isotropic.Sigma(1, p.sig_lat0)))
        for j in range(ns):
            v0.insert(D(j), guess["d"][j] if guess is not None else 0.0)
            if j:
                g.add(gtsam.BetweenFactorDouble(D(j - 1), D(j), 0.0, gtsam.noiseModel.Isotropic.Sigma(
                    1, math.sqrt(p.q_lat * SLOW_STEP_S))))
        vel_k, acc_k = init["vel"], init["acc"]
        for k in range(1, n):
            fi = fix_idx[k - 1]
            z = np.array([frame.n[fi], frame.e[fi], frame.d[fi]])
            sig = [math.sqrt(s * s * infl + ((vel_k[k][a] * p.gps_lat_jitter) ** 2 if a < 2 else 0.0))
                   for a, s in enumerate(p.gps_sig_fast)]
            custom.append(gtsam.CustomFactor(gtsam.noiseModel.Diagonal.Sigmas(np.array(sig)),
                                             [X(k), V(k), E(js[k]), D(js[k])],
                                             _gps_factor(self.lever, z)))
        # GPS velocity at its fix's epoch, less the lever arm's velocity C (w x l)
        vmap = {float(t): (vn, ve) for t, vn, ve in zip(rec.vel["t_rx"], rec.vel["vn"], rec.vel["ve"])}
        t_rx_k = rec.gps["t_rx"][fix_idx]
        vel_noise = gtsam.noiseModel.Isotropic.Sigma(2, p.vel_sigma)
        n_vel = 0
        for k in range(1, n):
            m = vmap.get(float(t_rx_k[k - 1]))
            if m is None:
                continue
            lv = init["pose"][k].rotation().matrix() @ np.cross(init["w_b"][k], self.lever)
            custom.append(gtsam.CustomFactor(vel_noise, [V(k), D(js[k])],
                                             _velocity_factor(np.array([m[0], m[1]]) - lv[:2], acc_k[k])))
            n_vel += 1
        # standstill and the car's constraint: errors correlated over zupt_corr_s / nhc_corr_s
        # (the configuration's), each state's inflated as the EKF inflates its 10 Hz ones
        zn = gtsam.noiseModel.Isotropic.Sigma(3, self.correlated_sigmas(dt_fix)[2])
        still = self._standstill(rec, tk, fix_idx)
        for k in np.nonzero(still)[0]:
            g.add(gtsam.PriorFactorVector(V(int(k)), np.zeros(3), zn))
        n_nhc = self._add_nhc(g, custom, v0, tk, js, init, guess, dt_fix)
        n_mag = self._add_mag(g, custom, v0, rec, tk, init, guess)
        self.counts = {"states": n, "gps": n - 1, "velocity": n_vel, "standstill": int(still.sum()), "heading": n_mag,
                       "nhc": n_nhc, "imu_samples": int(len(rec.imu["t"]))}
        self.timing["build_s"] = self.timing.get("build_s", 0.0) + time.perf_counter() - t1
        return Graph(g, custom, v0, tk, frame, fix_idx)

    def _standstill(self, rec, tk, fix_idx):
        """Zero velocity: during the initialisation, and where the GPS speed, the gyros and the
        accelerometers all say still (the JN's test, ``nav.aiding.zupt``)."""
        still = tk <= tk[0] + self.init_s
        s = rec.speed
        if len(s["t_rx"]):
            spd = np.interp(rec.gps["t_rx"][fix_idx], s["t_rx"], s["s"])
            ti, gyr, acc = rec.imu["t"], rec.imu["gyr"], rec.imu["acc"]
            idx = np.clip(np.searchsorted(ti, tk[1:]), 1, len(ti) - 1)
            w = np.max(np.abs(gyr), axis=1)
            f = np.abs(np.linalg.norm(acc, axis=1) - G0)
            lo = np.clip(idx - 20, 0, len(ti))
            wmax = np.array([w[a:b + 1].max() for a, b in zip(lo, idx)])
            fmax = np.array([f[a:b + 1].max() for a, b in zip(lo, idx)])
            g_lim, w_lim, f_lim = self.zupt
            still[1:] |= (spd < g_lim) & (wmax < w_lim) & (fmax < f_lim)
        return still

    def correlated_sigmas(self, step_s):
        """The car's constraint (lateral, vertical) and the standstill's sigmas [m/s] at states
        ``step_s`` apart: the configuration's, inflated for their correlation over ``nhc_corr_s`` /
        ``zupt_corr_s`` -- per second the information the EKF's 10 Hz updates carry."""
        f = lambda k: self.cfg.get("filter", k)        # noqa: E731
        k_nhc = math.sqrt(variance_factor(step_s, f("nhc_corr_s")))
        return (f("nhc_lateral_mps") * k_nhc, f("nhc_vertical_mps") * k_nhc,
                self.zupt_sigma * math.sqrt(variance_factor(step_s, f("zupt_corr_s"))))

    def _add_nhc(self, g, custom, v0, tk, js, init, guess, step_s):
        """The car's non-holonomic constraint at the states where the JN applies it (moving, not
        turning hard: ``nav.aiding.nhc``), with the IMU-to-vehicle mounting a variable; its error
        correlated over ``nhc_corr_s``, each state's (``step_s`` apart) inflated for it."""
        c = self.cfg
        if c.get("filter", "nhc") <= 0:
            return 0
        p = self.p
        g.add(gtsam.PriorFactorVector(N(0), np.array(p.mount0), gtsam.noiseModel.Isotropic.Sigma(2, p.sig_mount)))
        for j in range(js[-1] + 1):          # constant but for a walk of its sigma in MOUNT_WALK_S (a chain: banded)
            v0.insert(N(j), np.array(guess["mount"][j]) if guess is not None else np.array(p.mount0))
            if j:
                g.add(gtsam.BetweenFactorVector(N(j - 1), N(j), np.zeros(2), gtsam.noiseModel.Isotropic.Sigma(
                    2, p.sig_mount * math.sqrt(SLOW_STEP_S / MOUNT_WALK_S))))
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.array(self.correlated_sigmas(step_s)[:2]))
        v_min, w_max = c.get("filter", "nhc_min_speed_mps"), c.get("filter", "nhc_max_yaw_rate_dps") * DEG
        n = 0
        for k in range(1, len(tk)):
            v = init["vel"][k]
            if v[0] * v[0] + v[1] * v[1] > v_min * v_min and abs(init["w_b"][k][2]) < w_max:
                custom.append(gtsam.CustomFactor(noise, [X(k), V(k), N(js[k])], _nhc_factor))
                n += 1
        return n

    def _add_mag(self, g, custom, v0, rec, tk, init, guess):
        """One tilt-compensated heading (+ the declination) a second, at the state nearest its epoch
        (receipt - the magnetometer's latency), turned to the state's time by the yaw rate."""
        m = rec.mag
        if not len(m["t_rx"]):
            return 0
        tm = m["t_rx"] - self.mag_latency
        p = self.p
        phi = math.exp(-MAG_STEP_S / p.mag_tc)
        g.add(gtsam.PriorFactorDouble(M(0), 0.0, gtsam.noiseModel.Isotropic.Sigma(1, p.mag_sig_b)))
        qn = gtsam.noiseModel.Isotropic.Sigma(1, p.mag_sig_b * math.sqrt(1.0 - phi * phi))
        mk = _markov1(phi)
        noise = gtsam.noiseModel.Isotropic.Sigma(1, self.mag_sigma)
        j = 0
        next_t = tk[0]
        for k in range(len(tk)):
            if tk[k] < next_t:
                continue
            i = int(np.clip(np.searchsorted(tm, tk[k]), 1, len(tm) - 1))
            i = i if abs(tm[i] - tk[k]) < abs(tm[i - 1] - tk[k]) else i - 1
            if abs(tm[i] - tk[k]) > 0.1:
                continue
            next_t = tk[k] + MAG_STEP_S - 1e-6
            roll, pitch, _ = euler_from_dcm(init["pose"][k].rotation().matrix())
            yaw_rate = init["w_b"][k][2]       # level car: body z ~ down
            z = heading_of(self.mag_cal.correct(m["m"][i]), roll, pitch) + self.declination + yaw_rate * (tk[k] - tm[i])
            v0.insert(M(j), guess["m"][j] if guess is not None and j < len(guess["m"]) else 0.0)
            if j:
                custom.append(gtsam.CustomFactor(qn, [M(j - 1), M(j)], mk))
            custom.append(gtsam.CustomFactor(noise, [X(k), M(j)], _heading_factor(z)))
            j += 1
        return j

    def _initial(self, rec, frame, tk, guide, guess):
        """Initial values: a previous solution, or the ``guide`` (another estimate of the same run, the
        onboard EKF's output: the optimum does not depend on it, only the iterations to reach it)."""
        n = len(tk)
        ti, gyr = rec.imu["t"], rec.imu["gyr"]
        w_b = gyr[np.clip(np.searchsorted(ti, tk), 0, len(ti) - 1)]
        if guess is not None:
            pose = [guess["values"].atPose3(X(k)) for k in range(n)]
            vel = [guess["values"].atVector(V(k)) for k in range(n)]
            bias = [guess["values"].atConstantBias(B(j)) for j in range(_count(guess["values"], B))]
        else:
            t = np.clip(tk, guide["t"][0], guide["t"][-1])          # before the filter starts: its start (still)
            ip = lambda x: np.interp(t, guide["t"], x)               # noqa: E731
            lat, lon, h = ip(guide["lat"]), ip(guide["lon"]), ip(guide["h"])
            pn, pe, pd = frame.from_lla(tk, lat, lon, h)
            yaw = ip(np.unwrap(guide["yaw"]))
            roll, pitch = ip(guide["roll"]), ip(guide["pitch"])
            vg = np.stack([ip(guide["vel_ned"][:, a]) for a in range(3)], axis=1)
            vg[tk < guide["t"][0]] = 0.0
            pose = [gtsam.Pose3(gtsam.Rot3.Ypr(yaw[k], pitch[k], roll[k]), np.array([pn[k], pe[k], pd[k]]))
                    for k in range(n)]
            vel = list(vg)
            bias = []
        acc = np.gradient(np.array(vel), tk, axis=0) if n > 2 else np.zeros((n, 3))
        return {"pose": pose, "vel": vel, "bias": bias, "w_b": w_b, "acc": acc}

    # ------------------------------------------------------------------ solving
    @staticmethod
    def _linearised(gr, values):
        """The graph with its custom factors linearised at ``values`` (``LinearContainerFactor``):
        GTSAM's optimisers then never call into Python, which would copy all the values on every
        call (measured: a 30 min graph ~100 s per iteration).  The custom factors are linear but for
        the lever arm's and the heading's dependence on the attitude: exact to well below their noise
        about a solution already near (the batch relinearises at its first solution)."""
        g = gtsam.NonlinearFactorGraph()
        g.push_back(gr.g)
        for f in gr.custom:             # (the container keeps only its keys' values of the point)
            g.add(gtsam.LinearContainerFactor(f.linearize(values), values))
        return g

    def batch(self, rec, guide, covariances=True):
        """Levenberg-Marquardt over the whole record, the custom factors relinearised at the solution
        ``passes - 1`` times.  ``guide``: initial values (``_initial``)."""
        self.timing = {}
        latency = self.p.gps_lat0
        guess = None
        t0 = time.perf_counter()
        for it in range(self.passes):
            gr = self._build(rec, latency, guide, guess)
            t1 = time.perf_counter()
            lg = self._linearised(gr, gr.v0 if guess is None else guess["values"])
            self.timing["linearise_s"] = self.timing.get("linearise_s", 0.0) + time.perf_counter() - t1
            prm = gtsam.LevenbergMarquardtParams()
            prm.setMaxIterations(100)
            prm.setRelativeErrorTol(1e-5)
            prm.setLinearSolverType("MULTIFRONTAL_QR")      # Cholesky: indeterminate (the IMU's tight factors)
            if self.verbose:
                prm.setVerbosityLM("SUMMARY")
            res = gtsam.LevenbergMarquardtOptimizer(lg, gr.v0, prm).optimize()
            self.timing["optimise_s"] = self.timing.get("optimise_s", 0.0) + time.perf_counter() - t1
            if it + 1 < self.passes:
                guess = {"values": res, "d": [res.atDouble(D(j)) for j in range(_count(res, D))],
                         "e": [res.atPoint3(E(j)) for j in range(_count(res, E))],
                         "mount": [res.atVector(N(k)) for k in range(_count(res, N))],
                         "slope": [res.atVector(S(j)) for j in range(_count(res, S))],
                         "m": [res.atDouble(M(j)) for j in range(_count(res, M))]}
        self.latency_s = latency + float(np.mean([res.atDouble(D(j)) for j in range(_count(res, D))]))
        self.timing["solve_s"] = time.perf_counter() - t0
        sol = self._solution(res, gr)
        if covariances:
            t2 = time.perf_counter()
            sol.P, sol.t_P = self._marginals(lg, res, gr.tk)
            self.timing["marginals_s"] = time.perf_counter() - t2
        return sol

    def _marginals(self, g, res, tk):
        """9 x 9 covariances (position NED, velocity, attitude error in the navigation frame) once a second."""
        bt = g.linearize(res).eliminateMultifrontal(gtsam.Ordering.OrderingType.COLAMD, gtsam.EliminateQR)
        out, ts = [], []
        next_t = tk[0]
        for k in range(len(tk)):
            if tk[k] < next_t:
                continue
            next_t = tk[k] + COV_STEP_S - 1e-6
            J = _joint_covariance(bt, X(k), V(k))        # [rot, trans, vel]: body axes
            R = res.atPose3(X(k)).rotation().matrix()
            T = np.zeros((9, 9))
            T[0:3, 3:6] = R              # position: t' = t + R dt
            T[3:6, 6:9] = np.eye(3)
            T[6:9, 0:3] = R              # attitude: C' = C Exp(dw) = Exp(R dw) C
            out.append(T @ J @ T.T)
            ts.append(tk[k])
        return np.array(out), np.array(ts)

    def _solution(self, res, gr):
        tk, n = gr.tk, len(gr.tk)
        sol = self._states(gr, tk, [res.atPose3(X(k)) for k in range(n)], [res.atVector(V(k)) for k in range(n)],
                           [res.atConstantBias(B(_slow(tk, t))) for t in tk])
        sol.mount = tuple(np.mean([res.atVector(N(j)) for j in range(_count(res, N))], axis=0)) if res.exists(N(0)) else None
        return sol

    @staticmethod
    def _states(gr, tk, poses, vels, biases):
        """A ``Solution`` of the states' (times ``tk``) pose, velocity and bias."""
        pos = np.array([x.translation() for x in poses])
        q = np.array([x.rotation().toQuaternion().coeffs() for x in poses])     # x y z w
        lat, lon, h = gr.frame.to_lla(tk, pos[:, 0], pos[:, 1], pos[:, 2])
        return Solution(tk, lat, lon, h, np.array(vels), q[:, [3, 0, 1, 2]],
                        np.array([b.gyroscope() for b in biases]), np.array([b.accelerometer() for b in biases]))

    def incremental(self, rec, guide, forward_every=0):
        """iSAM2 over the same factors (the custom ones linearised at the initial values), added in
        time order -- each state with what it completes -- with the configuration's latency.
        ``forward_every`` k > 0: also every k-th state's (and the last one's) estimate at the moment it was added (the
        data up to it only: the best forward estimate of this model, what a filter could reach), as
        ``self.filtered`` (a ``Solution``; each read-out is a back-substitution, ~8x the update's
        own time on a 30 min drive: hence a stride)."""
        self.timing = {}
        gr = self._build(rec, self.p.gps_lat0, guide)
        lg = self._linearised(gr, gr.v0)
        t0 = time.perf_counter()
        prm = gtsam.ISAM2Params()
        prm.setFactorization("QR")
        # relinearise only what moved in attitude (the factors are linear in position and velocity, the
        # custom ones fixed): a new fix moves old positions by decimetres, which at GTSAM's default
        # 0.1 would re-eliminate back to them every relinearisation (300 s: 15 s instead of 3)
        th = gtsam.ISAM2ThresholdMap()
        for c, v in (("x", [RELIN_ROT] * 3 + [RELIN_FREE] * 3), ("v", [RELIN_FREE] * 3), ("b", [RELIN_FREE] * 6),
                     ("e", [RELIN_FREE] * 3), ("n", [RELIN_FREE] * 2), ("m", [RELIN_FREE]), ("d", [RELIN_FREE]),
                     ("s", [RELIN_FREE] * 3)):
            th.insert((c, np.array(v)))
        prm.setRelinearizeThreshold(th)
        isam = gtsam.ISAM2(prm)
        slot = lambda key: _slot(key, gr.tk)                     # noqa: E731
        factors, keys = {}, {}
        fw = [] if forward_every > 0 else None
        t_fw = 0.0
        for i in range(lg.size()):
            f = lg.at(i)
            factors.setdefault(max(slot(key) for key in f.keys()), []).append(f)
        for key in gr.v0.keys():
            keys.setdefault(slot(key), []).append(key)
        for s in sorted(set(factors) | set(keys)):
            ng, nv = gtsam.NonlinearFactorGraph(), gtsam.Values()
            for f in factors.get(s, ()):
                ng.add(f)
            for key in keys.get(s, ()):
                _copy(nv, gr.v0, key)
            isam.update(ng, nv)
            if fw is not None and s < len(gr.tk) and (s % forward_every == 0 or s == len(gr.tk) - 1):
                t1 = time.perf_counter()
                fw.append((isam.calculateEstimatePose3(X(s)), isam.calculateEstimateVector(V(s)),
                           isam.calculateEstimateConstantBias(B(_slow(gr.tk, gr.tk[s])))))
                t_fw += time.perf_counter() - t1
        res = isam.calculateEstimate()
        self.timing["solve_s"] = time.perf_counter() - t0 - t_fw       # the smoother's own work
        if fw is not None:
            self.timing["forward_s"] = t_fw     # reading each new state out as it came
        self.timing["updates"] = len(set(factors) | set(keys))
        self.latency_s = self.p.gps_lat0 + float(np.mean([res.atDouble(D(j)) for j in range(_count(res, D))]))
        if fw is not None:
            tk = gr.tk[sorted(set(range(0, len(gr.tk), forward_every)) | {len(gr.tk) - 1})]     # and the last
            assert len(fw) == len(tk), "a state's slot was not visited once"
            self.filtered = self._states(gr, tk, [f[0] for f in fw], [f[1] for f in fw], [f[2] for f in fw])
        return self._solution(res, gr)


class Graph:
    """What ``Smoother._build`` makes: built-in factors ``g``, custom ones ``custom``, initial values
    ``v0``, state times ``tk``, the ``RouteFrame``, each state's fix index ``fix_idx``."""

    def __init__(self, g, custom, v0, tk, frame, fix_idx):
        self.g, self.custom, self.v0, self.tk, self.frame, self.fix_idx = g, custom, v0, tk, frame, fix_idx


def _joint_covariance(bt, k1, k2):
    """Joint marginal covariance of keys ``k1``, ``k2`` from a Bayes tree, by QR throughout (GTSAM's
    own ``jointMarginalCovariance`` factors by Cholesky, which the IMU's tight factors defeat)."""
    jg = bt.joint(k1, k2, gtsam.EliminateQR)
    order = gtsam.Ordering()
    order.push_back(k1)
    order.push_back(k2)
    A, _ = jg.jacobian(order)
    r = np.linalg.qr(A, mode="r")
    ri = np.linalg.inv(r)
    return ri @ ri.T


def _count(values, sym):
    n = 0
    while values.exists(sym(n)):
        n += 1
    return n


def _copy(dst, src, key):
    c = chr(gtsam.Symbol(key).chr())
    get = {"x": src.atPose3, "v": src.atVector, "n": src.atVector, "s": src.atVector, "b": src.atConstantBias,
           "e": src.atPoint3}.get(c, src.atDouble)
    dst.insert(key, get(key))


def _slot(key, tk):
    """The state index by which a key is due: states by their index; slow-error and magnetometer
    keys (one per second) by their time."""
    s = gtsam.Symbol(key)
    c, i = chr(s.chr()), s.index()
    if c in "xv":
        return int(i)
    step = MAG_STEP_S if c == "m" else SLOW_STEP_S
    return int(np.searchsorted(tk, tk[0] + i * step))


def _slow(tk, t):
    """The slow step (one a second) of time ``t``."""
    return int((t - tk[0]) / SLOW_STEP_S)


class Solution:
    """The smoother's estimate at its state times: ``t`` [s], ``lat``, ``lon`` [rad], ``h`` [m],
    ``vel_ned`` (n x 3), ``q_nb`` (n x 4, w x y z), biases ``bg`` [rad/s], ``ba`` [m/s^2]; after a
    batch with covariances, ``P`` (m x 9 x 9, ``estimator.metrics.nees``'s layout) at ``t_P``."""

    def __init__(self, t, lat, lon, h, vel, q, bg, ba):
        self.t, self.lat, self.lon, self.h, self.vel_ned, self.q_nb = t, lat, lon, h, vel, q
        self.bg, self.ba = bg, ba
        self.P = self.t_P = None

    def log(self):
        """As a log of the unit's output (``estimator.metrics.nav_errors`` reads it)."""
        from mcu_twin.nav.attitude import euler_from_quat
        e = np.array([euler_from_quat(tuple(q)) for q in self.q_nb])
        return {"time[ms]": self.t * 1000.0, "LAT[deg]": np.degrees(self.lat), "LON[deg]": np.degrees(self.lon),
                "ALT[m]": self.h, "SPEEDx[m/s]": self.vel_ned[:, 0], "SPEEDy[m/s]": self.vel_ned[:, 1],
                "SPEEDz[m/s]": self.vel_ned[:, 2], "ROLL[deg]": np.degrees(e[:, 0]), "PITCH[deg]": np.degrees(e[:, 1]),
                "YAW[deg]": np.degrees(e[:, 2]) % 360.0}

    def nees_input(self):
        """The samples with covariance, as ``estimator.metrics.nees`` takes them."""
        idx = np.searchsorted(self.t, self.t_P)
        return {"t": self.t_P, "lat": self.lat[idx], "lon": self.lon[idx], "h": self.h[idx],
                "vel_ned": self.vel_ned[idx], "q_nb": self.q_nb[idx], "P": self.P}



def guide_of(log):
    """A unit's output log (``tools.matlog`` field names) as initial values for ``Smoother``."""
    r = lambda k: np.radians(np.asarray(log[k], dtype=float))      # noqa: E731
    return {"t": np.asarray(log["time[ms]"], dtype=float) / 1000.0, "lat": r("LAT[deg]"), "lon": r("LON[deg]"),
            "h": np.asarray(log["ALT[m]"], dtype=float),
            "vel_ned": np.stack([np.asarray(log[k], dtype=float) for k in ("SPEEDx[m/s]", "SPEEDy[m/s]", "SPEEDz[m/s]")], axis=1),
            "roll": r("ROLL[deg]"), "pitch": r("PITCH[deg]"), "yaw": r("YAW[deg]")}
