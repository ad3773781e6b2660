"""Host bindings of ``mcu_twin.hal`` to the simulated world (and, later, to real ports).

``SimUart`` joins a firmware UART to a pair of ``wires.UartLine``: writes go
out on the MCU -> device line at the port's baud; bursts arriving on the
device -> MCU line are handed to the rx callback at their idle-line time,
garbled if the two bauds differ.
"""
from mcu_twin import hal


class SimUart(hal.Uart):
    """``tx_line`` may be None for a receive-only port (the gyros)."""

    after = None        # called after every firmware callback: the rig runs the main loop there

    def __init__(self, clock, tx_line, rx_line, baud):
        super().__init__()
        self.clock, self.tx, self.rx_line = clock, tx_line, rx_line
        self.baud = baud
        if tx_line is not None:
            tx_line.set_baud(baud)
        # a receive-only port keeps its baud: the line need not ask it for every burst
        rx_line.connect(self._deliver, baud_of=None if tx_line is None and baud == rx_line.baud else lambda: self.baud)

    def _deliver(self, t_ns, data):
        cb = self._rx_cb
        if cb is not None:
            cb(data, len(data))
        after = self.after
        if after is not None:
            after()

    def write(self, buf):
        self.tx.send(self.clock.now_ns, bytes(buf))

    def set_baud(self, baud):
        self.baud = baud
        self.tx.set_baud(baud)


class SimSpi(hal.Spi):
    """SPI bus to the simulated ADS1282s: chip select i talks to ``devices[i]``."""

    def __init__(self, clock, devices):
        self.clock, self.devices = clock, devices
        self._transfer = [d.transfer for d in devices]
        self.recorders = None       # per chip select: (MOSI recorder, MISO recorder)

    def transfer(self, cs, tx, rx, n):
        r = self._transfer[cs](self.clock.now_ns, tx, n)
        rx[:n] = r
        if self.recorders:
            t = self.clock.now_ns
            self.recorders[cs][0].write(t, bytes(tx[:n]))
            self.recorders[cs][1].write(t, r)


class SimResetPin(hal.Pin):
    """The ADCs' common RESET line: a low-high pulse resets every device that sees it long enough."""

    def __init__(self, clock, devices):
        super().__init__(1)
        self.clock, self.devices = clock, devices
        self._low_ns = None

    def value(self, v=None):
        if v is not None:
            if not v and self._level:
                self._low_ns = self.clock.now_ns
            elif v and not self._level and self._low_ns is not None:
                for d in self.devices:
                    d.reset_pulse(self._low_ns, self.clock.now_ns)
        return super().value(v)


class SimTimer(hal.Timer):
    """A periodic timer on the simulated clock (the first call one period after ``start``)."""

    def __init__(self, clock):
        self.clock = clock
        self._gen = 0

    after = None

    def start(self, period_us, cb):
        self._gen += 1
        gen = self._gen

        def fire(t):
            if gen != self._gen:
                return False                # stopped or restarted since
            cb(self)
            after = self.after
            if after is not None:
                after()
        self.clock.every(period_us * 1000, fire)

    def stop(self):
        self._gen += 1


class SimCan(hal.Can):
    """CAN controller on a python-can bus, with bus faults injected from the scenario.

    ``send`` puts a ``can.Message`` (timestamp = simulated time [s]) on the bus
    and hands it to ``listeners`` (e.g. python-can log writers), and the frame to ``log`` (a CSV
    log without a message object: ``hil.rigs.can_csv``); while a fault
    window is active, or after an error until ``reinit``, it reports
    ``CAN_ERR_NO_ACK``/``CAN_ERR_BUS_OFF`` through the error callback instead.
    ``deliver(can_id, data)`` passes a frame from the bus to the firmware.  With
    ``remote`` a list, every frame sent is also appended to it with its delivery
    time at the other nodes (frames leave back to back, ``FRAME_NS`` each): the
    system rig hands them to the JN on its own clock.
    """

    FRAME_NS = 130_000     # one 8-byte standard frame at 1 Mbit/s incl. stuffing and interframe space

    after = None           # called after delivering a frame to the firmware

    def __init__(self, clock, bus=None, fault_windows=(), keep_sent=True):
        super().__init__()
        self.clock, self.bus = clock, bus
        self.remote = None  # or a list: (delivery time [ns], id, bytes) for the other nodes (their clock)
        self.busy_until = 0
        self.faults = [(int(a * 1e9), int((a + d) * 1e9)) for a, d in fault_windows]
        self.listeners = []
        self.log = None     # or a frame log: ``log.frame(t_ns, id, bytes)`` per frame sent (``can_csv.CsvFrameLog``)
        self.sent = [] if keep_sent else None      # (t_ns, id, bytes) of every frame (a long run: keep_sent=False)
        self.frames_sent = 0
        self.errors = 0
        self.reinits = 0

    def _faulted(self):
        if not self.faults:
            return False
        t = self.clock.now_ns
        return any(a <= t < b for a, b in self.faults)

    def send(self, can_id, data, n):
        if self._faulted():
            self.errors += 1
            if self._err_cb is not None:
                self._err_cb(hal.CAN_ERR_NO_ACK if self.errors % 2 else hal.CAN_ERR_BUS_OFF)
            return False
        payload = bytes(data[:n])
        t = self.clock.now_ns
        self.frames_sent += 1
        if self.sent is not None:
            self.sent.append((t, can_id, payload))
        if self.remote is not None:                   # frames leave one after another on the bus
            self.busy_until = max(self.busy_until, t) + self.FRAME_NS
            self.remote.append((self.busy_until, can_id, payload))
        if self.log is not None:
            self.log.frame(t, can_id, payload)
        if self.bus is not None or self.listeners:
            import can
            msg = can.Message(arbitration_id=can_id, data=payload, is_extended_id=False, timestamp=t / 1e9)
            if self.bus is not None:
                self.bus.send(msg)
            for lst in self.listeners:
                lst.on_message_received(msg)
        return True

    def deliver(self, can_id, data):
        if self._rx_cb is not None:
            self._rx_cb(can_id, data, len(data))
            if self.after is not None:
                self.after()

    def reinit(self):
        self.reinits += 1
