"""The replays on a board's MicroPython (runs INSIDE the QEMU Cortex-M4F float32 build, issue 17).

The HAL log sits in the board's memory (QEMU loads it at ``LOG_ADDR``; ``uctypes.bytearray_at``
views it without a copy); the firmware comes from the ROMFS image, as ``mpy-cross`` output run
from ROM -- the JN's frozen into the board's firmware (``hil.replay.qemu.board_for``).  Printed
lines (the host parses them, ``hil.replay.jsd.run_m4``):
* ``C <hex>`` CAN frames the JSD sent (id<H> + 8 bytes each) / ``O <hex>`` bytes the JN wrote to
  its VCP;
* ``N <tag> <calls> <sum> <max> <alloc sum> <alloc max> <collected> <allocating> <steady calls>
  <steady sum> <steady max>`` per input kind: the handler's cost in counts of the board's timer
  (``start_clock``; ``INSN_PER_COUNT`` guest instructions each under ``-icount shift=0``) and the
  heap bytes it allocated (``gc.mem_alloc`` deltas; calls during which a collection ran are
  counted in ``collected`` and not in the allocation figures; ``allocating``: the calls that
  allocated anything, those with a collection included); ``steady``: the calls of the steady
  state, with ``lock`` run under ``micropython.heap_lock()`` -- nothing can be allocated (a
  function's frame then goes on the C stack instead of the heap, as the board's firmware runs it,
  ``mcu_twin.boards``) and the first handler that tries stops the replay with ``L <tag> <record>
  <handler> <unit state>``;
* ``K <locked calls>``, ``W <tag> <record>`` (each tag's worst steady call), ``H <after boot>
  <after setup> <at end> <heap size>`` (bytes in use after ``gc.collect``), ``E <records>``.
The replay's own ports and loop allocate nothing per record (``ports``), so the heap figures are
the firmware's; its busiest ports run at a C driver's cost (``ports_thumb``).
"""
import gc
import machine
import micropython
import sys

import binascii
import uctypes

from hil.replay.mpy import hal_format as hf
from hil.replay.mpy.ports import Log, apply, run as run_log

LOG_ADDR = 0x21100000            # in the MPS2 board's 16 MB PSRAM, after the ROMFS image
FLUSH_EVERY = 32                 # records between output flushes


class Budget:
    """``ports.run``'s measuring hook: each handler's ticks and heap bytes, per record tag.
    ``steady``: None, or a function saying whether the unit is in its steady state -- its handlers
    then run with the heap locked."""

    def __init__(self, steady=None, log=None, lock_tags=None):
        self.steady = steady
        self.lock_tags = lock_tags          # None: every handler; or the tags locked (a diagnosis)
        self.where = lambda: ""
        self.log = log
        self.locked = 0
        self.calls = [0] * 128
        self.sum = [0] * 128
        self.max = [0] * 128
        self.asum = [0] * 128
        self.amax = [0] * 128
        self.gcs = [0] * 128
        self.acalls = [0] * 128
        self.scalls = [0] * 128             # the steady state's (locked) calls: count, sum, max
        self.ssum = [0] * 128
        self.smax = [0] * 128
        self.smax_at = [0] * 128            # the record of each worst steady call
        self.nmax = [0] * 128               # the worst call during which no collection ran

    def call(self, tag, f, a, b=None, c=None):
        lock = self.steady is not None and (self.lock_tags is None or tag in self.lock_tags) and self.steady()
        m0 = gc.mem_alloc()
        t0 = machine.mem32[TIMER0_VALUE]
        if lock:
            micropython.heap_lock()
            try:
                apply(f, a, b, c)
            except MemoryError as e:
                micropython.heap_unlock()
                print("L", tag, self.log.count, f, self.where())
                sys.print_exception(e, sys.stdout)
                raise
            micropython.heap_unlock()
            self.locked += 1
        else:
            apply(f, a, b, c)
        dt = (t0 - machine.mem32[TIMER0_VALUE]) & CLOCK_MASK
        dm = gc.mem_alloc() - m0
        if lock:
            self.scalls[tag] += 1
            self.ssum[tag] += dt
            if dt > self.smax[tag]:
                self.smax[tag] = dt
                self.smax_at[tag] = self.log.count
        self.calls[tag] += 1
        self.sum[tag] += dt
        if dt > self.max[tag]:
            self.max[tag] = dt
        if dm:
            self.acalls[tag] += 1
        if dm < 0:
            self.gcs[tag] += 1
        else:
            if dt > self.nmax[tag]:
                self.nmax[tag] = dt
            self.asum[tag] += dm
            if dm > self.amax[tag]:
                self.amax[tag] = dm

    def report(self):
        for tag in range(128):
            if self.calls[tag]:
                print("N", tag, self.calls[tag], self.sum[tag], self.max[tag], self.asum[tag], self.amax[tag],
                      self.gcs[tag], self.acalls[tag], self.scalls[tag], self.ssum[tag], self.smax[tag],
                      self.nmax[tag])


