"""Sensor error models with SPEC.md numbers as documented defaults.

Every parameter lives in a dataclass below; a scenario overrides any of them
by name (``params.py``-style nested dicts, see ``scenarios.py``).

Stochastic errors, per axis, in the sensor's output unit [deg/s] or [g]:

* white noise from the angle/velocity random walk N: sigma = N / sqrt(dt);
* bias instability B: flicker noise realised as a bank of first-order
  Gauss-Markov processes with log-spaced correlation times whose summed Allan
  variance is flat at (0.664 B)^2 between ``flicker_tau`` (NNLS-fitted weights,
  closed-form GM Allan variance);
* rate random walk K (optional, default 0);
* turn-on bias: one draw per run.

Deterministic distortions (on also with --no-noise): the *inverse* of the
thesis SEM (so the raw outputs carry exactly what the firmware's SEM
removes), accelerometer temperature drift dA(tau) from the thesis
polynomials driven by a warm-up temperature profile, and quantisation (gyro
LSB, ADC LSB).
"""
import bisect
import dataclasses
import math
import zlib

import numpy as np

from mcu_twin.drivers import ads1282, dsp3100, hmr2300
from mcu_twin.nav import earth
from mcu_twin.dsp import sem, tempcomp

G0 = 9.80665


def rng_for(seed, name):
    """Independent, reproducible random stream per (seed, sensor name)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())])))


# --------------------------------------------------------------------------- noise processes
def gm_avar(tau, sigma2, tc):
    """Allan variance of a first-order Gauss-Markov process (variance sigma2, time constant tc)."""
    x = tau / tc
    return sigma2 * (2.0 * x - 3.0 + 4.0 * np.exp(-x) - np.exp(-2.0 * x)) / (x * x)


def flicker_bank(B, tau_lo=1.0, tau_hi=2e4, per_decade=2):
    """(tc, sigma) pairs whose summed Allan deviation is 0.664*B over [tau_lo, tau_hi]."""
    if B <= 0:
        return []
    from scipy.optimize import nnls            # here, not at import: scipy costs ~0.8 s of every CLI start
    tcs = np.logspace(math.log10(tau_lo) - 0.5, math.log10(tau_hi) + 0.5,
                      int((math.log10(tau_hi) - math.log10(tau_lo) + 1) * per_decade) + 1)
    taus = np.logspace(math.log10(tau_lo), math.log10(tau_hi), 60)
    A = np.stack([gm_avar(taus, 1.0, tc) for tc in tcs], axis=1)
    target = np.full_like(taus, (0.664 * B) ** 2)
    w, _ = nnls(A / target[:, None], np.ones_like(taus))
    return [(float(tc), float(math.sqrt(s2))) for tc, s2 in zip(tcs, w) if s2 > 0]


class ErrorProcess:
    """One axis of white + flicker + rate-random-walk + turn-on bias, sampled every dt.

    ``sample(n)`` continues the same realisation across calls (chunked runs).
    """

    def __init__(self, rng, dt, N=0.0, B=0.0, K=0.0, bias=0.0, flicker_tau=(1.0, 2e4)):
        self.dt, self.N, self.B, self.K, self.bias = dt, N, B, K, bias
        bank = flicker_bank(B, *flicker_tau)
        # one child stream per component: sample(n1) then sample(n2) draws exactly what
        # sample(n1 + n2) draws, so the realisation does not depend on how a run is chunked
        self.rng_white, self.rng_rw, *rngs = rng.spawn(2 + len(bank))
        self.bank = []
        for (tc, sig), r in zip(bank, rngs):
            phi = math.exp(-dt / tc)
            x0 = rng.normal(0.0, sig)   # stationary start
            self.bank.append((phi, sig * math.sqrt(1.0 - phi * phi), np.array([phi * x0]), r))
        self.rw = 0.0
        from scipy.signal import lfilter            # here, not at import (CLI start) nor per chunk (the run)
        self._lfilter = lfilter

    def sample(self, n):
        lfilter = self._lfilter
        out = np.full(n, self.bias)
        if self.N > 0:
            out += self.rng_white.normal(0.0, self.N / math.sqrt(self.dt), n)
        for i, (phi, q, zi, r) in enumerate(self.bank):
            y, zf = lfilter([1.0], [1.0, -phi], r.normal(0.0, q, n), zi=zi)
            self.bank[i] = (phi, q, zf, r)
            out += y
        if self.K > 0:
            steps = np.cumsum(self.rng_rw.normal(0.0, self.K * math.sqrt(self.dt), n)) + self.rw
            self.rw = float(steps[-1])
            out += steps
        return out


# --------------------------------------------------------------------------- parameters
@dataclasses.dataclass
class GyroParams:
    """DSP-3100 defaults: SPEC 3.1 (thesis Fig. 20)."""
    arw_deg_sqrt_h: float = 0.0648          # N = sigma(1 s)
    bias_instability_deg_h: float = 0.347   # B
    rrw_deg_h_sqrt_h: float = 0.0           # K
    turn_on_bias_deg_h: float = 2.0         # 1-sigma per axis, residual after the SEM
    rate_spread: float = 0.02               # per-gyro clock rate within +-2 % of 1 kHz
    sem: tuple = sem.THESIS_GYRO            # the firmware's SEM; raw output = its inverse
    lsb_dps: float = dsp3100.LSB_DPS
    # the unit drawn per seed (0: the ideal unit): noise figures x U(1 - spread, 1 + spread), and the
    # residuals of the calibration the firmware applies (its SEM is not the truth)
    unit_spread: float = 0.0                # relative spread of B and K between units (N repeats well)
    sf_residual_ppm: float = 0.0            # 1-sigma scale-factor error left after the SEM, per axis
    misalign_residual_deg: float = 0.0      # 1-sigma axis misalignment left after the SEM, per pair


@dataclasses.dataclass
class AccelParams:
    """INN-204 + ADS1282 defaults: SPEC 3.2 (thesis Fig. 18, Tab. 7, Tab. 8)."""
    vrw_mps_sqrt_h: float = 0.012671
    bias_instability_g: float = 5.041e-6
    rrw_g_sqrt_s: float = 0.0
    turn_on_bias_g: float = 100e-6
    sem: tuple = sem.THESIS_ACC
    temp_poly: tuple = tempcomp.THESIS_POLY
    tau_ref_v: float = tempcomp.TAU_REF_DEFAULT
    temp_noise_k: float = 0.005             # temperature-channel reading noise [K] (not of the drift)
    unit_spread: float = 0.0                # as GyroParams
    sf_residual_ppm: float = 0.0
    misalign_residual_deg: float = 0.0
    # the temperature model's residual: the true drift is the firmware's polynomial plus r_j(T) =
    # a_j u_j (T - T_steady) / 15 K, u_j ~ N(0, 1) per unit, so a_j / sqrt(3) is its RMS over 15 K
    thermal_residual_g: tuple = (0.0, 0.0, 0.0)


@dataclasses.dataclass
class ThermalParams:
    """Internal accelerometer temperature: first-order warm-up, optional sweep."""
    t_start_c: float = 25.0
    t_steady_c: float = 39.85               # tau_ref 0.313 V = 313.0 K
    time_constant_s: float = 600.0
    sweep_amplitude_c: float = 0.0          # 'thermal' scenario: slow sinusoidal sweep
    sweep_period_s: float = 7200.0

    def temperature_c(self, t):
        t = np.asarray(t, dtype=float)
        T = self.t_steady_c + (self.t_start_c - self.t_steady_c) * np.exp(-t / self.time_constant_s)
        if self.sweep_amplitude_c:
            T = T + self.sweep_amplitude_c * np.sin(2 * math.pi * t / self.sweep_period_s)
        return T


@dataclasses.dataclass
class MagParams:
    """HMR-2300 + Earth field.  Default field: approximate IGRF values for
    central Bohemia (Prague, 2015): |F| = 49 300 nT, inclination 66.5 deg,
    declination +3.8 deg (east)."""
    field_nT: float = 49300.0
    inclination_deg: float = 66.5
    declination_deg: float = 3.8
    noise_mgauss: float = 0.1               # 1-sigma per axis (HMR-2300 resolution 67 uG)
    hard_iron_mgauss: tuple = (0.0, 0.0, 0.0)
    soft_iron: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    disturbances: tuple = ()                # ((t0 [s], duration [s], (dN, dE, dD) [mGauss]), ...)
    igrf: bool = False                      # the Earth's field from IGRF-14 at the site and start date
                                            # (ppigrf) instead of field_nT / inclination / declination
    anomaly_nT: float = 0.0                 # 1-sigma local crustal anomaly per NED component
    hard_iron_residual_mgauss: float = 0.0  # 1-sigma per axis left after the hard-iron calibration
    soft_iron_residual: float = 0.0         # 1-sigma of each soft-iron matrix element left (symmetric)
    misalign_deg: float = 0.0               # 1-sigma mounting misalignment to the IMU, per axis
    tempco_ppm_per_c: float = 0.0           # sensitivity temperature coefficient (all axes) ...
    tempco_spread_ppm_per_c: float = 0.0    # ... and its 1-sigma axis-to-axis difference
    tempco_ref_c: float = 25.0              # temperature of the calibration
    random_disturbances_per_min: float = 0.0        # passing vehicles, bridges, rails: Poisson events
    random_disturbance_mgauss: tuple = (1.0, 50.0)  # log-uniform magnitude range
    random_disturbance_s: tuple = (1.0, 5.0)        # uniform duration range
    urban_disturbances_per_min: float = 0.0         # more of them in the urban windows (GpsParams.urban)

    def field_ned_mgauss(self):
        F = self.field_nT * 1e-5 * 1e3       # nT -> mGauss (1 G = 1e5 nT)
        inc, dec = math.radians(self.inclination_deg), math.radians(self.declination_deg)
        H = F * math.cos(inc)
        return np.array([H * math.cos(dec), H * math.sin(dec), F * math.sin(inc)])


@dataclasses.dataclass
class GpsParams:
    """NEO-6 fix errors.  Horizontal 2.5 m RMS (1.77 m per axis), vertical 5 m:
    a fast Gauss-Markov part (the receiver's own filter, tc 1 s) plus a slow
    part (atmosphere/multipath, tc 100 s) that no filter can average away."""
    sigma_h_fast_m: float = 1.74
    sigma_h_slow_m: float = 0.3
    sigma_v_fast_m: float = 4.9
    sigma_v_slow_m: float = 1.0
    tc_fast_s: float = 1.0
    tc_slow_s: float = 100.0
    sigma_vel_mps: float = 0.05
    latency_s: float = 0.06                 # fix epoch -> first NMEA byte
    outages: tuple = ()                     # ((t0 [s], duration [s]), ...)
    geoid_sep_m: float = 45.0               # GGA geoid separation; GGA alt = h - sep
    num_sats: int = 9
    hdop: float = 0.9
    nmea_error_rate: float = 0.0            # fault: fraction of sentences with a corrupted byte
    remembered_baud: int = 9600             # the module's stored baud at power-up
    start_utc: tuple = (2015, 5, 20, 10, 0, 0.0)
    # the unit drawn per seed: (lo, hi) uniform ranges of the slow part's horizontal sigma and time
    # constant (empty: sigma_h_slow_m, tc_slow_s); sigma_h_total_m > 0 sets the fast part so that
    # fast and slow add up to that total per axis (the datasheet's CEP); the same for vertical
    sigma_h_slow_range_m: tuple = ()
    tc_slow_range_s: tuple = ()
    sigma_h_total_m: float = 0.0
    sigma_v_total_m: float = 0.0
    latency_jitter_s: float = 0.0           # uniform 0 .. this added to latency_s, per epoch
    latency_range_s: tuple = ()             # the unit drawn per seed: (lo, hi) of latency_s (empty: latency_s)
    unit_spread: float = 0.0                # ... its total error (sigma_*_total_m), velocity noise x U(1 -+ this)
    antenna_lever_arm_m: tuple = (0.0, 0.0, 0.0)    # antenna in the IMU body frame (x fwd, y right, z down)
    sats_variation: int = 0                 # the satellite count wanders by up to this below num_sats
    urban: tuple = ()                       # ((t0 [s], duration [s]), ...): urban canyon
    urban_sats: int = 6                     # satellites in view there
    urban_noise_factor: float = 1.0         # the fast part's sigma times this there
    multipath_per_min: float = 0.0          # urban multipath jumps: Poisson events
    multipath_m: tuple = (3.0, 15.0)        # uniform horizontal jump range
    multipath_s: tuple = (2.0, 8.0)         # uniform duration range

    def in_outage(self, t):
        return in_windows(t, self.outages)

    def in_urban(self, t):
        return in_windows(t, self.urban)


def in_windows(t, windows):
    """True where ``t`` [s] falls into one of the ((t0, duration), ...) windows."""
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape, dtype=bool)
    for t0, d in windows:
        out |= (t >= t0) & (t < t0 + d)
    return out


def unit_factor(rng, spread):
    """One unit's noise figure relative to the nominal: U(1 - spread, 1 + spread) (1 if no spread)."""
    return 1.0 + rng.uniform(-spread, spread) if spread > 0 else 1.0


def calibration_residual(rng, sf_ppm, misalign_deg):
    """I + E: what a triad's calibration left -- scale errors on the diagonal, small axis
    misalignments off it (u_true = (I + E) u_calibrated)."""
    E = np.zeros((3, 3))
    if sf_ppm > 0:
        E[np.diag_indices(3)] = rng.normal(0.0, sf_ppm * 1e-6, 3)
    if misalign_deg > 0:
        off = ~np.eye(3, dtype=bool)
        E[off] = rng.normal(0.0, math.radians(misalign_deg), 6)
    return np.eye(3) + E


def events(rng, rate_per_min, windows, duration_s, size_range, dur_range, log_size=False):
    """Poisson events over [0, duration_s] (or only inside ``windows``): (t0, length, size) tuples."""
    out = []
    if rate_per_min <= 0:
        return out
    spans = windows if windows else ((0.0, duration_s),)
    for a, d in spans:
        t = a
        while True:
            t += rng.exponential(60.0 / rate_per_min)
            if t >= min(a + d, duration_s):
                break
            lo, hi = size_range
            size = math.exp(rng.uniform(math.log(lo), math.log(hi))) if log_size else rng.uniform(lo, hi)
            out.append((t, rng.uniform(*dur_range), size))
    return out


def sem_ts(params):
    """The matrix T S of a SEM parameter set (u = T S (y - b))."""
    s, _, a = params
    T = np.array([[1.0, 0.0, 0.0], [a[0], 1.0, 0.0], [a[1], a[2], 1.0]])
    return T @ np.diag(s)


def sem_inverse(params, u):
    """y = (T S)^-1 u + b: the raw reading the firmware's SEM maps to ``u`` (N x 3)."""
    return np.asarray(u) @ np.linalg.inv(sem_ts(params)).T + np.asarray(params[1], dtype=float)


def temp_drift_v(poly, tau_ref, tau):
    """dA(tau) = F(tau) - F(tau_ref) [V], the same re-expanded model the firmware uses."""
    d = tempcomp.reexpand(poly, tau_ref)
    return np.polyval(list(d) + [0.0], np.asarray(tau) - tau_ref)


def quantize(x, lsb, lo, hi):
    """Round to integer counts of ``lsb`` and clip to the converter's range."""
    return np.clip(np.round(np.asarray(x) / lsb), lo, hi).astype(np.int64)


# ADC ranges
ADC_MIN, ADC_MAX = -(1 << 31), (1 << 31) - 1
GYRO_MIN, GYRO_MAX = dsp3100.COUNT_MIN, dsp3100.COUNT_MAX
MAG_MIN, MAG_MAX = -hmr2300.RANGE_COUNTS, hmr2300.RANGE_COUNTS
ACC_V_PER_G = ads1282.V_PER_G
TEMP_V_PER_K = ads1282.V_PER_K


class MagModel:
    """Body-frame field [counts] from attitude: G(T) (soft . R (C_bn (m_n + disturbance)) + hard) + noise.

    m_n: the Earth's field at the site (IGRF-14 when ``igrf``, plus a drawn local anomaly);
    soft, hard: the installation's soft and hard iron as set, times / plus what a calibration left
    (drawn per unit); R: the sensor's mounting misalignment to the IMU (drawn); G(T): the
    sensitivity's temperature coefficient per axis (drawn spread) at the unit's temperature.
    Disturbances: the scenario's fixed list plus Poisson events (passing vehicles, bridges; more
    in urban windows), each a constant NED field for seconds.  One sample at a time (the
    HMR-2300's 10-100 Hz stream), so in plain floats: the same sums as the matrix form, without
    numpy's per-call cost on 3-vectors."""

    def __init__(self, params, rng, noise=True, unit_rng=None, site=None, thermal=None, duration_s=0.0, urban=()):
        self.p, self.rng, self.noise = params, rng, noise
        self.m_n = params.field_ned_mgauss() if not params.igrf else igrf_ned_mgauss(*site)
        soft = np.asarray(params.soft_iron, dtype=float)
        hard = np.asarray(params.hard_iron_mgauss, dtype=float)
        dist = [(float(t0), float(d), tuple(float(v) for v in vec)) for t0, d, vec in params.disturbances]
        self.gain_tc = None
        if noise and unit_rng is not None:
            u = unit_rng
            self.m_n = self.m_n + u.normal(0.0, params.anomaly_nT * 1e-2, 3)      # nT -> mGauss
            hard = hard + u.normal(0.0, params.hard_iron_residual_mgauss, 3)
            S = u.normal(0.0, params.soft_iron_residual, (3, 3))
            soft = soft @ (np.eye(3) + 0.5 * (S + S.T))
            a = u.normal(0.0, math.radians(params.misalign_deg), 3)
            soft = soft @ _small_rotation(a)
            if params.tempco_ppm_per_c or params.tempco_spread_ppm_per_c:
                self.gain_tc = tuple((params.tempco_ppm_per_c + u.normal(0.0, params.tempco_spread_ppm_per_c, 3)) * 1e-6)
            for rate, windows in ((params.random_disturbances_per_min, ()),
                                  (params.urban_disturbances_per_min, urban)):
                for t0, d, size in events(u, rate, windows, duration_s, params.random_disturbance_mgauss,
                                          params.random_disturbance_s, log_size=True):
                    v = u.normal(0.0, 1.0, 3)
                    dist.append((t0, d, tuple((size * v / np.linalg.norm(v)).tolist())))
        self.thermal = thermal
        self.soft, self.hard = soft, hard
        self._m_n = tuple(self.m_n.tolist())
        self._soft = tuple(tuple(r) for r in soft.tolist())
        self._hard = tuple(hard.tolist())
        dist.sort()
        self._dist = tuple(dist)
        self._dist_t0 = [x[0] for x in dist]
        self._dist_max = max([x[1] for x in dist], default=0.0)

    def _field(self, t, c_nb):
        """(x, y, z) [mGauss] in the body frame at time ``t`` [s], attitude ``c_nb`` (3x3, body to NED)."""
        mx, my, mz = self._m_n
        if self._dist:
            k = bisect.bisect_right(self._dist_t0, t) - 1
            dist = self._dist
            while k >= 0 and dist[k][0] > t - self._dist_max:
                t0, d, (dx, dy, dz) = dist[k]
                if t < t0 + d:
                    mx += dx
                    my += dy
                    mz += dz
                k -= 1
        (a, b, c), (d_, e, f), (g, h, i) = c_nb.tolist()
        bx = a * mx + d_ * my + g * mz                 # C_bn m = C_nb^T m
        by = b * mx + e * my + h * mz
        bz = c * mx + f * my + i * mz
        (s00, s01, s02), (s10, s11, s12), (s20, s21, s22) = self._soft
        hx, hy, hz = self._hard
        x = s00 * bx + s01 * by + s02 * bz + hx
        y = s10 * bx + s11 * by + s12 * bz + hy
        z = s20 * bx + s21 * by + s22 * bz + hz
        if self.gain_tc is not None:
            dT = float(self.thermal.temperature_c(t)) - self.p.tempco_ref_c
            x *= 1.0 + self.gain_tc[0] * dT
            y *= 1.0 + self.gain_tc[1] * dT
            z *= 1.0 + self.gain_tc[2] * dT
        if self.noise:
            nx, ny, nz = self.rng.normal(0.0, self.p.noise_mgauss, 3).tolist()
            x += nx
            y += ny
            z += nz
        return x, y, z

    def mgauss(self, t, c_nb):
        return np.array(self._field(t, c_nb))

    def counts(self, t, c_nb):
        q = hmr2300.MGAUSS_PER_COUNT
        return tuple(max(MAG_MIN, min(MAG_MAX, int(round(v / q)))) for v in self._field(t, c_nb))


def _small_rotation(a):
    """The rotation matrix of the rotation vector ``a`` [rad] (Rodrigues)."""
    th = float(np.linalg.norm(a))
    if th == 0.0:
        return np.eye(3)
    k = np.asarray(a) / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * K @ K


_IGRF = {}


def igrf_ned_mgauss(lat_deg, lon_deg, h_m, utc):
    """The IGRF-14 main field [mGauss] (N, E, D) at a site and date (``ppigrf``; cached)."""
    key = (lat_deg, lon_deg, h_m, tuple(utc[:3]))
    if key not in _IGRF:
        import datetime
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import ppigrf                       # here: it brings pandas, ~1 s; only a world with igrf=True
            be, bn, bu = ppigrf.igrf(lon_deg, lat_deg, h_m / 1000.0, datetime.datetime(*[int(x) for x in utc[:3]]))
        _IGRF[key] = np.array([float(np.ravel(bn)[0]), float(np.ravel(be)[0]), -float(np.ravel(bu)[0])]) * 1e-2
    return _IGRF[key].copy()


class GpsFixModel:
    """Fix errors: fast + slow first-order Gauss-Markov per axis (N, E, D), white velocity noise;
    for a drawn unit (``unit_rng``) the slow part's sigma and time constant from their ranges, the
    fast part the rest of the datasheet total; in urban windows a noisier fast part and multipath
    jumps (a constant horizontal offset for seconds).  The fix is of the antenna: the IMU's
    position plus C_nb l, its velocity plus C_nb (w x l).  ``log`` keeps every fix's error
    (t, dN, dE, dD) [s, m] against the antenna's true position, the raw GPS accuracy."""

    def __init__(self, params, rng, noise=True, unit_rng=None, duration_s=0.0):
        self.p, self.rng, self.noise = params, rng, noise
        sh, sv = params.sigma_h_fast_m, params.sigma_v_fast_m
        ssh, ssv, tcs = params.sigma_h_slow_m, params.sigma_v_slow_m, params.tc_slow_s
        latency, vel_sigma = params.latency_s, params.sigma_vel_mps
        self.multipath = []
        if noise and unit_rng is not None:
            u = unit_rng
            if params.sigma_h_slow_range_m:
                ssh = float(u.uniform(*params.sigma_h_slow_range_m))
                ssv = ssh * params.sigma_v_slow_m / max(params.sigma_h_slow_m, 1e-9)
            if params.tc_slow_range_s:
                tcs = float(u.uniform(*params.tc_slow_range_s))
            for t0, d, size in events(u, params.multipath_per_min, params.urban, duration_s,
                                      params.multipath_m, params.multipath_s):
                az = u.uniform(0.0, 2 * math.pi)
                self.multipath.append((t0, d, size * math.cos(az), size * math.sin(az)))
            if params.latency_range_s:
                latency = float(u.uniform(*params.latency_range_s))
            total = unit_factor(u, params.unit_spread)          # this receiver's (and day's) accuracy
            vel_sigma = params.sigma_vel_mps * unit_factor(u, params.unit_spread)
            if params.sigma_h_total_m > 0:
                sh = math.sqrt(max((params.sigma_h_total_m * total) ** 2 - ssh ** 2, 0.01))
            if params.sigma_v_total_m > 0:
                sv = math.sqrt(max((params.sigma_v_total_m * total) ** 2 - ssv ** 2, 0.01))
        self.sigma_slow_h, self.tc_slow = ssh, tcs          # this unit's (for the report)
        self.latency_s = latency                            # this unit's fix epoch -> first NMEA byte [s]
        self.vel_sigma = vel_sigma                          # this unit's velocity noise [m/s]
        self.sig = np.array([[sh, sh, sv], [ssh, ssh, ssv]])
        self.tc = np.array([params.tc_fast_s, tcs])
        self.x = rng.normal(0.0, 1.0, (2, 3)) * self.sig if noise else np.zeros((2, 3))
        self.t_last = None
        self.lever = np.asarray(params.antenna_lever_arm_m, dtype=float)
        self.has_lever = bool(np.any(self.lever))
        self.log = []

    def error_ned(self, t):
        if not self.noise:
            return np.zeros(3)
        if self.t_last is not None and t > self.t_last:
            phi = np.exp(-(t - self.t_last) / self.tc)[:, None]
            self.x = phi * self.x + np.sqrt(1.0 - phi * phi) * self.sig * self.rng.normal(0.0, 1.0, (2, 3))
        self.t_last = t
        if self.p.urban and self.p.in_urban(t):
            e = self.x[0] * self.p.urban_noise_factor + self.x[1]
            for t0, d, dn, de in self.multipath:
                if t0 <= t < t0 + d:
                    e = e + np.array([dn, de, 0.0])
            return e
        return self.x.sum(axis=0)

    def quality(self, t):
        """(satellites used, HDOP) at ``t`` [s]: fewer satellites in the urban windows, a slow wander
        elsewhere; HDOP ~ 1/sqrt(satellites)."""
        p = self.p
        n = p.num_sats
        if p.urban and p.in_urban(t):
            n = p.urban_sats
        elif p.sats_variation:
            n -= int(round(p.sats_variation * 0.5 * (1.0 + math.sin(2 * math.pi * t / 420.0 + 0.7 * math.sin(t / 97.0)))))
        return n, p.hdop * math.sqrt(p.num_sats / max(n, 4))

    def fix(self, t, lat, lon, h, vel_n, c_nb=None, w_b=None):
        """(lat_deg, lon_deg, alt_msl [m], vn, ve, vd) of the antenna with errors, or None in an outage."""
        e = self.error_ned(t)
        if self.p.in_outage(t):
            return None
        rm, rn = earth.radii(lat)
        v = np.asarray(vel_n, dtype=float)
        if self.has_lever and c_nb is not None:
            lv = c_nb @ self.lever
            lat, lon, h = lat + lv[0] / (rm + h), lon + lv[1] / ((rn + h) * math.cos(lat)), h - lv[2]
            v = v + c_nb @ np.cross(w_b, self.lever)
        if self.noise:
            v = v + self.rng.normal(0.0, self.vel_sigma, 3)
        self.log.append((t, float(e[0]), float(e[1]), float(e[2])))
        return (math.degrees(lat + e[0] / (rm + h)), math.degrees(lon + e[1] / ((rn + h) * math.cos(lat))),
                h - e[2] - self.p.geoid_sep_m, float(v[0]), float(v[1]), float(v[2]))
