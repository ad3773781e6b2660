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
