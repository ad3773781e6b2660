"""The JSD firmware inside a real MicroPython, on the identical port traffic: same requests, same CAN."""
import json
import os

import can
import pytest

from hil.replay import jsd as mpy_jsd
from hil.world import scenarios
from hil.rigs.jsd import JsdRig
from tools import cli


@pytest.fixture(scope="module")
def rig20():
    r = JsdRig(scenarios.get("ideal"), seed=4, record_hal=True)
    r.run(20.0)
    return r


def test_micropython_jsd_equals_cpython_on_20_s(rig20, tmp_path):
    res = mpy_jsd.replay(rig20, str(tmp_path / "ev.bin"))
    assert res["events"] == rig20.hal.events > 250000             # port events incl. main-loop passes
    assert res["can_frames"] == len(rig20.can.sent) > 12000          # ~6.4 frames per 10 ms cycle
    assert res["max_abs_diff"] <= 1e-6                      # float32 rounding at most (observed: identical)


def test_replay_detects_a_different_request(rig20, tmp_path):
    """Change one recorded MOSI byte: the MicroPython firmware's request no longer matches."""
    buf = rig20.hal.buf
    k = buf.index(b"S\x00\x01\x12")                          # an RDATA to ADC 0
    saved = bytes(buf[k:k + 4])
    buf[k + 3] = 0x11
    try:
        with pytest.raises(mpy_jsd.ReplayMismatch, match="MOSI"):
            mpy_jsd.replay(rig20, str(tmp_path / "ev.bin"))
    finally:
        buf[k:k + 4] = saved


def test_replay_detects_different_can_output(rig20, tmp_path):
    """Change one recorded gyro byte: the firmware's CAN output departs from the CPython run's."""
    buf = rig20.hal.buf
    k = buf.index(b"R\x00\x05\x00", len(buf) // 2)
    saved = bytes(buf[k:k + 12])
    buf[k + 5] ^= 0x40                                        # rate byte b1
    buf[k + 8] = (0xFF - (buf[k + 4] + buf[k + 5] + buf[k + 6] + buf[k + 7])) & 0xFF   # keep the checksum valid
    try:
        with pytest.raises(mpy_jsd.ReplayMismatch, match="CAN"):
            mpy_jsd.replay(rig20, str(tmp_path / "ev.bin"))
    finally:
        buf[k:k + 12] = saved


@pytest.mark.parametrize("suffix", [".asc", ".log", ".blf"])
def test_simulate_can_log_formats(tmp_path, suffix, capsys):
    log = tmp_path / ("can" + suffix)
    rc = cli.main(["simulate", "--duration", "3", "--seed", "2", "--out", str(tmp_path / "o"), "--quiet",
                   "--can-log", str(log)])
    assert rc == 0
    msgs = list(can.LogReader(str(log)))
    s = json.load(open(tmp_path / "o" / "summary.json"))
    assert len(msgs) == s["jsd"]["can_frames"] > 1000
    ids = {m.arbitration_id for m in msgs}
    assert {0x14B, 0x14C, 0x14D, 0x14F} <= ids
    assert "CAN log" in capsys.readouterr().out


def test_simulate_micropython_runtime_cli(tmp_path, capsys):
    rc = cli.main(["simulate", "--duration", "4", "--seed", "2", "--out", str(tmp_path / "o"), "--quiet",
                   "--mcu-runtime", "micropython"])
    assert rc == 0
    s = json.load(open(tmp_path / "o" / "summary.json"))
    m = s["jsd"]["micropython"]
    assert m["can_frames"] == s["jsd"]["can_frames"] and m["max_abs_diff"] <= 1e-6
    assert "MicroPython replay" in capsys.readouterr().out
    assert os.path.getsize(tmp_path / "o" / "streams" / "spi_miso_x.bin") > 10000


def test_bad_can_log_suffix_is_one_line_error(tmp_path, capsys):
    rc = cli.main(["simulate", "--duration", "1", "--out", str(tmp_path / "o"), "--can-log", str(tmp_path / "x.xyz")])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown log format" in err and len(err.strip().splitlines()) == 1


def test_the_replay_reads_records_without_allocating_the_same_as_the_recorder_wrote():
    """``hal_format.parse_into`` (the board replay's allocation-free reader) gives ``parse``'s
    tag, header values and offsets for every record kind; a value a board's small int cannot hold
    is a corrupt log, said so."""
    import random
    from hil.replay.mpy import hal_format as hf
    rnd = random.Random(4)
    h = hf.cursor()
    for tag, (fmt, per, fixed) in hf.RECORDS.items():
        for _ in range(20):
            hdr = tuple(rnd.randrange(0, 1 << (8 * min(hf.struct.calcsize("<" + c), 3))) for c in fmt[1:])
            rec = hf.record(tag, hdr, bytes((per * hdr[-1] if per else 0) + fixed))
            buf = b"\x00" * 3 + rec
            t, head, at, nxt = hf.parse(buf, 3)
            hf.parse_into(buf, 3, h)
            assert (h[0], h[1], h[2]) == (t, at, nxt) and tuple(h[3:3 + len(head)]) == head
    with pytest.raises(ValueError, match="not below 2\\*\\*30"):
        hf.parse_into(hf.record(hf.V, (1 << 40,)), 0, h)
