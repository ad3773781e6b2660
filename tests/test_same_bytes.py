"""Same bytes through the house refactor (issue 10): the outputs of ``tgins demo`` and of a
``--no-noise`` ``tgins simulate --can-log`` equal those of the code before it (commit 1077538),
whose SHA-256 and report values are written here.  A change that moves the numerics by one bit
fails this; a deliberate change updates the values and says why in its commit."""
import hashlib
import json

from mcu_twin.link import serial_frames as sf
from tools import cli

# tgins demo --duration 100 --no-plots (seed 1, two processes), at 1077538
DEMO_CAPTURE = "2e633ad2517d4652e9580383f57ab9d47ab8ebe03e70e24afe84bf09aa261876"
# its uart_capture.bin there: it missed the unit's first status message, as the demo connected its
# capture after the unit had powered up; now the host end is connected before power-up
DEMO_UART_AFTER_FIRST_MESSAGE = "5483a63583d35211b7beb078da33e3340a8ebfac951c487568ece388d1cc285f"
DEMO_REPORT = {
    "pos_h_rmse_m": 0.21622992897566842, "pos_v_rmse_m": 0.47907192231262075, "vel_rmse_mps": 0.07118706283610156,
    "roll_rmse_deg": 0.01046629239063151, "pitch_rmse_deg": 0.0027671500617276732,
    "yaw_rmse_deg": 0.008636548180148832, "pos_h_max_m": 0.4431805300991086, "nees_in_bounds_frac": 1.0,
    "data_messages": 3946, "gps_updates": 197, "heading_updates": 395, "speed_updates": 189,
    "rejected_updates": 0, "decoder_bad": 0, "capture_bytes": 568755,
    "status_messages": ["Waiting for data of sensors", "Start init 60 second", "EKF start"]}
# tgins simulate --no-noise --duration 30 --seed 5 --can-log can.log, at 1077538
SIM_CAN_LOG = "d43188e3b7d30f6deb8a504f2f197b219b168ce2ca540f29d30d0aa3062e567f"


def _sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_demo_writes_the_same_bytes_and_report_as_before(tmp_path, capsys):
    out = tmp_path / "demo"
    assert cli.main(["demo", "--duration", "100", "--no-plots", "--quiet", "--out", str(out)]) == 0
    assert _sha(out / "capture.bin") == DEMO_CAPTURE
    uart = open(out / "uart_capture.bin", "rb").read()
    first = sf.status_message(sf.STATUS_WAITING)
    assert uart.startswith(first) and hashlib.sha256(uart[len(first):]).hexdigest() == DEMO_UART_AFTER_FIRST_MESSAGE
    rep = json.load(open(out / "report.json"))
    assert {k: rep[k] for k in DEMO_REPORT} == DEMO_REPORT


def test_simulate_no_noise_can_log_is_the_same_as_before(tmp_path, capsys):
    out = tmp_path / "sim"
    assert cli.main(["simulate", "--no-noise", "--duration", "30", "--seed", "5", "--quiet",
                     "--can-log", str(out / "can.log"), "--out", str(out)]) == 0
    assert _sha(out / "can.log") == SIM_CAN_LOG
