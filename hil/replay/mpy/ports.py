"""Replay ports (runs INSIDE MicroPython): the recorded port traffic fed to the firmware.

A ``Log`` walks a HAL log (``hal_format``); the port objects give the firmware the recorded
answers and raise ``Divergence`` at the first request that differs from the recording.  Nothing
here allocates per request (the board replay's heap figures are the firmware's), and on a board
the busiest requests run in its assembler at a C driver's cost (``ports_thumb``).
"""
from array import array

from hil.replay.mpy import hal_format as hf

try:                                    # a Cortex-M4F board: the ports at a driver's cost
    from hil.replay.mpy import ports_thumb as _thumb
    import uctypes
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _thumb = None


class Divergence(Exception):
    pass


class Log:
    """``st`` (int32): the log's address (a board's kernels), the offset of the next record, the
    log's length, records taken -- ``i`` and ``count`` are its [1] and [3]; ``fast``: the
    ``ports_thumb`` kernels serve it."""

    def __init__(self, data):
        self.d = data
        self.st = array("i", [0, 0, len(data), 0])
        self.fast = _thumb is not None and type(self) is Log      # a StreamLog refills: bytecode
        if self.fast:
            self.st[0] = uctypes.addressof(data)
        self.h = hf.cursor()
        self.at = 0

    @property
    def i(self):
        return self.st[1]

    @i.setter
    def i(self, v):
        self.st[1] = v

    @property
    def count(self):
        return self.st[3]

    @count.setter
    def count(self, v):
        self.st[3] = v

    def more(self):
        """Records left (a whole log in memory: up to its end)."""
        return self.st[1] < len(self.d)

    def ensure(self):
        pass

    def take(self, tag):
        """The next record must be ``tag`` (the firmware asked for it): its header values from h[3]
        of the returned ``hal_format.cursor`` (the same array every time: no allocation inside the
        handler being measured); ``at`` is then the offset of its data bytes."""
        self.ensure()
        d = self.d
        st = self.st                  # (``i`` and ``count`` by their properties cost a call each)
        i = st[1]
        if i >= len(d) or d[i] != tag:
            got = chr(d[i]) if i < len(d) else "end"
            raise Divergence("at byte %d: firmware did %s, recorded %s" % (i, chr(tag), got))
        h = self.h
        hf.parse_into(d, i, h)
        self.at = h[1]
        st[1] = h[2]
        st[3] += 1
        return h

    def same(self, buf, n):
        """The data of the record taken last equals ``buf[:n]``."""
        d, at = self.d, self.at
        for k in range(n):
            if d[at + k] != buf[k]:
                return False
        return True


class OutBuffer:
    """Bytes a port sent, in a preallocated buffer (grown only when full: the board replays flush
    it long before); ``n`` bytes valid, ``view()`` them, ``clear()`` after a flush.  ``st``
    (int32): its address (a board's kernels), ``n``, its size."""

    def __init__(self, size=4096):
        self.b = bytearray(size)
        self.st = array("i", [0, 0, size])
        self._moved()

    def _moved(self):
        self.st[2] = len(self.b)
        if _thumb is not None:
            self.st[0] = uctypes.addressof(self.b)

    @property
    def n(self):
        return self.st[1]

    @n.setter
    def n(self, v):
        self.st[1] = v

    def add(self, data, n):
        end = self.n + n
        if end > len(self.b):
            self.b.extend(bytearray(max(end, 2 * len(self.b)) - len(self.b)))
            self._moved()
        if n == len(data):
            self.b[self.n:end] = data
        else:
            for k in range(n):
                self.b[self.n + k] = data[k]
        self.n = end

    def add2(self, a, b):
        """Two bytes (a CAN id, little-endian)."""
        self.add_byte(a)
        self.add_byte(b)

    def add_byte(self, v):
        if self.n >= len(self.b):
            self.b.extend(bytearray(len(self.b)))
            self._moved()
        self.b[self.n] = v
        self.n += 1

    def view(self):
        return memoryview(self.b)[:self.n]

    def clear(self):
        self.n = 0


MAX_RECORD = 4096     # bytes: the longest record a log holds (a UART burst of <= 512, an SPI transfer)


class StreamLog(Log):
    """A log read from ``stream`` (``readinto``) as it is consumed, ``total`` bytes: a fixed buffer,
    refilled when less than a record is left -- for a board-sized heap (the QEMU runs stream the log
    over the UART).  ``d`` stays the same bytearray (compacted in place)."""

    def __init__(self, stream, total, size=16384):
        Log.__init__(self, bytearray(size))
        self.stream = stream
        self.total = total
        self.base = 0              # stream offset of d[0]
        self.fill = 0              # valid bytes in d
        self.mv = memoryview(self.d)
        self.ensure()

    def more(self):
        return self.base + self.i < self.total

    def ensure(self):
        if self.fill - self.i >= MAX_RECORD or self.base + self.fill >= self.total:
            return
        d, i, n = self.d, self.i, self.fill - self.i
        d[0:n] = d[i:self.fill]
        self.base += i
        self.i = 0
        self.fill = n
        want = min(len(d), self.total - self.base)
        while self.fill < want:
            k = self.stream.readinto(self.mv[self.fill:want])
            if not k:
                raise Divergence("the log stream ended at byte %d of %d" % (self.base + self.fill, self.total))
            self.fill += k


