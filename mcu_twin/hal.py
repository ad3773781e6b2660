"""What the firmware sees of hardware: the port interface.

The firmware units get these objects handed in; they never create hardware
themselves.  ``hil.world.wires`` binds them to the simulated devices (or to real
pyserial ports / python-can buses), ``boards/`` binds them to ``pyb``/``machine``
on a MicroPython board.  Every method is small and non-blocking, and every
callback runs in "interrupt context": it must not allocate; it copies into a
preallocated buffer and sets a flag that the main-loop step serves.

Interfaces (duck-typed; these classes document the contract and give the
defaults a binding may reuse):

* ``Uart``: ``write(buf)``; ``set_baud(baud)``; ``on_rx(cb)`` (``rx_handler()`` returns it) with
  ``cb(buf, n)`` called once per received burst (an idle-line interrupt:
  the bytes since the line went busy, ``buf[0:n]``; ``buf`` is owned by the
  port and only valid during the call).
* ``Spi``: ``transfer(cs, tx, rx, n)`` -- full-duplex, ``n`` bytes, chip
  select ``cs`` (an index) asserted for the duration.
* ``Pin``: ``value()``, ``value(v)``, ``on_falling(cb)`` with ``cb(pin_id)``.
* ``Can``: ``send(can_id, data, n)`` -> True when queued; ``on_rx(cb)`` (``rx_handler()``) with
  ``cb(can_id, data, n)``; ``on_error(cb)`` (``error_handler()``) with ``cb(code)`` (codes below);
  ``reinit()``.
* ``Timer``: ``start(period_us, cb)`` with ``cb(timer)``, ``stop()``.
* ``Clock``: ``ticks_us()`` -- the unit's own time base [us].
"""
from mcu_twin.compat import const

# CAN error codes reported through Can.on_error (SPEC.md 5: the JSD stops on any).
CAN_ERR_TX = const(1)        # transmit error
CAN_ERR_NO_ACK = const(2)    # no node acknowledged the frame
CAN_ERR_BUS = const(3)       # bus error (stuff/form/CRC)
CAN_ERR_ARB_LOST = const(4)  # arbitration lost
CAN_ERR_BUS_OFF = const(5)   # error counters passed the bus-off limit


class Uart:
    """A UART port. Bindings override write/set_baud and call ``_rx``."""

    def __init__(self):
        self._rx_cb = None
        self.baud = 0

    def on_rx(self, cb):
        self._rx_cb = cb

    def rx_handler(self):
        """The receive callback set with ``on_rx`` (None: none), e.g. for a recorder to wrap."""
        return self._rx_cb

    def _rx(self, buf, n):
        cb = self._rx_cb
        if cb is not None:
            cb(buf, n)

    def write(self, buf):
        raise NotImplementedError

    def set_baud(self, baud):
        self.baud = baud


class Spi:
    """A SPI master with several chip selects."""

    def transfer(self, cs, tx, rx, n):
        raise NotImplementedError


class Pin:
    """A digital pin; input pins may report falling edges."""

    def __init__(self, level=1):
        self._level = level
        self._fall_cb = None

    def value(self, v=None):
        if v is None:
            return self._level
        self._level = 1 if v else 0
        return self._level

    def on_falling(self, cb):
        self._fall_cb = cb


class Can:
    """A CAN controller: send, receive and error callbacks."""

    def __init__(self):
        self._rx_cb = None
        self._err_cb = None

    def on_rx(self, cb):
        self._rx_cb = cb

    def on_error(self, cb):
        self._err_cb = cb

    def rx_handler(self):
        """The receive callback set with ``on_rx`` (None: none)."""
        return self._rx_cb

    def error_handler(self):
        """The error callback set with ``on_error`` (None: none)."""
        return self._err_cb

    def send(self, can_id, data, n):
        raise NotImplementedError

    def reinit(self):
        pass


class Timer:
    """A periodic timer calling ``cb(timer)`` every ``period_us``."""

    def start(self, period_us, cb):
        raise NotImplementedError

    def stop(self):
        raise NotImplementedError
