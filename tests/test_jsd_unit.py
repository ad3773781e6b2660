"""The measurement unit (JSD twin) on the simulated world: corrections exact, timing, faults."""
import collections
import math

import numpy as np
import pytest
from scipy import signal

from hil.world import scenarios
from hil.world import sensors
from hil.world.clock import NS_PER_S
from hil.rigs.jsd import JsdRig
from hil.world.trajectory import RunningIntegral
from mcu_twin.drivers import ads1282 as adsp, dsp3100
from mcu_twin.dsp import fir, sem
from mcu_twin.link import can_frames as cf

DEG = math.pi / 180.0


def _frames(rig, can_id):
    return [(t, cf.unpack(i, d)) for t, i, d in rig.can.sent if i == can_id]


def _can_samples(rig):
    """(cycles, 6): acc x y z [g], gyro x y z [deg/s] from frames 0x14B-0x14D."""
    a, b, c = (_frames(rig, i) for i in (cf.ID_ACC_XY, cf.ID_ACC_Z_GYR_X, cf.ID_GYR_YZ))
    return np.array([[p[1][0], p[1][1], q[1][0], q[1][1], r[1][0], r[1][1]] for p, q, r in zip(a, b, c)])


class _Instrumented:
    """Records on the device side what the firmware was given: gyro frames and ADC reads."""

    def __init__(self, rig):
        w = rig.world
        self.gyro = [[] for _ in range(3)]     # (sample time [s], arrival [ns])
        for i, g in enumerate(w.gyros):
            orig = g.frames
            char = dsp3100.BITS_PER_CHAR * NS_PER_S / dsp3100.BAUD

            def frames(integ, t_end, orig=orig, i=i):
                t_ns, fr, y = orig(integ, t_end)
                for t in t_ns.tolist():
                    self.gyro[i].append((t / NS_PER_S, t + int(round(5 * char)) + int(round(char))))
                return t_ns, fr, y
            g.frames = frames
        self.adc = []                          # (t_ns, conversion n, bank phase)
        bank = rig.unit.adc
        orig_drdy = bank.on_drdy

        def on_drdy(i):
            if i == 0:
                self.adc.append((w.clock.now_ns, w.adcs[0].latest_conversion(w.clock.now_ns), bank.phase))
            orig_drdy(i)
        bank.on_drdy = on_drdy
        self.pushed = []                       # tick time [ns] of every sample pushed into the FIR
        dec = rig.unit.dec
        orig_push = dec.push

        def push(x):
            self.pushed.append(w.clock.now_ns)
            return orig_push(x)
        dec.push = push


def _reference(sc, ins, gyro_periods, t_end):
    """The firmware's inputs as exact truth would give them: per pushed tick, each gyro's
    latest frame interval through the sensor's inverse SEM and the firmware's SEM (no
    quantisation), and the mean specific force over the conversion the last read returned."""
    tr = sc.trajectory()
    integ_w, integ_f = RunningIntegral("w"), RunningIntegral("f")
    ch = tr.cursor().advance_to(int(round(t_end * 1000)) + 5)
    integ_w.extend(ch)
    integ_f.extend(ch)
    ts_g = sensors.sem_ts(sem.THESIS_GYRO)
    m_g = np.linalg.inv(ts_g)
    pushed = np.array(ins.pushed)
    x = np.zeros((len(pushed), 6))
    # gyros: y_i = [M w(own interval)]_i + b_i, then u = T S (y - b)
    y = np.zeros((len(pushed), 3))
    for i in range(3):
        tj = np.array([a for a, _ in ins.gyro[i]])
        arr = np.array([b for _, b in ins.gyro[i]])
        j = np.searchsorted(arr, pushed, side="right") - 1
        w = integ_w.mean(tj[j], gyro_periods[i]) / DEG
        y[:, i] = w @ m_g[i]
    x[:, 3:] = y @ ts_g.T
    # accelerometers: the newest channel-1 read before each tick
    reads = [(t, n) for t, n, ph in ins.adc if ph == adsp.P_ACC]
    rt = np.array([t for t, _ in reads])
    rn = np.array([n for _, n in reads])
    k = np.searchsorted(rt, pushed, side="left") - 1
    n = rn[k]
    t_conv = (n * 125_000 + ins.adc_phase) / NS_PER_S
    x[:, :3] = integ_f.mean(t_conv, 125e-6) / sensors.G0
    return pushed, x