TIMER0 = 0x40000000              # the MPS2's CMSDK APB timer 0: a 25 MHz down-counter (QEMU mps2-an386)
TIMER0_VALUE = TIMER0 + 4         # (made once: an address >= 2**30 is a long int on the board)
CLOCK_MASK = 0x3FFFFFFF           # its reload: the count stays a small int (no allocation to read it)
INSN_PER_COUNT = 40               # guest instructions per count under ``-icount shift=0`` (1 ns each)


def start_clock():
    """The handlers' clock: ``time.ticks_us`` would do, but the QEMU port reads its millisecond
    count and then SysTick's counter without a retry, so a read straddling SysTick's reload comes
    out 1000 us early (a handler measured ~1 M instructions long); one register read cannot
    straddle anything."""
    machine.mem32[TIMER0 + 8] = CLOCK_MASK
    machine.mem32[TIMER0_VALUE] = CLOCK_MASK
    machine.mem32[TIMER0] = 1


def _heap():
    gc.collect()
    return gc.mem_alloc()


def _flush(kind, out):
    """``out`` (``ports.OutBuffer``) as hex lines of <= 64 bytes, then cleared (small allocations,
    between the handlers: the firmware's heap is the budget)."""
    mv = out.view()
    for k in range(0, out.n, 64):
        sys.stdout.write(kind)
        sys.stdout.write(" ")
        sys.stdout.write(binascii.hexlify(mv[k:k + 64]))
        sys.stdout.write("\n")
    out.clear()


JSD_STEADY_TICKS = 1000           # [ms] the JSD's steady state: from 1 s after its tick started
JN_STEADY_MS = 1000               # [ms] the JN's: from 1 s (100 cycles) of its run time after its filter started


def jsd(n_bytes, unit_kw, boot_heap, lock=False, lock_tags=None):
    from hil.replay.mpy import jsd_main
    log = Log(uctypes.bytearray_at(LOG_ADDR, n_bytes))
    p, unit, uarts, extra = jsd_main.build(log, unit_kw)

    def flush():
        _flush("C", p.can.frames)

    def steady():
        return unit.ticks >= JSD_STEADY_TICKS

    def where():
        nm = None if unit.gps is None else unit.gps.nmea
        return "tick %d (%% 10: %d) adc phase %d temp_new %d gps new %s" % (
            unit.ticks, unit.ticks % 10, unit.adc.phase, unit.adc.temp_new, nm and nm.new)

    _measure(log, unit, p.tick_timer, uarts, extra, flush, boot_heap, steady if lock else None, lock_tags, where)


def jn(n_bytes, unit_kw, config_json, boot_heap, lock=False, lock_tags=None):
    import json
    from hil.replay.mpy import jn_main
    from mcu_twin import config
    log = Log(uctypes.bytearray_at(LOG_ADDR, n_bytes))
    p, unit, outs, extra = jn_main.build(log, unit_kw, config.UnitConfig(json.loads(config_json)))

    def flush():
        _flush("O", p.vcp.out)
        p.uart.out.clear()

    run_from = [-1]

    def steady():
        if unit.state != jn_main.ST_RUN:
            return False
        if run_from[0] < 0:
            run_from[0] = unit.up.ms
        return unit.up.ms - run_from[0] >= JN_STEADY_MS

    _measure(log, unit, p.systick, outs, extra, flush, boot_heap, steady if lock else None, lock_tags)


def _measure(log, unit, timer, ports, extra, flush, boot_heap, steady=None, lock_tags=None, where=None):
    start_clock()
    setup = _heap()
    b = Budget(steady, log, lock_tags)
    if where is not None:
        b.where = where
    run_log(log, unit, timer, ports, extra, b, flush, FLUSH_EVERY)
    flush()
    _report(b, log, boot_heap, setup)


def _report(b, log, boot_heap, setup):
    b.report()
    print("K", b.locked)
    for t in range(128):
        if b.scalls[t]:
            print("W", t, b.smax_at[t])
    print("H", boot_heap, setup, _heap(), gc.mem_alloc() + gc.mem_free())
    print("E", log.count)
