"""The ``mcu_twin.hal`` ports bound to MicroPython's ``pyb`` on an STM32F4 (pins: ``boards.pins``).

``hw`` is the hardware module -- ``pyb`` on a board -- handed in, so this file imports on any
MicroPython and on CPython (docs/board.md).  What the binding does on a real chip's terms:

* **Interrupts only copy and flag.**  The hardware interrupts (UART idle line, DRDY edge, CAN
  FIFO) are hard IRQs: they may not allocate, and the firmware's receive callbacks do (float
  results, the NMEA parse).  So the binding's IRQ handlers copy bytes into preallocated buffers
  and set bits; ``Board.poll()`` -- the main loop, before each ``unit.service`` -- calls the
  firmware's callbacks with them.  The timers' callbacks are the firmware's own tick counters
  (``tick_pending += 1``: a small int, no allocation), called in the IRQ so no tick is lost.
* **UART bursts.**  A burst ends at the idle line (``UART.IRQ_RXIDLE``).  An STM32F4 raises that
  IRQ after the first character of a burst as well as at its end (MicroPython's UART docs), so an
  IRQ that finds exactly one byte more than the whole bursts is taken as the first-character one;
  a burst still unread when the next ends is delivered joined with it (the gyro parser takes
  whole frames in one burst; the other streams are parsed byte by byte).
* **CAN**: sends never block (``timeout=0``; full mailboxes: the frame is refused, as
  ``Can.send`` reports); received frames are read in ``poll`` into one preallocated list; the
  controller's state is polled and a change to error-passive or bus-off is reported through the
  error callback (``hal.CAN_ERR_*``).
* **USB VCP**: polled in ``poll`` (it has no IRQ); Ctrl-C is switched off, the host protocol's
  bytes are data.
"""
from mcu_twin import hal
from mcu_twin.boards import pins

RX_BUF = 256          # [bytes] per UART: > the longest burst between two main-loop passes (NMEA 5 Hz, ~400 B/s)


class BoardUart(hal.Uart):
    """A UART (``pins.*_UARTS`` row) with idle-line bursts delivered by ``poll``.  The bytes stay in
    MicroPython's receive ring (its C handler fills it); the idle IRQ only notes how many of them
    are whole bursts, ``poll`` takes exactly those."""

    def __init__(self, hw, row, rx_buf=RX_BUF):
        hal.Uart.__init__(self)
        self.hw = hw
        self.name, self.uart_id, baud, self.bits, self.parity, self.stop, self.rx_pin = row
        self.u = hw.UART(self.uart_id)
        self.buf = bytearray(rx_buf)
        self.done = 0                 # bytes in the ring that end at an idle line (whole bursts)
        self.first = False            # the STM32F4's first-character IRQ of a burst was seen
        self._irq_cb = self._irq      # bound once: a bound method made in an IRQ would allocate
        self.set_baud(baud)

    def set_baud(self, baud):
        self.baud = baud
        self.u.init(baud, bits=self.bits, parity=self.parity, stop=self.stop, timeout=0,
                    read_buf_len=len(self.buf))
        self.u.irq(handler=self._irq_cb, trigger=self.u.IRQ_RXIDLE, hard=True)

    def _irq(self, u):
        """Hard IRQ: no allocation, only counts."""
        a = u.any()
        if a == self.done + 1 and not self.first:
            self.first = True         # one byte more than the whole bursts: a burst has begun
            return
        self.first = False
        self.done = a

    def poll(self):
        if self.done:
            hw = self.hw
            st = hw.disable_irq()     # the count and the read together (the read is a C copy)
            k = self.done
            self.done = 0
            n = self.u.readinto(self.buf, k) or 0
            hw.enable_irq(st)
            if n:
                self._rx(self.buf, n)

    def write(self, buf):
        self.u.write(buf)


