"""The firmware's port traffic as one ordered binary log, for bit-exact replay (host side).

Every interaction between a firmware unit and its ``hal`` ports, in the order it happens, as
the records of ``hil.replay.mpy.hal_format`` (the one definition of the format: tags, headers,
data).  ``HalRecorder.attach(rig)`` wraps a JSD rig's ports, ``attach_jn(system_rig)`` the
navigation unit's; ``writes(log, port)`` reads back what the firmware wrote to one port.
"""
from hil.replay.mpy import hal_format as hf


class HalRecorder:
    def __init__(self):
        self.buf = bytearray()
        self.events = 0

    def add(self, tag, header=(), data=b""):
        self.buf += hf.record(tag, header, data)
        self.events += 1

    def attach(self, rig):
        """Wrap a ``hil.rigs.jsd.JsdRig``'s ports and its unit's main loop and DRDY handler."""
        p, unit = rig.ports, rig.unit
        uarts = p.gyro_uarts + [p.mag_uart, p.gps_uart]
        for k, u in enumerate(uarts):
            self._wrap_uart(k, u)
        inner_t = p.spi.transfer

        def transfer(cs, tx, rx, n):
            inner_t(cs, tx, rx, n)
            self.add(hf.S, (cs, n), bytes(tx[:n]) + bytes(rx[:n]))
        p.spi.transfer = transfer
        inner_pin = p.adc_reset.value

        def value(v=None):
            if v is not None:
                self.add(hf.P, (1 if v else 0,))
            return inner_pin(v)
        p.adc_reset.value = value
        p.tick_timer.start = self._wrap_timer_start(p.tick_timer.start)
        inner_send, last = p.can.send, [0]
        err_cb = p.can.error_handler()

        def on_error(code):
            last[0] = code
            err_cb(code)
        p.can.on_error(on_error)

        def send(can_id, data, n):
            last[0] = 0
            ok = inner_send(can_id, data, n)
            self.add(hf.C, (1 if ok else 0, last[0]))
            return ok
        p.can.send = send
        self._wrap_service(unit)
        inner_drdy = unit.adc.on_drdy

        def on_drdy(i):
            self.add(hf.D, (i,))
            inner_drdy(i)
        unit.adc.on_drdy = on_drdy

    def attach_jn(self, rig, unit):
        """Wrap the navigation unit's ports (``rig.ports``) and main loop (call before its ``start``)."""
        p = rig.ports
        can_cb = p.can.rx_handler()

        def can_rx(can_id, data, n):
            self.add(hf.K, (can_id,), bytes(data[:8]))
            can_cb(can_id, data, n)
        p.can.on_rx(can_rx)
        for k, port in ((5, p.uart), (6, p.vcp)):
            self._wrap_uart(k, port)
        p.systick.start = self._wrap_timer_start(p.systick.start)
        self._wrap_service(unit)

    def _wrap_uart(self, k, u):
        """Bursts to the firmware (R), its writes (W) and baud changes (B) on UART ``k``."""
        cb = u.rx_handler()
        if cb is not None:
            def rx(buf, n):
                self.add(hf.R, (k, n), bytes(buf[:n]))
                cb(buf, n)
            u.on_rx(rx)
        inner_w, inner_b = u.write, u.set_baud

        def write(buf):
            self.add(hf.W, (k, len(buf)), bytes(buf))
            inner_w(buf)

        def set_baud(baud):
            self.add(hf.B, (k, baud))
            inner_b(baud)
        u.write = write
        u.set_baud = set_baud

    def _wrap_service(self, unit):
        """Every main-loop pass (V), wherever the rig calls it from."""
        inner = unit.service

        def service(now_us):
            self.add(hf.V, (now_us,))
            inner(now_us)
        unit.service = service

    def _wrap_timer_start(self, inner_start):
        """Timer start (M) and every tick (T) of the timer it starts."""
        def start(period_us, cb):
            self.add(hf.M)

            def tick(timer):
                self.add(hf.T)
                cb(timer)
            inner_start(period_us, tick)
        return start


def writes(log, port):
    """The bytes of every W record of ``port`` in a HAL log, concatenated."""
    out, i, n = bytearray(), 0, len(log)
    while i < n:
        tag, header, at, i = hf.parse(log, i)
        if tag == hf.W and header[0] == port:
            out += log[at:i]
    return bytes(out)
