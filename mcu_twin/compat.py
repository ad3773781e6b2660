"""The one place that asks which Python runs the firmware.

Provides ``const``, the ``native``/``viper`` decorators (identity where the
runtime lacks them -- CPython, and the MicroPython WebAssembly ports), and the
``ticks_*`` time functions with MicroPython semantics: a tick count wraps at
``TICKS_PERIOD`` (2**30 us: every 17.9 min), so two ticks are compared only
through ``ticks_diff`` and advanced only through ``ticks_add``.  Float storage that allocates
nothing per value (``float_array``) and views of a buffer's bytes without a copy (``byte_view``):
the hot paths' tools for a board, where every float result is a heap object (issue 17).
``np``: numpy on CPython (ulab's stand-in, the only numpy ``mcu_twin`` sees), None on MicroPython.
"""
import sys
from array import array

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

TICKS_PERIOD = 1 << 30     # MicroPython's tick period on 32-bit ports (stm32, unix, webassembly)

try:
    from time import ticks_us, ticks_ms, ticks_diff, ticks_add  # noqa: F401
except ImportError:
    import time as _time

    def ticks_us():
        """Microsecond counter wrapping at ``TICKS_PERIOD``, like MicroPython's."""
        return (_time.perf_counter_ns() // 1000) % TICKS_PERIOD

    def ticks_ms():
        """Millisecond counter wrapping at ``TICKS_PERIOD``."""
        return (_time.perf_counter_ns() // 1000000) % TICKS_PERIOD

    def ticks_add(t, delta):
        """The tick ``delta`` after ``t``."""
        return (t + delta) % TICKS_PERIOD

    def ticks_diff(a, b):
        """Signed difference a - b of two wrapping tick values, in [-period/2, period/2) (MicroPython's rule)."""
        half = TICKS_PERIOD >> 1
        return ((a - b + half) % TICKS_PERIOD) - half


if IS_MICROPYTHON:     # the firmware asks no ulab of a board: its products are Thumb kernels (``*_thumb``)
    np = None
else:                  # CPython: numpy, ulab's stand-in, for the vectorised sums (``nav.covariance_numpy``)
    import numpy as np

FLOAT32 = 1.0 + 1e-8 == 1.0        # [bool] single-precision floats: a board's MicroPython
FLOAT_TYPECODE = "f" if FLOAT32 else "d"    # the array type that holds this interpreter's floats exactly


def float_array(n):
    """``n`` zeros stored as this interpreter's floats (float32 on a board, double elsewhere): a list
    of floats with no object per value, and the same numbers as one (CPython's bytes do not move)."""
    return array(FLOAT_TYPECODE, [0.0] * n)


def byte_view(buf, start, n):
    """Bytes ``start``..``start + n`` of ``buf``'s memory (an ``array``, ``bytearray``) as a
    writable bytes-like view, without a copy: made once, so a frame goes out of the array it was
    computed in (a float32 array's bytes are the little-endian float32 layout of the CAN frames on
    every target here: the STM32, x86 and ARM hosts).  ``buf`` must not be resized afterwards."""
    if sys.byteorder != "little":
        raise ValueError("byte_view: a big-endian host's arrays are not the frames' little-endian layout")
    if IS_MICROPYTHON:
        from mcu_twin.boards.memory import bytes_at
        return bytes_at(buf, start, n)
    return memoryview(buf).cast("B")[start:start + n]


if IS_MICROPYTHON:
    from gc import collect as collect_garbage  # noqa: F401
else:
    def collect_garbage():
        """A garbage collection at a time the firmware chooses (MicroPython's ``gc.collect``, issue
        17): CPython's own collector needs no schedule."""


def set_ticks_period(period):
    """CPython only, for tests: a shorter tick period (a power of two) makes a short run wrap often.
    MicroPython's period is fixed by its port."""
    global TICKS_PERIOD
    if IS_MICROPYTHON:
        raise RuntimeError("the tick period is MicroPython's own")
    TICKS_PERIOD = period
