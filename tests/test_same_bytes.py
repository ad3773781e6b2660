"""Golden outputs: ``tgins demo`` and a ``--no-noise`` ``tgins simulate --can-log`` give exactly the
bytes and report recorded here.  A change that moves the numerics by one bit fails this; a
deliberate change updates the values and says why, here and in its commit.

History: the house refactor (issue 10, a103c8d) kept every byte of 1077538 (the VCP capture,
the CAN log, the report; the UART capture gained the first status message the old demo missed).
Issue 11 changed the demo's bytes on purpose -- GPS fixes applied with their own altitude (the
vertical RMSE of this run 0.479 -> 0.415 m), a CRC-16 field closing the extended layout (2 bytes
a message) -- and left the measurement unit's CAN output as it was.  Issue 12 changed the demo on
purpose: the default drive is the realistic world (another route, the unit's errors drawn), the
navigation unit takes the unit configuration and runs the 21-state filter with GPS velocity,
standstill and the car's constraint; the ideal world's CAN output (``--scenario ideal``) is still
exactly 1077538's.  Then, on purpose: the GPS latency became error state 21 (the configuration's
0.10 s a prior the filter refines in motion) and the realistic receiver draws its latency per unit
(the world's other draws unchanged), the accelerometers' thermal residual walks with their measured
temperature, and the world's vibration lines wander in frequency (constant integer-Hz lines
phase-locked with the JSD's 1 Hz temperature reading), the receiver's accuracy is drawn per unit, and
the aiding fuses at the covariance steps: this run's horizontal RMSE 0.950 -> 1.052 m.  Issue 17
(the float32 board): the JN's latitude/longitude became two-floats in degrees (mcu_twin/twofloat.py)
and its starting fix the mean of differences from the first fix -- the same numerics on CPython,
so the float32 output bits moved (this run's horizontal RMSE 1.05225583 -> 1.05225588 m, the
counts unchanged); the measurement unit's CAN output is as it was.  Then (issue 18, found with
``tgins twin jn``): the output extrapolates by the newest sample's age on the JN's own clock, not
by the JN's uptime against the JSD's run time (two boots, two origins): 1.05226 -> 1.05292 m.
Then (issue 12's consistency work, docs/ekf.md): the JSD reads the temperature every 10 s (the first
ten a second apart) and carries dA on at its rate -- its CAN output changed for the first time since
1077538, the ideal world's too; the JN's filter has the accelerometers' thermal slopes (25 states),
keeps its magnetometer-error estimate, takes temperatures from power-up and the car's constraint as
correlated: this 100 s run (10 s scored) yaw 0.126 -> 0.211 deg, horizontal 1.0529 -> 1.0540 m.
Then (issue 18, found with ``tgins twin jsd --world``): the JSD waits one tick more than the ADC's
8 ms settling after each mux switch (``ads1282.SETTLE_WAIT_US``) -- with no margin a read served
sooner after its tick than the switch took the 63rd conversion, a temperature ~4 K off -- so each
temperature reading pauses the accelerations 2 ms longer: the CAN output changed (the ideal
world's too); this run's yaw 0.211 -> 0.196 deg, horizontal 1.0540 -> 1.0517 m.
Then the machine: a fresh install (2026-12-17: numpy 2.4.6, scipy 1.17.1) draws the realistic
world's noise ~1e-7 relative differently from the one these were recorded with -- the same
firmware gives other bytes (main at c49f24f and issue 17's allocation-free JSD give identical ones
here); the ideal world's CAN log below did not move.  This run's horizontal RMSE 1.0517214 -> 1.0517225 m,
the yaw 0.19627705 -> 0.19627712 deg.
Then (issue 12's consistency, docs/ekf.md "the body's oscillation"): the navigation filter's attitude
walk follows the gyros' net rotation over 2 s instead of |rate| dt summed, and the standstill updates
count as correlated over 1 s (config/unit.json ``filter.zupt_corr_s``) -- the JN's output changed, the
JSD's CAN output did not (the ideal world's CAN log below did not move): this 100 s run (10 s scored)
horizontal 1.0517 -> 1.0133 m, yaw 0.196 -> 0.232 deg; on the whole drive, seeds 1-10, NEES in band
>= 0.9 on 9 units (5 before).
Then (issue 17, the JN's cycle on the board): the magnetometer heading's H analytic instead of by
central differences (1e-7 relative apart): the VCP capture's float bits moved, the UART capture and
every count did not; this run's horizontal RMSE 1.01328181747 -> 1.01328181748 m, the rest of the
report to its last digit as it was; the whole drive on seed 1 NEES 0.6596 and seed 2 0.9183 as before.
Then (issue 17, the strapdown on the board's FPU, ``nav/mechanisation_thumb.py``, and the aiding in
cycles of its own): a step's rotation quaternion from the series of cos(a/2) and sin(a/2)/a below
0.05 rad (a double's rounding there); the Earth's terms (radii, gravity, Earth and transport rates)
renewed every 10 steps instead of every step, the output's extrapolation taking its radii from them;
the GPS fix, the magnetometer and standstill/the car's constraint fused in the 1st, 2nd and 3rd steps
after a covariance step (``Ekf.in_slot``) with that step's covariance, instead of all in the
covariance step's own cycle: both captures and two counts moved (heading 394 -> 395, car 370 -> 371
updates: the slots come 10-30 ms later); this 100 s run's horizontal RMSE 1.01328 -> 1.00926 m, yaw
0.2324 -> 0.2465 deg (10 s scored); the whole drive: seed 1 horizontal 1.040 -> 1.047 m, yaw
0.0695 -> 0.0709 deg, NEES 0.6596 -> 0.6613, tunnel 1.50 -> 2.01 m, seed 2 0.917 -> 0.911 m, 0.0457 -> 0.0460 deg, NEES
0.9183 -> 0.9189, tunnel 2.64 -> 2.57 m (the kernel and the Earth's terms alone: seeds 1 and 2 as before to the 4th digit).
Then (issue 17, no 10 ms cycle over 1 M instructions on a board): the GPS fix's velocity fused in a
slot of its own (``ekf.SLOT_GPS_VEL``, 20 ms after the covariance step; the magnetometer 30 ms, the
car's constraint 40 ms, ``LAG_STEPS`` 3 -> 4) instead of with the fix: both captures moved, no count
did; this run's horizontal RMSE 1.00926 -> 1.00448 m, yaw 0.2465 -> 0.2616 deg (10 s scored); the
whole drive, seeds 1-5: horizontal 1.047 / 0.911 / 2.067 / 1.167 / 1.533 -> 1.045 / 0.913 / 2.063 /
1.172 / 1.543 m, NEES 0.6613 / 0.9189 / 0.9443 / 0.9663 / 0.9680 -> 0.6613 / 0.9195 / 0.9449 / 0.9657
/ 0.9692.  (The output's extrapolation and the corrections on the board's FPU give its bytecode's
numbers: nothing moved by them.)
Then (issue 17, every JSD handler within 100 k instructions): the JSD's GPS callback only frames
the NMEA sentences, their parse runs in slices in the ticks without a CAN cycle, so a fix reaches
CAN ~6-12 ms later: both captures moved, no count did; this run's horizontal RMSE 1.00448 ->
0.99275 m, yaw 0.2616 -> 0.2563 deg; the whole drive, seeds 1-5: horizontal 1.045 / 0.913 / 2.063 /
1.172 / 1.543 -> 1.040 / 0.906 / 2.065 / 1.177 / 1.541 m, NEES 0.6613 / 0.9195 / 0.9449 / 0.9657 /
0.9692 -> 0.6619 / 0.9171 / 0.9449 / 0.9657 / 0.9710.
Then the CPU (2026-12-18): the same numpy 2.4.6 on a machine with AVX-512 gave other bytes again
(this run's horizontal RMSE 0.99275303 -> 0.99275335 m) -- numpy's vectorised transcendental
functions are chosen by the CPU at run time; with its AVX-512 paths disabled the recorded capture
came back bit for bit.  The goldens are now recorded and checked with numpy on its x86-64
baseline (``SIMD_ENV``, in a process of their own), the same on every x86-64 machine; the ideal
world's CAN log is the same there.  And on purpose (issue 12/13, docs/ekf.md): the JN fuses the
receiver's velocity from 0.3 m/s (``gps.min_speed_mps``, was 2 m/s) -- the pull-aways from rest,
where the accelerations show the heading best: speed updates 187 -> 193, this run's yaw 0.256 ->
0.121 deg (10 s scored), horizontal 0.9928 -> 0.9849 m; the whole drive, seeds 1-5: yaw 0.071 /
0.046 / 0.050 / 0.038 / 0.036 -> 0.054 / 0.046 / 0.047 / 0.037 / 0.035 deg, horizontal 1.040 /
0.906 / 2.065 / 1.177 / 1.541 -> 1.039 / 0.899 / 2.060 / 1.167 / 1.542 m, NEES 0.662 / 0.917 /
0.945 / 0.966 / 0.971 -> 0.647 / 0.918 / 0.947 / 0.963 / 0.969.
Then (issue 12, docs/ekf.md "d_mis"): the x and y gyros' misalignment to z became error states
25-26 (27 states) in place of their part of the attitude walk -- the JN's output moved, the JSD's
CAN output did not; every count as before; this run's horizontal RMSE 0.98491 -> 0.98424 m, yaw
0.1208 -> 0.1212 deg (10 s scored); the whole drive, seeds 1-5: horizontal 1.038 / 0.901 / 2.057 /
1.167 / 1.544 -> 1.055 / 0.894 / 2.029 / 1.154 / 1.531 m, NEES 0.658 / 0.901 / 0.948 / 0.960 / 0.987
-> 0.726 / 0.969 / 0.937 / 0.946 / 0.947."""
import hashlib
import json
import os
import platform
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# numpy picks its vectorised sin/cos/exp/log at run time by the CPU (AVX2, AVX-512): their last
# bits differ, and the world's noise with them.  The goldens are recorded on numpy's x86-64
# baseline (X86_V2, what every x86-64 machine running the wheel has), so they hold on any of them.
SIMD_ENV = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"}


