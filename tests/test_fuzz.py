"""The parser fuzz of benchmarks/fuzz_parsers.py, short (the benchmark runs 10^6 inputs each):
no exception, no intact message lost, no message with a bad checksum or CRC accepted."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))

import fuzz_parsers  # noqa: E402

from mcu_twin.drivers import dsp3100  # noqa: E402


def test_every_parser_survives_mutated_input():
    rows = fuzz_parsers.run(3000, seed=11)
    assert len(rows) == 6
    for r in rows:
        assert r["inputs"] == 3000
        assert (r["exceptions"], r["intact_lost"], r["bad_check_accepted"]) == (0, 0, 0), r


def test_the_fuzz_catches_a_parser_that_skips_its_checksum(monkeypatch):
    def careless(self, buf, n):
        if n == 0 or n % 5:
            self.bad_length += 1
            return
        for off in range(0, n, 5):
            self.count = dsp3100.decode_count(buf[off], buf[off + 1], buf[off + 2])
            self.good += 1
    monkeypatch.setattr(dsp3100.GyroParser, "on_burst", careless)
    gyro = [r for r in fuzz_parsers.run(300, seed=3) if r["parser"].startswith("DSP")][0]
    assert gyro["bad_check_accepted"] > 0