class BoardVcp(hal.Uart):
    """The USB virtual COM port (the JN's second host port), polled."""

    def __init__(self, hw, rx_buf=RX_BUF):
        hal.Uart.__init__(self)
        self.v = hw.USB_VCP()
        self.v.setinterrupt(-1)        # 0x03 is data of the host protocol, not KeyboardInterrupt
        self.buf = bytearray(rx_buf)

    def poll(self):
        if self.v.any():
            n = self.v.readinto(self.buf)
            if n:
                self._rx(self.buf, n)

    def write(self, buf):
        if self.v.isconnected():
            self.v.write(buf)


class BoardSpi(hal.Spi):
    """SPI1 (mode 0, MSB first) with the ADCs' chip selects (``pins.ADC_CS``, active low)."""

    def __init__(self, hw):
        self.s = hw.SPI(pins.SPI_BUS, hw.SPI.CONTROLLER, baudrate=pins.SPI_BAUD, polarity=0, phase=0,
                        bits=8, firstbit=hw.SPI.MSB)
        self.cs = [hw.Pin(name, hw.Pin.OUT_PP) for name in pins.ADC_CS]
        for p in self.cs:
            p.value(1)

    def transfer(self, cs, tx, rx, n):
        p = self.cs[cs]
        p.value(0)
        if n == len(tx) == len(rx):
            self.s.send_recv(tx, rx)
        else:
            self.s.send_recv(memoryview(tx)[:n], memoryview(rx)[:n])
        p.value(1)


class BoardPin(hal.Pin):
    """An output pin (the ADCs' RESET)."""

    def __init__(self, hw, name, level=1):
        hal.Pin.__init__(self, level)
        self.p = hw.Pin(name, hw.Pin.OUT_PP)
        self.p.value(level)

    def value(self, v=None):
        if v is None:
            return self.p.value()
        self.p.value(1 if v else 0)
        return self.p.value()


class BoardDrdy:
    """The ADCs' DRDY lines (``pins.ADC_DRDY``): a falling edge flags its ADC; ``poll`` calls
    ``on_drdy(i)`` (the word's read is the main loop's: an SPI transfer is too long for an IRQ)."""

    def __init__(self, hw, on_drdy):
        self.on_drdy = on_drdy
        self.flags = 0
        self.lines = {}
        self._irq_cb = self._irq
        for i, name in enumerate(pins.ADC_DRDY):
            e = hw.ExtInt(name, hw.ExtInt.IRQ_FALLING, hw.Pin.PULL_NONE, self._irq_cb)
            self.lines[e.line()] = i

    def _irq(self, line):
        self.flags |= 1 << self.lines[line]

    def poll(self):
        f = self.flags
        if f:
            self.flags = 0
            for i in range(3):
                if f & (1 << i):
                    self.on_drdy(i)


class BoardCan(hal.Can):
    """CAN1 at 1 Mbit/s (``pins.CAN_*``), standard ids, 8 data bytes."""

    def __init__(self, hw):
        hal.Can.__init__(self)
        self.hw = hw
        self.c = hw.CAN(pins.CAN_BUS)
        self.msg = [0, 0, 0, 0, memoryview(bytearray(8))]     # recv's list (MicroPython >= 1.22): id, ext, rtr, fmi, data
        self.state = -1
        self.refused = 0
        self.reinit()

    def reinit(self):
        hw = self.hw
        self.c.init(hw.CAN.NORMAL, prescaler=pins.CAN_PRESCALER, sjw=pins.CAN_SJW,
                    bs1=pins.CAN_BS1, bs2=pins.CAN_BS2, auto_restart=False)
        self.c.setfilter(0, hw.CAN.MASK16, 0, (0, 0, 0, 0))    # every standard id into FIFO 0
        self.state = self.c.state()

    def send(self, can_id, data, n):
        try:
            # the whole buffer when it is the frame (the firmware's 8-byte frames and views): a
            # memoryview slice would be an object a frame
            self.c.send(data if n == len(data) else memoryview(data)[:n], can_id, timeout=0)
        except OSError:
            self.refused += 1
            return False
        return True

    def poll(self):
        c = self.c
        m = self.msg
        while c.any(0):
            c.recv(0, m, timeout=0)
            self._deliver(m[0], m[4], len(m[4]))
        st = c.state()
        if st != self.state:
            self.state = st
            cb = self._err_cb
            if cb is not None:
                if st == self.hw.CAN.BUS_OFF:
                    cb(hal.CAN_ERR_BUS_OFF)
                elif st == self.hw.CAN.ERROR_PASSIVE:
                    cb(hal.CAN_ERR_TX)

    def _deliver(self, can_id, data, n):
        cb = self._rx_cb
        if cb is not None:
            cb(can_id, data, n)


