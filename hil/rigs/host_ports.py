"""The firmware's ports bound to a host's real ones (issue 18): a python-can bus, pyserial ports,
the host clock -- for a twin unit running in wall-clock time against real hardware.

The same duck-typed interfaces as ``mcu_twin.hal`` (the firmware cannot tell): a ``SerialUart``
delivers what its port has received as one burst per poll (a host has no idle-line interrupt: a
poll's bytes are the burst); a ``BusCan`` hands each received frame to the receive callback;
a ``HostTimer`` calls back once per elapsed period of the ``HostClock``, the unit's time base --
the host's monotonic clock, ``speed`` times faster when a recording is replayed faster than real
time -- as MicroPython's wrapping microsecond ticks.  Nothing here blocks; the twin's loop polls.
"""
import time

from mcu_twin import compat, hal


class HostClock:
    """The unit's ticks [us] from the host's monotonic clock, ``speed`` times real time."""

    def __init__(self, speed=1.0):
        self.speed = float(speed)
        self.t0 = time.perf_counter()

    def seconds(self):
        """Unit time since the start [s]."""
        return (time.perf_counter() - self.t0) * self.speed

    def ticks_us(self):
        return int(self.seconds() * 1e6) % compat.TICKS_PERIOD


class SerialUart(hal.Uart):
    """A pyserial port as the firmware's UART (the JN's RS-232 or USB VCP)."""

    def __init__(self, port, taps=()):
        super().__init__()
        self.port = port
        self.buf = bytearray(4096)
        self.taps = list(taps)          # callables(bytes) that get every byte the firmware writes
        self.tx_bytes = self.rx_bytes = 0
        self.closed = False

    def write(self, buf):
        data = bytes(buf)
        self.tx_bytes += len(data)
        for t in self.taps:
            t(data)
        if self.closed:
            return
        try:
            self.port.write(data)
        except OSError:                 # the other end went away (a pty whose reader closed): the unit goes on
            self.closed = True

    def set_baud(self, baud):
        self.baud = baud
        self.port.baudrate = baud

    def poll(self):
        """Hand what has arrived to the receive callback (one burst)."""
        if self.closed:
            return
        try:
            n = self.port.in_waiting
            data = self.port.read(min(n, len(self.buf))) if n else b""
        except OSError:
            self.closed = True
            return
        if data:
            self.rx_bytes += len(data)
            self.buf[:len(data)] = data
            self._rx(self.buf, len(data))


class BusCan(hal.Can):
    """A python-can bus as the firmware's CAN controller."""

    def __init__(self, bus):
        super().__init__()
        self.bus = bus
        self.rx_frames = self.tx_frames = self.errors = 0
        self.data = bytearray(8)

    def send(self, can_id, data, n):
        import can
        try:
            self.bus.send(can.Message(arbitration_id=can_id, data=bytes(data[:n]), is_extended_id=False))
        except can.CanError:
            self.errors += 1
            if self._err_cb is not None:
                self._err_cb(hal.CAN_ERR_TX)
            return False
        self.tx_frames += 1
        return True

    def poll(self, max_frames=256, until_id=None):
        """Deliver up to ``max_frames`` received frames, and none after a frame of ``until_id`` (the
        end of a sender's cycle: the main loop then serves it before the next one overwrites it);
        returns how many."""
        k = 0
        while k < max_frames:
            msg = self.bus.recv(0.0)
            if msg is None:
                break
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            n = len(msg.data)
            self.data[:n] = msg.data
            self.rx_frames += 1
            k += 1
            if self._rx_cb is not None:
                self._rx_cb(msg.arbitration_id, self.data, n)
            if msg.arbitration_id == until_id:
                break
        return k


class HostTimer(hal.Timer):
    """A periodic timer on the ``HostClock``: ``poll(now_us)`` calls back once per elapsed period
    (a late poll catches up by calling several times, at most ``MAX_CATCH_UP``)."""

    MAX_CATCH_UP = 100

    def __init__(self):
        self.period = 0
        self.cb = None
        self.next_us = None

    def start(self, period_us, cb):
        self.period, self.cb = int(period_us), cb
        self.next_us = None

    def stop(self):
        self.cb = None

    def poll(self, now_us):
        if self.cb is None:
            return
        if self.next_us is None:
            self.next_us = compat.ticks_add(now_us, self.period)
            return
        k = 0
        while compat.ticks_diff(now_us, self.next_us) >= 0 and k < self.MAX_CATCH_UP:
            self.cb(self)
            self.next_us = compat.ticks_add(self.next_us, self.period)
            k += 1
        if k == self.MAX_CATCH_UP:              # far behind (the host stalled): resynchronise
            self.next_us = compat.ticks_add(now_us, self.period)
