"""The ``pyb`` subset ``mcu_twin.boards.stm32f4`` uses, on QEMU's emulated STM32F405 (netduinoplus2),
running INSIDE MicroPython's QEMU port -- which has no ``pyb`` (docs/board.md).

On QEMU 7.2's peripheral models, through their registers (``machine.mem32``):
* ``Timer`` on TIM2-TIM5: prescaler and auto-reload programmed as on the chip; the counter is
  QEMU's.  QEMU's model counts at a fixed 1 GHz (``source_freq``) and does not reload at ARR
  (its update flag comes irregularly), so the update events are counted here from the counter:
  ``(CNT - CNT0) // (ARR + 1)``.
* ``UART`` on USART1-USART6: baud register, word length and parity in CR1, bytes through DR
  (QEMU's ``-serial`` chardevs in order USART1, USART2, USART3, UART4, UART5, USART6; USART1 is
  the REPL).  QEMU has no idle-line flag: an idle IRQ is raised here after two character times
  without a byte.
* ``SPI`` on SPI1: each byte through DR (no device is on QEMU's bus: it reads 0).
Stand-ins where QEMU 7.2 models nothing: ``Pin`` and ``ExtInt`` (no GPIO or EXTI), ``CAN`` (no
bxCAN: frames are counted, none arrive), ``USB_VCP`` (no USB: never connected).
``wfi()`` is the interrupt controller: it raises the timers' and UARTs' IRQs that are due.
"""
import time

from machine import mem32

TIM_BASE = {2: 0x40000000, 3: 0x40000400, 4: 0x40000800, 5: 0x40000C00}
USART_BASE = {1: 0x40011000, 2: 0x40004400, 3: 0x40004800, 4: 0x40004C00, 5: 0x40005000, 6: 0x40011400}
USART_PCLK = {1: 84000000, 6: 84000000}      # APB2; the others APB1 (42 MHz)
SPI1 = 0x40013000
QEMU_TIMER_HZ = 1000000000                   # QEMU's stm32f2xx timer clock

_timers = []
_uarts = []


def wfi():
    """Raise the IRQs that are due (a board sleeps here until one comes)."""
    for t in _timers:
        t.poll()
    for u in _uarts:
        u.poll()


def disable_irq():
    return 0                                  # IRQs are raised only in wfi()


def enable_irq(state):
    pass


class Timer:
    def __init__(self, n):
        self.n = n
        self.base = TIM_BASE[n]
        self.cb = None
        self.updates = 0
        self.arr = 0

    def source_freq(self):
        return QEMU_TIMER_HZ

    def init(self, prescaler, period, callback=None):
        b = self.base
        mem32[b] = 0                          # CR1: stop
        mem32[b + 0x28] = prescaler           # PSC
        mem32[b + 0x2C] = period              # ARR
        mem32[b + 0x14] = 1                   # EGR.UG: load PSC
        mem32[b + 0x0C] = 1                   # DIER.UIE
        mem32[b] = 1                          # CR1.CEN
        self.arr = period
        self.psc = mem32[b + 0x28]
        self.cnt0 = mem32[b + 0x24]
        self.updates = 0
        self.cb = callback
        if self not in _timers:
            _timers.append(self)

    def counter(self):
        return (mem32[self.base + 0x24] - self.cnt0) & 0xFFFFFFFF

    def poll(self):
        cb = self.cb
        if cb is None:
            return
        due = self.counter() // (self.arr + 1)
        while self.updates < due:
            self.updates += 1
            cb(self)

    def deinit(self):
        mem32[self.base] = 0
        self.cb = None


