"""A unit's run time since power-up, kept from a wrapping tick counter (MicroPython's ``ticks_us``).

A board's ``ticks_us()`` wraps (at 2**30 on stm32: every 17.9 min); a difference of two ticks is
only meaningful through ``ticks_diff`` and only within half the period.  ``Uptime.update(now)``,
called at least every few minutes (the main loop: every pass), adds the ticks since the last call
to a millisecond count and a sub-millisecond remainder -- small integers however long the unit
runs (``ms`` overflows a small int after 12 days) -- so the run time is exact and never wraps.
"""
from mcu_twin.compat import ticks_diff


class Uptime:
    def __init__(self, power_up_us=0):
        self.last = power_up_us       # the tick [us] of the last update (power-up: the first)
        self.ms = 0                   # [ms] since power-up
        self.us = 0                   # [us] past ``ms``, 0..999

    def update(self, now_us):
        """Advance to tick ``now_us`` [us]; returns the run time in whole ms."""
        us = self.us + ticks_diff(now_us, self.last)
        self.last = now_us
        if us >= 1000:
            k = us // 1000
            self.ms += k
            us -= k * 1000
        self.us = us
        return self.ms

    def seconds(self, epoch_ms=0):
        """The run time [s] since ``epoch_ms`` [ms after power-up]: small, so float32 keeps its resolution."""
        return ((self.ms - epoch_ms) * 1000 + self.us) / 1e6
