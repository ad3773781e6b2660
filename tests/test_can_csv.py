"""The demo's CAN log (``hil.rigs.can_csv``) is python-can's CSV, byte for byte."""
import random

import can

from hil.rigs.can_csv import CsvFrameLog
from hil.rigs.jsd import JsdRig
from hil.world import scenarios


def _frames(n, seed=0):
    rng = random.Random(seed)
    t = 0
    out = [(0, 0x000, b""), (1, 0x7FF, bytes(8)), (999_999_999_999, 0x14B, b"\xff" * 8)]
    for _ in range(n):
        t += rng.randrange(1, 3_000_000)
        out.append((t, rng.randrange(0x800), bytes(rng.randrange(256) for _ in range(rng.randrange(9)))))
    return out


def test_the_same_bytes_as_python_cans_writer(tmp_path):
    frames = _frames(2000)
    ours = CsvFrameLog(str(tmp_path / "ours.csv"))
    theirs = can.io.CSVWriter(str(tmp_path / "theirs.csv"))
    for t_ns, cid, data in frames:
        ours.frame(t_ns, cid, data)
        theirs.on_message_received(can.Message(arbitration_id=cid, data=data, is_extended_id=False, timestamp=t_ns / 1e9))
    ours.stop()
    theirs.stop()
    a, b = (tmp_path / "ours.csv").read_bytes(), (tmp_path / "theirs.csv").read_bytes()
    assert a == b and a.count(b"\n") == len(frames) + 1
    back = list(can.io.CSVReader(str(tmp_path / "ours.csv")))
    assert [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in back] == [(t / 1e9, c, d) for t, c, d in frames]


def test_the_jsd_rigs_csv_log_is_what_it_sent(tmp_path):
    """2 s of the drive: the log's frames are the port's, stamped with their send time."""
    rig = JsdRig(scenarios.get("drive"), 1, can_log=str(tmp_path / "can.csv"))
    rig.run(2.0)
    rig.close()
    back = [(round(m.timestamp * 1e9), m.arbitration_id, bytes(m.data)) for m in can.io.CSVReader(str(tmp_path / "can.csv"))]
    assert back == [(t, c, d) for t, c, d in rig.can.sent] and len(back) > 500
    assert rig.can.log is None            # closed: nothing more is written