class UART:
    IRQ_RXIDLE = 0x1000

    def __init__(self, n):
        self.n = n
        self.base = USART_BASE[n]
        self.ring = bytearray(512)
        self.head = 0                         # bytes received
        self.tail = 0                         # bytes read
        self.idle_at = 0                      # the head at the last idle IRQ
        self.last_us = 0
        self.char_us = 100
        self.handler = None
        self.written = 0

    def init(self, baud, bits=8, parity=None, stop=1, timeout=0, read_buf_len=64):
        pclk = USART_PCLK.get(self.n, 42000000)
        b = self.base
        cr1 = (1 << 13) | (1 << 3) | (1 << 2)                  # UE, TE, RE
        if parity is not None:
            cr1 |= (1 << 10) | ((parity & 1) << 9)              # PCE, PS (1: odd)
            if bits == 8:
                cr1 |= 1 << 12                                  # M: 9-bit word = 8 data + parity
        mem32[b + 0x08] = (pclk + baud // 2) // baud            # BRR (oversampling 16)
        mem32[b + 0x0C] = cr1
        self.baud = baud
        self.char_us = 11000000 // baud + 1
        if self not in _uarts:
            _uarts.append(self)

    def irq(self, handler=None, trigger=0, hard=False):
        self.handler = handler

    def poll(self):
        b = self.base
        while mem32[b] & (1 << 5):                              # SR.RXNE
            self.ring[self.head % len(self.ring)] = mem32[b + 0x04] & 0xFF
            self.head += 1
            self.last_us = time.ticks_us()
        if self.head != self.idle_at and time.ticks_diff(time.ticks_us(), self.last_us) > 2 * self.char_us:
            self.idle_at = self.head
            if self.handler is not None:
                self.handler(self)

    def any(self):
        return self.head - self.tail

    def readinto(self, buf, n=None):
        k = self.head - self.tail
        if n is not None and n < k:
            k = n
        if k > len(buf):
            k = len(buf)
        for j in range(k):
            buf[j] = self.ring[(self.tail + j) % len(self.ring)]
        self.tail += k
        return k or None

    def write(self, buf):
        b = self.base
        for c in buf:
            while not mem32[b] & (1 << 7):                      # SR.TXE
                pass
            mem32[b + 0x04] = c
        self.written += len(buf)
        return len(buf)


class SPI:
    CONTROLLER = 1
    MSB = 0

    def __init__(self, bus, mode, baudrate=0, polarity=0, phase=0, bits=8, firstbit=0):
        # CR1: MSTR, baud divider /64 (BR = 5), SPE, CPOL/CPHA = mode 0
        mem32[SPI1] = (1 << 2) | (5 << 3) | (1 << 6) | (polarity << 1) | phase
        self.bytes = 0

    def send_recv(self, tx, rx):
        for j in range(len(tx)):
            mem32[SPI1 + 0x0C] = tx[j]
            while not mem32[SPI1 + 0x08] & 1:                   # SR.RXNE
                pass
            rx[j] = mem32[SPI1 + 0x0C] & 0xFF
        self.bytes += len(tx)


class Pin:
    OUT_PP = 1
    PULL_NONE = 0

    def __init__(self, name, mode=0):
        self.name = name
        self.level = 0

    def value(self, v=None):
        if v is None:
            return self.level
        self.level = 1 if v else 0


class ExtInt:
    IRQ_FALLING = 2

    def __init__(self, name, mode, pull, callback):
        self.name = name
        self.cb = callback

    def line(self):
        return int(self.name[1:])


class CAN:
    NORMAL = 0
    MASK16 = 0
    STOPPED, ERROR_ACTIVE, ERROR_WARNING, ERROR_PASSIVE, BUS_OFF = 0, 1, 2, 3, 4

    def __init__(self, bus):
        self.sent = 0
        self.st = 0

    def init(self, mode, prescaler=0, sjw=1, bs1=6, bs2=8, auto_restart=False):
        self.bit_quanta = 1 + bs1 + bs2
        self.prescaler = prescaler
        self.st = self.ERROR_ACTIVE

    def setfilter(self, bank, mode, fifo, params):
        pass

    def send(self, data, can_id, timeout=0):
        self.sent += 1

    def any(self, fifo):
        return 0

    def state(self):
        return self.st


class USB_VCP:
    def setinterrupt(self, c):
        pass

    def any(self):
        return 0

    def isconnected(self):
        return False

    def readinto(self, buf):
        return None

    def write(self, buf):
        return len(buf)