@pytest.fixture(scope="module")
def no_noise_run():
    sc = scenarios.get("ideal")
    sc.thermal.t_start_c = sc.thermal.t_steady_c          # "after warm-up": no thermal transient
    rig = JsdRig(sc, seed=3, noise=False)
    ins = _Instrumented(rig)
    ins.adc_phase = rig.world.adcs[0].phase_ns
    rig.run(95.0)                                         # static + first acceleration and turn
    return sc, rig, ins


def test_no_noise_can_output_is_truth_through_the_same_fir(no_noise_run):
    sc, rig, ins = no_noise_run
    periods = [g.period_s for g in rig.world.gyros]
    pushed, x_ref = _reference(sc, ins, periods, 95.0)
    h = np.array(fir.design(), dtype=float)
    ref = signal.lfilter(h, 1.0, x_ref, axis=0)[fir.DECIMATION - 1::fir.DECIMATION]
    got = _can_samples(rig)
    assert len(got) == len(ref)
    settled = slice(10, None)                             # the FIR's first 51 samples start from zero
    acc_err = np.abs(got[settled, :3] - ref[settled, :3]).max()
    gyr_err = np.abs(got[settled, 3:] - ref[settled, 3:]).max()
    speed = np.linalg.norm(rig.world.chunk.vel_n[-1])
    assert speed > 5.0                                    # the run covered motion, not only rest
    assert acc_err <= 1e-5, acc_err
    assert gyr_err <= dsp3100.LSB_DPS, gyr_err / dsp3100.LSB_DPS