class Uart:
    def __init__(self, log, k):
        self.log = log
        self.k = k
        self.cb = None

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        h = self.log.take(hf.W)
        if h[3] != self.k or h[4] != len(buf) or not self.log.same(buf, h[4]):
            raise Divergence("UART %d write differs" % self.k)

    def set_baud(self, baud):
        h = self.log.take(hf.B)
        if h[3] != self.k or h[4] != baud:
            raise Divergence("UART %d baud %d, recorded %d" % (self.k, baud, b))


class Out:
    """A serial port whose writes are collected (the JN's UART and VCP).

    Writes must come in the same order and with the same lengths as recorded; their bytes are not
    compared here (float results may differ in the last bit between libm builds) but on the host,
    value by value (``hil.replay.jn``)."""

    def __init__(self, log, k, size=2048):
        self.log = log
        self.k = k
        self.cb = None
        self.out = OutBuffer(size)

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        n = len(buf)
        lg = self.log
        if lg.fast and not _thumb.write(lg.st, buf, self.out.st, self.k | (n << 8)):
            return
        h = lg.take(hf.W)
        if h[3] != self.k or h[4] != n:
            raise Divergence("port %d write of %d bytes, recorded port %d %d bytes" % (self.k, n, h[3], h[4]))
        self.out.add(buf, n)


class Spi:
    def __init__(self, log):
        self.log = log

    def transfer(self, cs, tx, rx, n):
        lg = self.log
        if lg.fast and not _thumb.spi(lg.st, tx, rx, cs | (n << 8)):
            return
        h = lg.take(hf.S)
        if h[3] != cs or h[4] != n:
            raise Divergence("SPI transfer cs %d n %d, recorded cs %d n %d" % (cs, n, h[3], h[4]))
        d, i = lg.d, lg.at
        for k in range(n):
            if d[i + k] != tx[k]:
                raise Divergence("SPI MOSI differs at byte %d" % (i + k))
        for k in range(n):
            rx[k] = d[i + n + k]


class Pin:
    def __init__(self, log):
        self.log = log

    def value(self, v=None):
        if v is not None and self.log.take(hf.P)[3] != (1 if v else 0):
            raise Divergence("RESET pin level differs")
        return 1


class Timer:
    def __init__(self, log):
        self.log = log
        self.cb = None

    def start(self, period_us, cb):
        self.log.take(hf.M)
        self.cb = cb


class Can:
    """The JSD's CAN controller: send results from the log; frames collected as id<H> + 8 bytes."""

    def __init__(self, log):
        self.log = log
        self.err_cb = None
        self.rx_cb = None
        self.frames = OutBuffer(1024)      # 32 records between flushes: <= 32 frames

    def on_error(self, cb):
        self.err_cb = cb

    def on_rx(self, cb):
        self.rx_cb = cb

    def reinit(self):
        pass

    def send(self, can_id, data, n):
        lg = self.log
        if lg.fast and n == 8:
            r = _thumb.can_send(lg.st, data, self.frames.st, can_id)
            if r == 0:
                return True
            if r >= 0x100:
                self.err_cb(r - 0x100)
                return False
        h = lg.take(hf.C)
        if not h[3]:
            self.err_cb(h[4])
            return False
        fr = self.frames
        fr.add2(can_id & 0xFF, can_id >> 8)
        fr.add(data, n)
        return True


class Ports:
    pass


def apply(f, a, b=None, c=None):
    """f(a), f(a, b) or f(a, b, c): a handler's call without building an argument tuple."""
    if b is None:
        f(a)
    elif c is None:
        f(a, b)
    else:
        f(a, b, c)


class NoStats:
    """``run``'s measuring hook that measures nothing (the WebAssembly replay)."""

    def call(self, tag, f, a, b=None, c=None):
        apply(f, a, b, c)


def run(log, unit, timer, rx_ports, extra, stats=None, every=None, each=0):
    """Feed the recorded inputs to the firmware until the log ends.

    V: ``unit.service(t)``; T: the timer's callback; R: the rx callback of ``rx_ports[k]``;
    ``extra``: {tag: handler(first header value, data offset)} for the unit's own inputs.
    ``stats``: a hook whose ``call(tag, f, args...)`` runs each input's handler (and may measure
    it); ``every``: called every ``each`` records (to flush outputs).  Allocates nothing per record
    (the board replay's heap figures are the firmware's)."""
    d = log.d
    rxbuf = bytearray(512)
    h = hf.cursor()                      # this loop's own (the handlers' requests use ``log.h``)
    st = stats or NoStats()
    service = unit.service
    cur = log.st                         # the cursor: [1] next record, [3] records taken
    k_each = 0
    while log.more():
        log.ensure()
        if every is not None:
            k_each += 1
            if k_each >= each:
                k_each = 0
                every()
        hf.parse_into(d, cur[1], h)
        tag = h[0]
        at = h[1]
        cur[1] = h[2]
        cur[3] += 1
        if tag == hf.V:
            st.call(tag, service, h[3])
        elif tag == hf.T:
            st.call(tag, timer.cb, timer)
        elif tag == hf.R:
            k = h[3]
            n = h[4]
            for j in range(n):
                rxbuf[j] = d[at + j]
            st.call(tag, rx_ports[k].cb, rxbuf, n)
        elif tag in extra:
            st.call(tag, extra[tag], h[3], at)
        else:
            raise Divergence("at byte %d: recorded %s, but the firmware did not ask for it" % (at - 1, chr(tag)))
