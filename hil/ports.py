"""Host bindings of ``mcu_twin.hal`` to the simulated world (and, later, to real ports).

``SimUart`` joins a firmware UART to a pair of ``wires.UartLine``: writes go
out on the MCU -> device line at the port's baud; bursts arriving on the
device -> MCU line are handed to the rx callback at their idle-line time,
garbled if the two bauds differ.
"""
from mcu_twin import hal


class SimUart(hal.Uart):
    def __init__(self, clock, tx_line, rx_line, baud):
        super().__init__()
        self.clock, self.tx, self.rx_line = clock, tx_line, rx_line
        self.baud = baud
        tx_line.set_baud(baud)
        rx_line.connect(lambda t_ns, data: self._rx(data, len(data)), baud_of=lambda: self.baud)

    def write(self, buf):
        self.tx.send(self.clock.now_ns, bytes(buf))

    def set_baud(self, baud):
        self.baud = baud
        self.tx.set_baud(baud)


class SimSpi(hal.Spi):
    """SPI bus to the simulated ADS1282s: chip select i talks to ``devices[i]``."""

    def __init__(self, clock, devices):
        self.clock, self.devices = clock, devices
        self.transfers = 0

    def transfer(self, cs, tx, rx, n):
        r = self.devices[cs].transfer(self.clock.now_ns, bytes(tx[:n]))
        rx[:n] = r
        self.transfers += 1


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
