"""The firmware's port traffic as one ordered binary log, for bit-exact replay.

Every interaction between a firmware unit and its ``hal`` ports, in the order
it happens.  Inputs drive the firmware; expectations are what the firmware
must ask of the hardware next, with the hardware's answer:

  inputs        V now_us<q>            one pass of the main loop
                R port<B> n<H> data    UART burst to the firmware
                T                      timer tick
                D axis<B>              ADS1282 DRDY edge
  expectations  S cs<B> n<B> mosi miso SPI transfer (check MOSI, return MISO)
                W port<B> n<H> data    UART write
                B port<B> baud<I>      UART baud change
                P level<B>             RESET pin level
                M                      timer start
                C ok<B> code<B>        CAN send result (and error code, if any)

                K id<H> data<8>        CAN frame to the firmware (JN)

Ports: 0-2 gyro UARTs, 3 magnetometer, 4 GPS (JSD); 5 UART, 6 VCP (JN).
``HalRecorder.attach(rig)`` wraps a JsdRig's ports, ``attach_jn(system_rig)``
the JN's (host side); ``hil/mpy_jsd_replay.py`` / ``hil/mpy_jn_replay.py`` on
``hil/mpy_replay_ports.py`` are the replayers that run inside MicroPython.
"""
import struct


class HalRecorder:
    def __init__(self):
        self.buf = bytearray()
        self.events = 0

    def _add(self, b):
        self.buf += b
        self.events += 1

    def attach(self, rig):
        p, unit = rig.ports, rig.unit
        uarts = p.gyro_uarts + [p.mag_uart, p.gps_uart]
        for k, u in enumerate(uarts):
            cb = u._rx_cb
            if cb is not None:
                u._rx_cb = self._wrap_rx(k, cb)
            inner_w, inner_b = u.write, u.set_baud
            u.write = self._wrap_write(k, inner_w)
            u.set_baud = self._wrap_baud(k, inner_b)
        inner_t = p.spi.transfer

        def transfer(cs, tx, rx, n):
            inner_t(cs, tx, rx, n)
            self._add(b"S" + bytes((cs, n)) + bytes(tx[:n]) + bytes(rx[:n]))
        p.spi.transfer = transfer
        inner_pin = p.adc_reset.value

        def value(v=None):
            if v is not None:
                self._add(b"P" + bytes((1 if v else 0,)))
            return inner_pin(v)
        p.adc_reset.value = value
        p.tick_timer.start = self._wrap_timer_start(p.tick_timer.start)
        inner_send, last = p.can.send, [0]
        err_cb = p.can._err_cb

        def on_error(code):
            last[0] = code
            err_cb(code)
        p.can._err_cb = on_error

        def send(can_id, data, n):
            last[0] = 0
            ok = inner_send(can_id, data, n)
            self._add(b"C" + bytes((1 if ok else 0, last[0])))
            return ok
        p.can.send = send

        self._wrap_service(unit)
        inner_drdy = unit.adc.on_drdy

        def on_drdy(i):
            self._add(b"D" + bytes((i,)))
            inner_drdy(i)
        unit.adc.on_drdy = on_drdy

    def _wrap_service(self, unit):
        """Every main-loop pass (V), wherever the rig calls it from."""
        inner = unit.service

        def service(now_us):
            self._add(b"V" + struct.pack("<q", now_us))
            inner(now_us)
        unit.service = service

    def _wrap_timer_start(self, inner_start):
        """Timer start (M) and every tick (T) of the timer it starts."""
        def start(period_us, cb):
            self._add(b"M")

            def tick(timer):
                self._add(b"T")
                cb(timer)
            inner_start(period_us, tick)
        return start

    def _wrap_rx(self, k, cb):
        def rx(buf, n):
            self._add(b"R" + struct.pack("<BH", k, n) + bytes(buf[:n]))
            cb(buf, n)
        return rx

    def _wrap_write(self, k, inner):
        def write(buf):
            self._add(b"W" + struct.pack("<BH", k, len(buf)) + bytes(buf))
            inner(buf)
        return write

    def _wrap_baud(self, k, inner):
        def set_baud(baud):
            self._add(b"B" + struct.pack("<BI", k, baud))
            inner(baud)
        return set_baud

    def attach_jn(self, srig):
        """Wrap a SystemRig's JN ports (call before the JN's ``start``)."""
        p, unit = srig.ports, srig.jn
        can_cb = p.can._rx_cb

        def can_rx(can_id, data, n):
            self._add(b"K" + struct.pack("<H", can_id) + bytes(data[:8]))
            can_cb(can_id, data, n)
        p.can._rx_cb = can_rx
        for k, port in ((5, p.uart), (6, p.vcp)):
            if port._rx_cb is not None:
                port._rx_cb = self._wrap_rx(k, port._rx_cb)
            port.write = self._wrap_write(k, port.write)
        p.systick.start = self._wrap_timer_start(p.systick.start)
        self._wrap_service(unit)