def _tgins(*argv):
    """``tgins argv`` in a process of its own, numpy on its baseline SIMD (``SIMD_ENV``)."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("the goldens are x86-64 numpy's baseline arithmetic; this machine is %s" % platform.machine())
    r = subprocess.run([sys.executable, "-m", "tools.cli", *argv], cwd=ROOT, env=dict(os.environ, **SIMD_ENV),
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]


# tgins demo --duration 100 --no-plots (seed 1, two processes), numpy on its x86-64 baseline (SIMD_ENV)
DEMO_CAPTURE = "543d0456374fc16413e80c02eb07acdc88095ba1fd839d85b5f21262b93795a3"
DEMO_UART = "050af0cd78ba4f30ee027b71f9ef1ba8b7913ffb3b99a976ebc621807850f2d8"
DEMO_REPORT = {
    "pos_h_rmse_m": 0.9842388061776296, "pos_v_rmse_m": 1.4889801188667233, "vel_rmse_mps": 0.05451037596048786,
    "roll_rmse_deg": 0.05390938986339788, "pitch_rmse_deg": 0.024830803170001987,
    "yaw_rmse_deg": 0.12124366212148474, "pos_h_max_m": 1.1481847945199641, "nees_in_bounds_frac": 1.0,
    "data_messages": 3946, "gps_updates": 197, "heading_updates": 395, "speed_updates": 193, "zupt_updates": 0,
    "nhc_updates": 371, "rejected_updates": 0, "decoder_bad": 0, "capture_bytes": 576658,
    "status_messages": ["Waiting for data of sensors", "Start init 60 second", "EKF start"]}
# tgins simulate --scenario ideal --no-noise --duration 30 --seed 5 --can-log can.log (1077538's until issue 12's temperature schedule; issue 18's settling margin)
SIM_CAN_LOG = "2b9f4c5c6f04a1b5b101d034d8097a6e736d264f78771b70ac141fd2b723627d"


def _sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_demo_writes_the_recorded_bytes_and_report(tmp_path):
    out = tmp_path / "demo"
    _tgins("demo", "--duration", "100", "--no-plots", "--quiet", "--out", str(out))
    assert _sha(out / "capture.bin") == DEMO_CAPTURE
    assert _sha(out / "uart_capture.bin") == DEMO_UART
    rep = json.load(open(out / "report.json"))
    assert {k: rep[k] for k in DEMO_REPORT} == DEMO_REPORT


def test_simulate_no_noise_can_log_is_the_same_as_before(tmp_path):
    out = tmp_path / "sim"
    _tgins("simulate", "--scenario", "ideal", "--no-noise", "--duration", "30", "--seed", "5", "--quiet",
           "--can-log", str(out / "can.log"), "--out", str(out))
    assert _sha(out / "can.log") == SIM_CAN_LOG
