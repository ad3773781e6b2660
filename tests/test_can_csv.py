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


def test_the_reader_parses_as_python_cans(tmp_path):
    """Data, remote and error frames, extended ids, CRLF line ends: the same records as can.io.CSVReader's."""
    from hil.rigs.can_csv import CsvFrameReader
    rng = random.Random(5)
    w = can.io.CSVWriter(str(tmp_path / "x.csv"))
    for i in range(500):
        ext = rng.random() < 0.2
        w.on_message_received(can.Message(
            timestamp=1.7e9 + i * 0.001 if i % 2 else i * 1e-3, arbitration_id=rng.randrange(0x20000000 if ext else 0x800),
            is_extended_id=ext, is_remote_frame=rng.random() < 0.05, is_error_frame=rng.random() < 0.05,
            data=bytes(rng.randrange(256) for _ in range(rng.randrange(9)))))
    w.stop()
    text = (tmp_path / "x.csv").read_bytes()
    (tmp_path / "crlf.csv").write_bytes(text.replace(b"\n", b"\r\n"))
    (tmp_path / "empty.csv").write_bytes(text.split(b"\n")[0] + b"\n")
    for name in ("x.csv", "crlf.csv", "empty.csv"):
        ours = list(CsvFrameReader(str(tmp_path / name)))
        theirs = [(m.timestamp, m.arbitration_id, m.is_remote_frame, m.is_error_frame, bytes(m.data))
                  for m in can.io.CSVReader(str(tmp_path / name))]
        assert ours == theirs and len(ours) == (0 if name == "empty.csv" else 500)


def test_a_damaged_csv_log_is_one_clear_error(tmp_path):
    import pytest
    from hil.rigs.can_replay import CanLogError, read_log
    p = tmp_path / "bad.csv"
    p.write_text("timestamp,arbitration_id,extended,remote,error,dlc,data\n0.001,0x14b,0,0,0,8,AAAAAAAAAAA=\n0.002,0x14b,0\n")
    with pytest.raises(CanLogError, match="unreadable line"):
        list(read_log(str(p)))
    with pytest.raises(CanLogError, match="cannot read CAN log"):
        list(read_log(str(tmp_path / "missing.csv")))
