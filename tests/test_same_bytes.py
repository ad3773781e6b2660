"""Golden outputs: ``tgins demo`` and a ``--no-noise`` ``tgins simulate --can-log`` give exactly the
bytes and report recorded here.  A change that moves the numerics by one bit fails this; a
deliberate change updates the values and says why, here and in its commit.

History: the house refactor (issue 10, a103c8d) kept every byte of 1077538 (the VCP capture,
the CAN log, the report; the UART capture gained the first status message the old demo missed).
Issue 11 changed the demo's bytes on purpose -- GPS fixes applied with their own altitude (the
vertical RMSE of this run 0.479 -> 0.415 m), a CRC-16 field closing the extended layout (2 bytes
a message) -- and left the measurement unit's CAN output as it was."""
import hashlib
import json

from tools import cli

# tgins demo --duration 100 --no-plots (seed 1, two processes)
DEMO_CAPTURE = "769eeaebcea430f2353aec11fdd29a3d3ef1f7d67435b453caae266d9b4d4c2c"
DEMO_UART = "7cc01f3cf8759150bb4a19997b2a8434bb4e856f76c5197eb710db4cee1b947e"
DEMO_REPORT = {
    "pos_h_rmse_m": 0.21612871286335583, "pos_v_rmse_m": 0.4149968245420974, "vel_rmse_mps": 0.0702327238615707,
    "roll_rmse_deg": 0.010490606222112264, "pitch_rmse_deg": 0.0027672815909290647,
    "yaw_rmse_deg": 0.008667028239000587, "pos_h_max_m": 0.4418585752675357, "nees_in_bounds_frac": 1.0,
    "data_messages": 3946, "gps_updates": 198, "heading_updates": 395, "speed_updates": 189,
    "rejected_updates": 0, "decoder_bad": 0, "capture_bytes": 576658,
    "status_messages": ["Waiting for data of sensors", "Start init 60 second", "EKF start"]}
# tgins simulate --no-noise --duration 30 --seed 5 --can-log can.log: as at 1077538
SIM_CAN_LOG = "d43188e3b7d30f6deb8a504f2f197b219b168ce2ca540f29d30d0aa3062e567f"


def _sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_demo_writes_the_recorded_bytes_and_report(tmp_path, capsys):
    out = tmp_path / "demo"
    assert cli.main(["demo", "--duration", "100", "--no-plots", "--quiet", "--out", str(out)]) == 0
    assert _sha(out / "capture.bin") == DEMO_CAPTURE
    assert _sha(out / "uart_capture.bin") == DEMO_UART
    rep = json.load(open(out / "report.json"))
    assert {k: rep[k] for k in DEMO_REPORT} == DEMO_REPORT


def test_simulate_no_noise_can_log_is_the_same_as_before(tmp_path, capsys):
    out = tmp_path / "sim"
    assert cli.main(["simulate", "--no-noise", "--duration", "30", "--seed", "5", "--quiet",
                     "--can-log", str(out / "can.log"), "--out", str(out)]) == 0
    assert _sha(out / "can.log") == SIM_CAN_LOG