class BoardTimer(hal.Timer):
    """A timer (``pins.JSD_TICK``/``JN_SYSTICK`` row): the counter at 1 MHz from the timer's clock
    (``source_freq()``: 84 MHz on the boards), the update every ``period_us``
    (``pins.timer_divisors``)."""

    def __init__(self, hw, row):
        self.hw = hw
        self.name, self.timer_id, self.period_us = row
        self.t = None
        self.cb = None
        self._irq_cb = self._irq

    def start(self, period_us, cb):
        self.cb = cb
        t = self.hw.Timer(self.timer_id)
        psc, arr = pins.timer_divisors(period_us, t.source_freq())     # the clock the chip reports
        t.init(prescaler=psc, period=arr, callback=self._irq_cb)
        self.t = t

    def _irq(self, t):
        self.cb(self)                  # the firmware's tick counter: no allocation

    def stop(self):
        if self.t is not None:
            self.t.deinit()


class Board:
    """The ports of one unit (``jsd(hw)``, ``jn(hw)``) and their ``poll`` for the main loop."""

    def __init__(self):
        self.polled = []

    def poll(self):
        for p in self.polled:
            p.poll()


class Ports:
    pass


def jsd(hw):
    """(board, ports) of the measurement unit; the DRDY lines are bound by ``bind_drdy`` once the
    unit exists (its ``adc.on_drdy``)."""
    b = Board()
    p = Ports()
    u = [BoardUart(hw, row) for row in pins.JSD_UARTS]
    p.gyro_uarts = u[:3]
    p.mag_uart, p.gps_uart = u[3], u[4]
    p.spi = BoardSpi(hw)
    p.adc_reset = BoardPin(hw, pins.ADC_RESET, 1)
    p.can = BoardCan(hw)
    p.tick_timer = BoardTimer(hw, pins.JSD_TICK)
    b.polled = u + [p.can]
    return b, p


def bind_drdy(board, hw, unit):
    """The DRDY edges of the three ADCs to ``unit.adc.on_drdy``, polled first (the oldest data)."""
    d = BoardDrdy(hw, unit.adc.on_drdy)
    board.polled.insert(0, d)
    return d


def jn(hw):
    """(board, ports) of the navigation unit."""
    b = Board()
    p = Ports()
    p.uart = BoardUart(hw, pins.JN_UARTS[0])
    p.vcp = BoardVcp(hw)
    p.can = BoardCan(hw)
    p.systick = BoardTimer(hw, pins.JN_SYSTICK)
    b.polled = [p.can, p.uart, p.vcp]
    return b, p


def run(board, unit, ticks_us, idle=None, until=None):
    """The main loop: serve the flagged ports, one pass of the unit, then ``idle()`` (``pyb.wfi``:
    sleep to the next interrupt -- the 1 kHz tick, or MicroPython's own 1 ms SysTick, bounds it).
    ``until()`` True ends it (checks; a board runs for ever)."""
    poll = board.poll
    service = unit.service
    while True:
        poll()
        service(ticks_us())
        if until is not None and until():
            return
        if idle is not None:
            idle()
