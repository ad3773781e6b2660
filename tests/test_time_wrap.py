"""Wrap-safe time (issue 11): a board's tick counter wraps (2**30 us on stm32: every 17.9 min);
the units compare ticks only through ``ticks_diff`` and count their run time from them, so a
run whose clock wraps gives exactly the bytes of one whose clock does not."""
import pytest

from hil.rigs.system import SystemRig
from hil.world import scenarios
from mcu_twin import compat
from mcu_twin.nav.mechanisation import Mechanisation
from mcu_twin.uptime import Uptime


def _run(period, offset_us, seconds=100.0):
    compat.set_ticks_period(period)
    try:
        rig = SystemRig(scenarios.get("ideal"), seed=2, jn_kwargs={"layout": "extended", "init_s": 20.0},
                        tick_offset_us=offset_us)
        vcp = bytearray()
        rig.connect("vcp", lambda t, d: vcp.extend(d))
        rig.run(seconds)
        rig.close()
        return bytes(vcp), [(i, d) for _, i, d in rig.jsd.can.sent]
    finally:
        compat.set_ticks_period(1 << 30)


def test_a_clock_that_wraps_several_times_gives_the_same_output():
    period = 1 << 24                                   # 16.8 s: a 100 s run wraps six times
    vcp0, can0 = _run(1 << 30, 0)
    vcp1, can1 = _run(period, period - 3_000_000)      # power-up 3 s before the first wrap
    assert len(vcp0) > 500_000 and len(can0) > 60_000
    assert can1 == can0
    assert vcp1 == vcp0


def test_the_wrap_check_can_fail():
    """Plain subtraction of wrapped ticks (what the units did before) breaks at the wrap."""
    compat.set_ticks_period(1 << 24)
    try:
        a, b = (1 << 24) - 500, 700                    # 1200 us apart, across the wrap
        assert compat.ticks_diff(b, a) == 1200 and b - a < 0
        assert compat.ticks_add(a, 1200) == b
    finally:
        compat.set_ticks_period(1 << 30)


def test_uptime_counts_exact_milliseconds_across_wraps():
    compat.set_ticks_period(1 << 20)
    try:
        up = Uptime(power_up_us=(1 << 20) - 10)
        t, total = (1 << 20) - 10, 0
        for step in [333] * 10000 + [999, 1, 1000, 524287]:
            t = compat.ticks_add(t, step)
            total += step
            up.update(t)
            assert up.ms == total // 1000 and up.us == total % 1000
        assert up.seconds() == total / 1e6 and total > 3 * (1 << 20)
    finally:
        compat.set_ticks_period(1 << 30)


def test_moving_the_filter_epoch_moves_every_time_it_keeps():
    m = Mechanisation()
    m.init(149.0, 0.87, 0.25, 300.0, 0.0, 0.0, 1.0, (0.0, 0.0, 0.0))
    f = (0.0, 0.0, -9.81)
    for k in range(1, 101):
        m.step(149.0 + k / 100, (0.0, 0.0, 0.01), f)
    before = m.position_at(149.5)
    m.rebase(100)
    assert m.t == pytest.approx(50.0, abs=1e-12) and m.position_at(49.5) == before