def test_exactly_100_frames_per_second_per_id(no_noise_run):
    _, rig, _ = no_noise_run
    for can_id in (cf.ID_ACC_XY, cf.ID_ACC_Z_GYR_X, cf.ID_GYR_YZ, cf.ID_TIME, cf.ID_MAG_XY, cf.ID_MAG_ZZ):
        t = np.array([f[0] for f in _frames(rig, can_id)])
        assert np.all(np.abs(np.diff(t) - 10_000_000) <= 1000), hex(can_id)     # every 10 ms, locked to the tick
        assert sum((t >= 50e9) & (t < 60e9)) == 1000
    run_ms = np.array([f[1][0] for f in _frames(rig, cf.ID_TIME)])
    t = np.array([f[0] for f in _frames(rig, cf.ID_TIME)])
    assert np.all(run_ms == t // 1_000_000)


def test_slow_data_only_when_new(no_noise_run):
    _, rig, _ = no_noise_run
    slow = collections.Counter(v[1][0] for v in _frames(rig, cf.ID_SLOW))
    secs = 95.0 - 1.0
    assert abs(slow[cf.SLOW_STATUS] - secs) <= 3                                # 1 Hz
    for tcode in (cf.SLOW_TEMP_X, cf.SLOW_TEMP_Y, cf.SLOW_TEMP_Z):
        assert abs(slow[tcode] - (10 + (secs - 10.0) / 10.0)) <= 1               # 1 Hz for 10 s, then every 10 s (docs/jsd.md)
    for tcode in (cf.SLOW_LAT, cf.SLOW_LON, cf.SLOW_ALT, cf.SLOW_GPS_TIME, cf.SLOW_SPEED):
        assert abs(slow[tcode] - 5 * (secs - 3)) <= 15                          # 5 Hz once the GPS is set up
    lat = [v[1][0] for v in _frames(rig, cf.ID_LAT_F64)]
    assert abs(lat[-1] - 50.087) < 0.01 and len(lat) == slow[cf.SLOW_LAT]
    temps = [v[1][1] for v in _frames(rig, cf.ID_SLOW) if v[1][0] == cf.SLOW_TEMP_Z]
    assert abs(temps[-1] - 39.85) < 0.01


def test_fir_group_delay_is_25_ms_in_the_unit(no_noise_run):
    assert no_noise_run[1].unit.dec.group_delay_s() == 0.025


def _run_against_reference(unit_kwargs=None, noise=False, seconds=40.0, over=None):
    """Run the unit; return (CAN samples, reference through the FIR) after the FIR settled.

    With ``noise`` the reference is built from the raw values the sensor models produced
    (true value + injected error, before quantisation): the residual vs. truth is then
    exactly what the error model injected, seen through the firmware's SEM."""
    sc = scenarios.get("ideal")
    sc.thermal.t_start_c = sc.thermal.t_steady_c
    for k, v in (over or {}).items():
        sc.override(k, v)
    rig = JsdRig(sc, seed=3, noise=noise, unit_kwargs=unit_kwargs)
    ins = _Instrumented(rig)
    ins.adc_phase = rig.world.adcs[0].phase_ns
    raw_y = [[] for _ in range(3)]
    if noise:
        for i, g in enumerate(rig.world.gyros):
            inner = g.frames

            def frames(integ, t_end, inner=inner, i=i):
                t_ns, fr, y = inner(integ, t_end)
                raw_y[i].extend(y.tolist())
                return t_ns, fr, y
            g.frames = frames
        raw_acc = []
        bank = rig.unit.adc
        inner_drdy = bank.on_drdy

        def on_drdy(i, inner_drdy=inner_drdy):
            if i == 0 and bank.phase == adsp.P_ACC:
                n = rig.world.adcs[0].latest_conversion(rig.world.clock.now_ns)
                raw_acc.append([a.raw_g[min(n - a.n0, len(a.raw_g) - 1)] for a in rig.world.adcs])
            inner_drdy(i)
        bank.on_drdy = on_drdy
    rig.run(seconds)
    pushed, x = _reference(sc, ins, [g.period_s for g in rig.world.gyros], seconds)
    if noise:
        ts_g, ts_a = sensors.sem_ts(sem.THESIS_GYRO), sensors.sem_ts(sem.THESIS_ACC)
        for i in range(3):
            arr = np.array([b for _, b in ins.gyro[i]])
            j = np.searchsorted(arr, pushed, side="right") - 1
            x[:, 3 + i] = np.array(raw_y[i])[j]
        x[:, 3:] = (x[:, 3:] - np.array(sem.THESIS_GYRO[1])) @ ts_g.T
        rt = np.array([t for t, _, ph in ins.adc if ph == adsp.P_ACC])
        k = np.searchsorted(rt, pushed, side="left") - 1
        x[:, :3] = (np.array(raw_acc)[k] - np.array(sem.THESIS_ACC[1])) @ ts_a.T
    ref = signal.lfilter(np.array(fir.design(), dtype=float), 1.0, x, axis=0)[fir.DECIMATION - 1::fir.DECIMATION]
    return _can_samples(rig)[10:], ref[10:], rig


def test_the_exactness_check_can_fail():
    """Firmware constants that slip by 2e-5 g / 2 gyro LSB are caught by the same bounds."""
    s, b, a = sem.THESIS_ACC
    sg, bg, ag = sem.THESIS_GYRO
    got, ref, _ = _run_against_reference({"sem_acc": (s, (b[0], b[1], b[2] + 2e-5), a),
                                          "sem_gyro": (sg, (bg[0] + 2 * dsp3100.LSB_DPS, bg[1], bg[2]), ag)})
    assert np.abs(got[:, :3] - ref[:, :3]).max() > 1e-5
    assert np.abs(got[:, 3:] - ref[:, 3:]).max() > dsp3100.LSB_DPS


def test_with_noise_the_residual_is_what_the_error_model_injected():
    got, ref, rig = _run_against_reference(noise=True, over={"accel.temp_noise_k": 0.0})
    assert np.abs(got[:, :3] - ref[:, :3]).max() <= 1e-5
    assert np.abs(got[:, 3:] - ref[:, 3:]).max() <= dsp3100.LSB_DPS
    # and that residual is not small: the injected errors are far above the bounds
    _, clean, _ = _run_against_reference(noise=False)
    assert np.abs(got[:, 3:] - clean[:, 3:]).std() > 50 * dsp3100.LSB_DPS


# ------------------------------------------------------------------ faults
def test_gyro_checksum_errors_are_counted_and_skipped():
    sc = scenarios.get("ideal")
    sc.faults.gyro_checksum_error_rate = 0.01
    rig = JsdRig(sc, seed=2)
    rig.run(10.0)
    for g, p in zip(rig.world.gyros, rig.unit.gyro):
        assert p.bad_checksum > 0 and g.bad_frames_sent - 1 <= p.bad_checksum <= g.bad_frames_sent
    t = np.array([f[0] for f in _frames(rig, cf.ID_GYR_YZ)])
    assert np.all(np.diff(t) == 10_000_000)                      # output keeps its rhythm


def test_dead_adc_is_reported_and_the_other_axes_flow():
    sc = scenarios.get("ideal")
    sc.faults.dead_adc = 0
    rig = JsdRig(sc, seed=2)
    rig.run(8.0)
    u = rig.unit
    assert u.adc.failed == 0b001
    acc = _can_samples(rig)[-50:, :3]
    assert np.all(acc[:, 0] == 0.0)                              # the dead axis is reported as 0 ...
    assert np.all(acc[:, 2] < -0.99) and np.abs(acc[:, 1]).max() < 2e-3   # ... and leaks into no other
    status = [v[1][1] for v in _frames(rig, cf.ID_SLOW) if v[1][0] == cf.SLOW_STATUS]
    assert status and status[-1] == cf.STATUS_ADC_X
    assert len(_frames(rig, cf.ID_ACC_XY)) > 600


def test_adc_that_stops_is_reinitialised_within_32_ms():
    sc = scenarios.get("ideal")
    sc.faults.adc_stops_axis, sc.faults.adc_stops_at_s = 1, 4.0
    rig = JsdRig(sc, seed=2)
    times = []
    bank = rig.unit.adc
    inner = bank.reinit
    bank.reinit = lambda: (times.append(rig.world.clock.now_ns), inner())
    rig.run(8.0)
    assert times and 0 < times[0] - 4.0e9 <= 33e6
    assert bank.failed == 0b010 and bank.state == adsp.S_RUN
    t = np.array([f[0] for f in _frames(rig, cf.ID_ACC_XY)])
    assert t.max() > 7.9e9                                       # the unit kept sending


def test_can_bus_off_stops_sending_and_recovers():
    rig = JsdRig(scenarios.get("ideal"), seed=2, can_faults=((5.0, 1.0),))
    rig.run(9.0)
    u = rig.unit
    t = np.array([f[0] for f in _frames(rig, cf.ID_ACC_XY)])
    # 100 cycles in the 1 s fault: one retry every 100 ms errors, the rest are skipped
    assert 9 <= u.tx.errors <= 11 and u.tx.cycles_skipped + u.tx.errors in (99, 100, 101)
    assert not np.any((t >= 5.0e9) & (t < 6.0e9))                # silent while the bus is off
    assert np.any((t >= 6.0e9) & (t < 6.25e9))                   # resumes within the 100 ms retry
    assert np.all(np.diff(t[t > 6.3e9]) == 10_000_000)


def test_imu_only_mode_sends_inertial_frames_only():
    rig = JsdRig(scenarios.get("ideal"), seed=2, imu_only=True)
    rig.run(4.0)
    ids = {i for _, i, _ in rig.can.sent}
    assert {cf.ID_ACC_XY, cf.ID_ACC_Z_GYR_X, cf.ID_GYR_YZ, cf.ID_TIME, cf.ID_SLOW} <= ids
    assert not ids & {cf.ID_MAG_XY, cf.ID_MAG_ZZ, cf.ID_LAT_F64, cf.ID_LON_F64}
    assert {cf.unpack(cf.ID_SLOW, d)[0] for _, i, d in rig.can.sent if i == cf.ID_SLOW} == {121, 122, 123, 124}


# ------------------------------------------------------------------ parameters file, CAN bus
def test_parameters_file_replaces_the_thesis_constants(tmp_path):
    import json
    from tools import twin_params
    s, b, a = sem.THESIS_ACC
    p = tmp_path / "params.json"
    p.write_text(json.dumps({"accel": {"S": s, "b": [b[0], b[1], b[2] + 0.001],
                                       "T": [[1, 0, 0], [a[0], 1, 0], [a[1], a[2], 1]]},
                             "fir": "kaiser_b3"}))
    kw = twin_params.load(str(p))
    assert kw["sem_acc"][1][2] == b[2] + 0.001 and kw["fir_design"] == "kaiser_b3"
    base = JsdRig(scenarios.get("ideal"), seed=1, noise=False)
    base.run(3.0)
    mod = JsdRig(scenarios.get("ideal"), seed=1, noise=False, unit_kwargs=kw)
    mod.run(3.0)
    za = _can_samples(base)[-20:, 2]
    zb = _can_samples(mod)[-20:, 2]
    # u_z = S_z (y_z - b_z): a bias 1 mg higher lowers z by S_z * 1 mg
    assert np.allclose(zb - za, -s[2] * 0.001, atol=2e-6)
    for bad, msg in (({"accel": {"S": [1, 1]}}, "accel"), ({"fir": "boxcar"}, "fir"), ({"nope": 1}, "unknown"),
                     ({"gyro": {"S": [1, 1, 1], "b": [0, 0, 0], "T": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}}, "lower")):
        p.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=msg):
            twin_params.load(str(p))


