"""The replays on a board's MicroPython (runs INSIDE the QEMU Cortex-M4F float32 build, issue 17).

The HAL log sits in the board's memory (QEMU loads it at ``LOG_ADDR``; ``uctypes.bytearray_at``
views it without a copy); the firmware comes from the ROMFS image, as ``mpy-cross`` output run
from ROM.  Printed lines (the host parses them, ``hil.replay.qemu``):
``C <hex>`` CAN frames the JSD sent (id<H> + 8 bytes each) / ``O <hex>`` bytes the JN wrote to its
VCP; ``N <tag> <calls> <sum> <max> <alloc sum> <alloc max> <collected>`` per input kind -- the
handler's cost in ``time.ticks_us`` units (with ``-icount shift=0``: 1000 guest instructions) and
the heap bytes it allocated (``gc.mem_alloc`` deltas; calls during which a collection ran are
counted in ``collected`` and not in the allocation figures); ``H <after boot> <after setup>
<at end> <heap size>`` (bytes in use after ``gc.collect``); ``E <records>``.
"""
import gc
import sys
import time

import binascii
import uctypes

from hil.replay.mpy import hal_format as hf
from hil.replay.mpy.ports import Log, apply, run as run_log

LOG_ADDR = 0x21100000            # in the MPS2 board's 16 MB PSRAM, after the ROMFS image
FLUSH_EVERY = 32                 # records between output flushes


class Budget:
    """``ports.run``'s measuring hook: each handler's ticks and heap bytes, per record tag."""

    def __init__(self):
        self.calls = [0] * 128
        self.sum = [0] * 128
        self.max = [0] * 128
        self.asum = [0] * 128
        self.amax = [0] * 128
        self.gcs = [0] * 128

    def call(self, tag, f, a, b=None, c=None):
        m0 = gc.mem_alloc()
        t0 = time.ticks_us()
        apply(f, a, b, c)
        dt = time.ticks_diff(time.ticks_us(), t0)
        dm = gc.mem_alloc() - m0
        self.calls[tag] += 1
        self.sum[tag] += dt
        if dt > self.max[tag]:
            self.max[tag] = dt
        if dm < 0:
            self.gcs[tag] += 1
        else:
            self.asum[tag] += dm
            if dm > self.amax[tag]:
                self.amax[tag] = dm

    def report(self):
        for tag in range(128):
            if self.calls[tag]:
                print("N", tag, self.calls[tag], self.sum[tag], self.max[tag], self.asum[tag], self.amax[tag],
                      self.gcs[tag])


def _heap():
    gc.collect()
    return gc.mem_alloc()


def _flush(kind, buf):
    """``buf`` as hex lines of <= 64 bytes (small allocations: the firmware's heap is the budget)."""
    mv = memoryview(buf)
    for k in range(0, len(buf), 64):
        sys.stdout.write(kind)
        sys.stdout.write(" ")
        sys.stdout.write(binascii.hexlify(mv[k:k + 64]))
        sys.stdout.write("\n")


def jsd(n_bytes, unit_kw, boot_heap):
    from hil.replay.mpy import jsd_main
    log = Log(uctypes.bytearray_at(LOG_ADDR, n_bytes))
    p, unit, uarts, extra = jsd_main.build(log, unit_kw)

    def flush():
        _flush("C", p.can.frames)
        p.can.frames = bytearray()

    _measure(log, unit, p.tick_timer, uarts, extra, flush, boot_heap)


def jn(n_bytes, unit_kw, config_json, boot_heap):
    import json
    from hil.replay.mpy import jn_main
    from mcu_twin import config
    log = Log(uctypes.bytearray_at(LOG_ADDR, n_bytes))
    p, unit, outs, extra = jn_main.build(log, unit_kw, config.UnitConfig(json.loads(config_json)))

    def flush():
        _flush("O", p.vcp.out)
        p.vcp.out = bytearray()
        p.uart.out = bytearray()

    _measure(log, unit, p.systick, outs, extra, flush, boot_heap)


def _measure(log, unit, timer, ports, extra, flush, boot_heap):
    setup = _heap()
    b = Budget()
    run_log(log, unit, timer, ports, extra, b, flush, FLUSH_EVERY)
    flush()
    _report(b, log, boot_heap, setup)


def _report(b, log, boot_heap, setup):
    b.report()
    print("H", boot_heap, setup, _heap(), gc.mem_alloc() + gc.mem_free())
    print("E", log.count)
