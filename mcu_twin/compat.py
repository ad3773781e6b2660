"""The one place that asks which Python runs the firmware.

Provides ``const``, the ``native``/``viper`` decorators (identity where the
runtime lacks them -- CPython, and the MicroPython WebAssembly ports), and the
``ticks_*`` time functions with MicroPython semantics.
"""
import sys

IS_MICROPYTHON = sys.implementation.name == "micropython"

try:
    from micropython import const  # noqa: F401
except ImportError:  # CPython
    def const(x):
        """Compile-time constant on MicroPython; identity elsewhere."""
        return x


def _identity(f):
    return f


try:
    import micropython as _mp
    native = getattr(_mp, "native", _identity)
    viper = getattr(_mp, "viper", _identity)
except ImportError:
    native = _identity
    viper = _identity

try:
    from time import ticks_us, ticks_ms, ticks_diff, ticks_add  # noqa: F401
except ImportError:
    import time as _time

    _TICKS_PERIOD = 1 << 30
    _TICKS_HALF = _TICKS_PERIOD >> 1

    def ticks_us():
        """Microsecond counter wrapping at 2**30, like MicroPython's."""
        return (_time.perf_counter_ns() // 1000) & (_TICKS_PERIOD - 1)

    def ticks_ms():
        """Millisecond counter wrapping at 2**30."""
        return (_time.perf_counter_ns() // 1000000) & (_TICKS_PERIOD - 1)

    def ticks_add(t, delta):
        return (t + delta) & (_TICKS_PERIOD - 1)

    def ticks_diff(a, b):
        """Signed difference a - b of two wrapping tick values."""
        d = (a - b) & (_TICKS_PERIOD - 1)
        return d - _TICKS_PERIOD if d >= _TICKS_HALF else d
