"""The firmware's ports bound to a host's real ones (issue 18): a python-can bus, pyserial ports,
the host clock -- for a twin unit running in wall-clock time against real hardware.

The same duck-typed interfaces as ``mcu_twin.hal`` (the firmware cannot tell): a ``SerialUart``
delivers what its port has received as one burst per poll (a host has no idle-line interrupt: a
poll's bytes are the burst); a ``BusCan`` hands each received frame to the receive callback;
a ``HostTimer`` calls back once per elapsed period of the ``HostClock``, the unit's time base --
the host's monotonic clock, ``speed`` times faster when a recording is replayed faster than real
time -- as MicroPython's wrapping microsecond ticks.  Nothing here blocks; the twin's loop polls.
"""
import select
import time

from mcu_twin import compat, hal


class HostClock:
    """The unit's ticks [us] from the host's monotonic clock, ``speed`` times real time."""

    def __init__(self, speed=1.0, t0=None):
        """``t0``: the ``time.monotonic()`` of unit time 0 (default: now) -- one system-wide clock,
        so processes started together share it (``hil.rigs.world_feed``)."""
        self.speed = float(speed)
        self.t0 = time.monotonic() if t0 is None else float(t0)

    def seconds(self):
        """Unit time since the start [s]."""
        return (time.monotonic() - self.t0) * self.speed

    def ticks_us(self, t=None):
        """The tick counter [us] now, or at unit time ``t`` [s] (one reading for several uses)."""
        return int((self.seconds() if t is None else t) * 1e6) % compat.TICKS_PERIOD


class SerialUart(hal.Uart):
    """A pyserial port as the firmware's UART (the JN's RS-232 or USB VCP).

    What the port does not take at once (a non-blocking write is partial when the line's buffer
    is full) waits in a transmit FIFO of ``TX_FIFO`` bytes, sent on the next write or poll -- a
    unit's DMA transmit buffer; a host that stalls briefly loses nothing.  When the FIFO is full
    (nobody reads) the newest bytes are lost and counted (``tx_lost``), as a UART's are; so are
    those still waiting when the unit stops (``drain``)."""

    TX_FIFO = 65536

    def __init__(self, port, taps=(), burst=4096):
        """``burst``: the most one poll hands over [bytes] (a DMA buffer's size: a multiple of a
        device's frame length keeps its frames whole when the host falls behind)."""
        super().__init__()
        self.port = port
        self.buf = bytearray(burst)
        self.taps = list(taps)          # callables(bytes) that get every byte the firmware writes
        self.tx_bytes = self.rx_bytes = self.tx_lost = 0
        self.pending = bytearray()
        self.closed = False
        try:
            self.fd = port.fileno()
        except (AttributeError, OSError, ValueError):    # a port without a descriptor (some URLs)
            self.fd = None

    def drain(self, timeout_s=1.0):
        """Send what waits in the FIFO, for up to ``timeout_s`` [s] (a unit switched off last);
        what is still there then never leaves the unit: lost, and counted (``tx_lost``)."""
        t_end = time.monotonic() + timeout_s
        while self.pending and not self.closed and time.monotonic() < t_end:
            self._send()
            time.sleep(0.001)
        self.tx_lost += len(self.pending)
        del self.pending[:]

    def write(self, buf):
        data = bytes(buf)
        self.tx_bytes += len(data)
        for t in self.taps:
            t(data)
        if self.closed:
            return
        room = self.TX_FIFO - len(self.pending)
        if len(data) > room:
            self.tx_lost += len(data) - room
            data = data[:room]
        self.pending += data
        self._send()

    def _send(self):
        if not self.pending or self.closed:
            return
        try:
            if self.fd is not None and not select.select((), (self.fd,), (), 0)[1]:
                return                  # full: pyserial would spin until there is room
            n = self.port.write(self.pending)
        except OSError:                 # the other end went away (a pty whose reader closed): the unit goes on
            self.closed = True
            return
        del self.pending[:len(self.pending) if n is None else n]

    def set_baud(self, baud):
        self.baud = baud
        self.port.baudrate = baud

    def poll(self):
        """Send what waits in the FIFO; hand what has arrived to the receive callback (one burst)."""
        data = self.take()
        if data:
            self.buf[:len(data)] = data
            self._rx(self.buf, len(data))

    def take(self):
        """Send what waits in the FIFO; what has arrived (up to ``burst`` bytes), not yet handed on."""
        if self.closed:
            return b""
        self._send()
        try:
            n = self.port.in_waiting
            data = self.port.read(min(n, len(self.buf))) if n else b""
        except OSError:
            self.closed = True
            return b""
        self.rx_bytes += len(data)
        return data


class FrameUart(SerialUart):
    """A free-running device's port (a gyro: a frame each millisecond) whose frames a host that
    fell behind hands on one per late tick, in order, as they came on the wire -- not all at
    once before the ticks, which would give each late tick the newest frame only.  ``poll``
    queues; ``deliver(1)`` before each tick, ``deliver()`` after: one burst per frame."""

    def __init__(self, port, frame_len, burst=4096):
        super().__init__(port, burst=burst - burst % frame_len)
        self.frame_len = frame_len
        self.queue = bytearray()

    def poll(self):
        self.queue += self.take()

    def deliver(self, frames=None):
        k, q, n = 0, self.queue, self.frame_len
        while len(q) >= n and (frames is None or k < frames):
            self.buf[:n] = q[:n]
            del q[:n]
            self._rx(self.buf, n)
            k += 1
        if frames is None and q:           # a part frame: what a UART's idle interrupt would hand on
            m = len(q)
            self.buf[:m] = q
            del q[:]
            self._rx(self.buf, m)


class BusCan(hal.Can):
    """A python-can bus as the firmware's CAN controller."""

    def __init__(self, bus):
        super().__init__()
        self.bus = bus
        self.rx_frames = self.tx_frames = self.errors = 0
        self.data = bytearray(8)
        self.listeners = []             # python-can listeners (a log writer) that get every frame sent

    def send(self, can_id, data, n):
        import can
        msg = can.Message(arbitration_id=can_id, data=bytes(data[:n]), is_extended_id=False, timestamp=time.time())
        for lst in self.listeners:
            lst.on_message_received(msg)
        try:
            self.bus.send(msg)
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

    def poll(self, now_us, around=None):
        """``around(due_us, call)``: runs each late call at its due tick (a twin whose other devices
        must be at that instant too); default: the calls one after another now."""
        if self.cb is None:
            return
        if self.next_us is None:
            self.next_us = compat.ticks_add(now_us, self.period)
            return
        k = 0
        while compat.ticks_diff(now_us, self.next_us) >= 0 and k < self.MAX_CATCH_UP:
            if around is None:
                self.cb(self)
            else:
                around(self.next_us, self.cb)
            self.next_us = compat.ticks_add(self.next_us, self.period)
            k += 1
        if k == self.MAX_CATCH_UP:              # far behind (the host stalled): resynchronise
            self.next_us = compat.ticks_add(now_us, self.period)