def test_frames_go_onto_a_python_can_bus(tmp_path):
    import can
    from tools import cli
    rx = can.Bus(interface="virtual", channel="tgins-bus-test")
    try:
        rc = cli.main(["simulate", "--duration", "2", "--out", str(tmp_path / "o"), "--quiet",
                       "--can-interface", "virtual", "--can-channel", "tgins-bus-test"])
        assert rc == 0
        got = []
        while True:
            m = rx.recv(0.2)
            if m is None:
                break
            got.append(m)
    finally:
        rx.shutdown()
    assert len(got) > 500 and {m.arbitration_id for m in got} >= {0x14B, 0x14C, 0x14D, 0x14F}
    assert all(not m.is_extended_id and m.dlc == 8 for m in got)


# ---------------------------------------------------------------- the temperature correction at every temperature
def _drift_run(name, t_start_c, seconds=40.0):
    sc = scenarios.get(name)
    if t_start_c is not None:
        sc.thermal.t_start_c = t_start_c
    rig = JsdRig(sc, seed=3, noise=False)
    ins = _Instrumented(rig)
    ins.adc_phase = rig.world.adcs[0].phase_ns
    held = []                                   # the firmware's dA(tau) [V] at each pushed sample
    dec, push = rig.unit.dec, rig.unit.dec.push

    def record_push(x):
        held.append(list(rig.unit.d_ext))          # the correction the tick used (extrapolated)
        return push(x)
    dec.push = record_push
    rig.run(seconds)
    return sc, rig, ins, np.array(held)


@pytest.mark.parametrize("name,t_start_c", [("ideal", 25.0), ("ideal", 55.0), ("thermal", None)])
def test_the_temperature_correction_leaves_only_the_readings_lag(name, t_start_c):
    """Issue 16's defect: with the errors off, the CAN accelerations left the truth by 22-25 ug
    during the warm-up.  It is no model mismatch: the world drifts with the true temperature at
    each conversion, the firmware removes the drift of its newest temperature reading, then (issue
    12) carried on at its rate -- a sawtooth of up to 1 s of warming before the second reading,
    the extrapolation's error after (docs/jsd.md sizes it).
    Here: a cold start (25 degC), a hot one (55 degC) and the +-15 degC sweep.  Predicting that lag
    from the true temperature and the firmware's held correction leaves <= 1 ug; and the error stays
    within the bound the lag's physics gives: |dA'(T)| * max|dT/dt| * (1 s + the reading's age)."""
    sc, rig, ins, held = _drift_run(name, t_start_c)
    periods = [g.period_s for g in rig.world.gyros]
    pushed, x_ref = _reference(sc, ins, periods, 40.0)
    reads = [(t, n) for t, n, ph in ins.adc if ph == adsp.P_ACC]
    rt, rn = np.array([t for t, _ in reads]), np.array([n for _, n in reads])
    t_conv = (rn[np.searchsorted(rt, pushed, side="left") - 1] * 125_000 + ins.adc_phase) / NS_PER_S
    tau = (sc.thermal.temperature_c(t_conv) + adsp.KELVIN_OFFSET) * sensors.TEMP_V_PER_K
    world = np.column_stack([sensors.temp_drift_v(p, sc.accel.tau_ref_v, tau) for p in sc.accel.temp_poly])
    ts = sensors.sem_ts(sem.THESIS_ACC)
    lag = (world - held) / sensors.ACC_V_PER_G @ ts.T                     # [g] through the firmware's SEM
    h = np.array(fir.design(), dtype=float)
    through = lambda x: signal.lfilter(h, 1.0, x, axis=0)[fir.DECIMATION - 1::fir.DECIMATION]   # noqa: E731
    got = _can_samples(rig)[:, :3]
    settled = slice(10, None)
    raw = np.abs(got - through(x_ref[:, :3]))[settled]
    model = np.abs(got - through(x_ref[:, :3] + lag))[settled]
    assert model.max() <= 1e-6, model.max(axis=0)
    # the bound from the physics: the drift's slope, the warming rate, 1 s between readings + 60 ms
    T = sc.thermal.temperature_c(np.arange(0.0, 40.0, 0.01))
    tau_t = (T + adsp.KELVIN_OFFSET) * sensors.TEMP_V_PER_K
    slope = np.column_stack([np.gradient(sensors.temp_drift_v(p, sc.accel.tau_ref_v, tau_t), T) for p in sc.accel.temp_poly])
    rate = np.abs(np.gradient(T, 0.01)).max()
    bound = (np.abs(slope).max(axis=0) / sensors.ACC_V_PER_G) @ np.abs(ts).T * rate * 1.06
    assert np.all(raw.max(axis=0) <= bound), (raw.max(axis=0), bound)
    assert raw.max() > 5e-6                 # the lag is there (the check can fail): 30-120 ug on y
