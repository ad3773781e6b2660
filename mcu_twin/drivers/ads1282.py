"""TI ADS1282 32-bit delta-sigma ADC: commands, registers, scaling (SPEC.md 3.2).

The register map and reset values are the datasheet's (SBAS418, "Register
Map"); the configuration is the thesis': pulse-SYNC, high-resolution mode,
sinc filter only at 8 kSPS (DR = 000 in sinc mode), channel 1, PGA 1, and
channel 2 every 10 s for the accelerometer's temperature output.
Output words are 32-bit two's complement, MSB first on the wire.
"""
from array import array

from mcu_twin.compat import const, ticks_add, ticks_diff

# --- commands (first byte on MOSI) ---
CMD_WAKEUP = const(0x00)
CMD_STANDBY = const(0x02)
CMD_SYNC = const(0x04)
CMD_RESET = const(0x06)
CMD_RDATAC = const(0x10)
CMD_SDATAC = const(0x11)
CMD_RDATA = const(0x12)
CMD_RREG = const(0x20)   # | address; second byte = count - 1
CMD_WREG = const(0x40)   # | address; second byte = count - 1, then data
CMD_OFSCAL = const(0x60)
CMD_GANCAL = const(0x61)

# --- registers ---
REG_ID = const(0x00)
REG_CONFIG0 = const(0x01)
REG_CONFIG1 = const(0x02)
REG_HPF0 = const(0x03)
REG_HPF1 = const(0x04)
REG_OFC0 = const(0x05)
REG_OFC1 = const(0x06)
REG_OFC2 = const(0x07)
REG_FSC0 = const(0x08)
REG_FSC1 = const(0x09)
REG_FSC2 = const(0x0A)
NUM_REGS = const(11)

# Reset values, index = address.  ID's upper nibble is factory-set: compare
# only ``ID_RESET_MASK`` bits of it.
RESET_VALUES = (0x00, 0x52, 0x08, 0x32, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40)
ID_RESET_MASK = const(0x0F)

# CONFIG0 = SYNC(0 pulse) | 1 (high-resolution) | DR=000 | PHASE 0 | FILTR=01 (sinc)
CONFIG0_RUN = const(0x41)
CONFIG1_CH1 = const(0x08)      # MUX 000 = AINP1/AINN1, CHOP on, PGA 1
CONFIG1_CH2 = const(0x18)      # MUX 001 = AINP2/AINN2 (temperature), CHOP on, PGA 1
CONFIG1_MUX_MASK = const(0x70)

FCLK_HZ = 4096000               # ADC master clock
DATA_RATE_HZ = const(8000)      # sinc-only output rate with DR = 000
SETTLE_CONVERSIONS = const(64)  # conversions after a mux/config change (8 ms)
RESET_LOW_MIN_S = 2.0 / 4096000.0  # RESET pin low >= 2 fCLK periods

# --- scaling (SPEC 3.2, thesis eq. 13-16) ---
LSB_V = 2.328306439e-9          # [V per count]
R_ACC_OHM = 150.0               # Ra
R_TEMP_OHM = 1000.0             # Rt
I_ACC_A_PER_G = 1.52e-3         # Iz [A/g]
I_TEMP_A_PER_K = 1e-6           # It [A/K]
HSCA_Z = 1.02118703464912e-8    # [g per count] = LSB/(Ra*Iz)
HSCA_T = 2.328306439e-6         # [K per count] = LSB/(Rt*It)
KELVIN_OFFSET = 273.15
V_PER_G = R_ACC_OHM * I_ACC_A_PER_G   # acceleration channel [V/g]
V_PER_K = R_TEMP_OHM * I_TEMP_A_PER_K  # temperature channel [V/K]


def decode_word(b0, b1, b2, b3):
    """32-bit two's complement, MSB first (SPEC 3.2 Decision).  The sign from the first byte as a
    signed byte, so a word within +-2**30 (+-11 g, +-2.5 V) stays a MicroPython small int: no
    allocation in the DRDY handler (``b0 << 24`` of an unsigned byte, or ``& 0x80000000``, would
    make long ints on a 32-bit board)."""
    return (((b0 ^ 0x80) - 0x80) << 24) | (b1 << 16) | (b2 << 8) | b3


# ----------------------------------------------------------------------------- driver
S_RESET_LOW = const(0)
S_RESET_HIGH = const(1)
S_VERIFY = const(2)
S_RUN = const(3)
MAX_TRIES = const(5)
WATCHDOG_MS = const(32)
WATCHDOG_US = const(WATCHDOG_MS * 1000)   # [us], what the 1 ms tick compares with
SETTLE_US = const(8000)           # 64 DRS periods at 8 kHz
# one tick more than the settling: the switch and the read are each done in a main-loop pass some
# time after their tick; a read served sooner after its tick than the switch was would otherwise
# take the 63rd conversion, 1/64 of it the old input (a temperature ~4 K off: found in HIL, issue 18)
SETTLE_WAIT_US = const(SETTLE_US + 1000)
TEMP_PERIOD_MS = const(10000)      # [ms] (thesis: 1000; docs/jsd.md)
TEMP_FIRST = const(10)             # the first readings 1 s apart: the correction's rate is known early
P_ACC = const(0)                  # reading channel 1
P_TEMP_SETTLE = const(1)
P_TEMP_READ = const(2)
P_ACC_SETTLE = const(3)


class Ads1282Bank:
    """The three accelerometer ADCs on one SPI bus with a common RESET (SPEC.md 3.2, 5).

    ``poll(now_us)`` runs the start-up from the main loop: RESET low for one
    poll (>= 2 fCLK periods), high, then per ADC SDATAC + read all registers
    and compare with the datasheet values; any mismatch repeats the common
    reset, and an ADC that fails ``MAX_TRIES`` times is marked failed
    (``failed`` bit mask, reported) and left out; then CONFIG0/CONFIG1 are
    written and verified by reading back.
    Times are ticks [us] (``compat.ticks_*``: they wrap).
    ``tick(now_us)`` is the 1 ms (TIM3) work: RDATA to every working ADC at
    once; on each DRDY ``on_drdy(i)`` clocks out its word.  At start and every 10 s all
    working ADCs switch to channel 2, wait 64 DRS periods (8 ms: on the board
    the 8 kHz TIM5 counts them; here a deadline the 1 ms tick checks), read the
    temperature, switch back and wait again; acceleration reads pause
    meanwhile (``acc_new`` stays clear, the last values hold).  Every ``TEMP_PERIOD_MS`` (the first
    ``TEMP_FIRST`` a second apart), not the thesis' second: each reading costs ~20 ms of accelerometer data, and on a car the engine's
    vibration over the missing milliseconds does not average out (docs/jsd.md).  If a working
    ADC has not answered for ``WATCHDOG_MS``, every ADC and the SPI are
    re-initialised (``reinits``).
    Results: ``acc_count``/``temp_count`` (raw codes), ``acc_new``/``temp_new``
    bit masks (and ``on_temperature(i)`` per temperature word, when set), ``state``, ``failed``.
    """

    def __init__(self, spi, reset_pin, n=3):
        self.spi, self.reset_pin, self.n = spi, reset_pin, n
        self.tx = bytearray(16)
        self.rx = bytearray(16)
        # the steady state's transfers in buffers of their exact length: a board's SPI then takes
        # them whole (a shorter part of a buffer would be a memoryview: an object a transfer)
        self.tx1, self.rx1 = bytearray(1), bytearray(1)       # a command
        self.tx4, self.rx4 = bytearray(4), bytearray(4)       # a register pair written; a word read
        self.zeros = bytes(4)                 # MOSI while clocking out a word
        self.acc_count = array("i", [0] * n)
        self.temp_count = array("i", [0] * n)
        self.last_answer_us = array("i", [0] * n)     # ticks [us] (< 2**30: they fit)
        self.tries = bytearray(n)
        self.acc_new = 0
        self.temp_new = 0
        self.on_temperature = None        # a hook(i) called with each temperature word (``temp_count``)
        self.failed = 0
        self.verified = 0
        self.state = S_RESET_LOW
        self.phase = P_ACC
        self.deadline_us = 0
        self.temp_wait_ms = 0             # ticks (1 ms) to the next temperature reading (a count, not
                                          # ticks_us: 10 s may exceed half a wrapping clock's period)
        self.n_temp = 0                   # temperature readings started
        self.now_us = 0
        self.reinits = 0
        self.reg_errors = 0

    # ------------------------------------------------------------------ SPI helpers
    def _cmd(self, i, c):
        self.tx1[0] = c
        self.spi.transfer(i, self.tx1, self.rx1, 1)

    def _wreg_frame(self, addr, a, b):
        """WREG of the register pair at ``addr`` (values ``a``, ``b``) into ``tx4``; returns it."""
        tx = self.tx4
        tx[0] = CMD_WREG | addr
        tx[1] = 1
        tx[2] = a
        tx[3] = b
        return tx

    def _wreg(self, i, addr, a, b):
        self.spi.transfer(i, self._wreg_frame(addr, a, b), self.rx4, 4)

    def _rreg(self, i, addr, count):
        tx = self.tx
        tx[0] = CMD_RREG | addr
        tx[1] = count - 1
        for k in range(count):
            tx[2 + k] = 0
        self.spi.transfer(i, tx, self.rx, 2 + count)
        return 2                              # offset of the first register in rx

    def _working(self, i):
        return not (self.failed >> i) & 1

    # ------------------------------------------------------------------ start-up
    def poll(self, now_us):
        self.now_us = now_us
        st = self.state
        if st == S_RESET_LOW:
            self.reset_pin.value(0)
            self.state = S_RESET_HIGH
        elif st == S_RESET_HIGH:
            self.reset_pin.value(1)
            self.state = S_VERIFY
        elif st == S_VERIFY:
            self._verify()

    def _verify(self):
        retry = False
        for i in range(self.n):
            if not self._working(i) or (self.verified >> i) & 1:
                continue
            self._cmd(i, CMD_SDATAC)
            o = self._rreg(i, REG_ID, NUM_REGS)
            ok = (self.rx[o] & ID_RESET_MASK) == RESET_VALUES[0]
            for a in range(1, NUM_REGS):
                if self.rx[o + a] != RESET_VALUES[a]:
                    ok = False
            if ok:
                self._wreg(i, REG_CONFIG0, CONFIG0_RUN, CONFIG1_CH1)
                o = self._rreg(i, REG_CONFIG0, 2)
                ok = self.rx[o] == CONFIG0_RUN and self.rx[o + 1] == CONFIG1_CH1
                if not ok:
                    self.reg_errors += 1
            if ok:
                self.verified |= 1 << i
            else:
                self.tries[i] += 1
                if self.tries[i] >= MAX_TRIES:
                    self.failed |= 1 << i          # reported through ``failed``; carry on without it
                else:
                    retry = True
        if retry:
            self.state = S_RESET_LOW               # the RESET line is common: reset again
            self.verified = 0
            return
        self.state = S_RUN
        self.phase = P_ACC
        self.temp_wait_ms = 0                    # the first temperature right away, then every 10 s
        for i in range(self.n):
            self.last_answer_us[i] = self.now_us

    def reinit(self):
        """Start over: common reset, verify, configure (failed ADCs stay out)."""
        self.state = S_RESET_LOW
        self.verified = 0
        for i in range(self.n):
            self.tries[i] = 0
        self.reinits += 1

    # ------------------------------------------------------------------ 1 ms work
    def tick(self, now_us):
        self.now_us = now_us
        if self.state != S_RUN:
            self.poll(now_us)
            return
        failed = self.failed
        last = self.last_answer_us
        for i in range(self.n):
            if not (failed >> i) & 1 and ticks_diff(now_us, last[i]) >= WATCHDOG_US:
                self.reinit()
                return
        ph = self.phase
        read = False                            # the temperature word: RDATA once the input settled
        self.temp_wait_ms -= 1
        if ph == P_ACC and self.temp_wait_ms <= 0:
            self.n_temp += 1
            self.temp_wait_ms += 1000 if self.n_temp < TEMP_FIRST else TEMP_PERIOD_MS
            self._mux_all(CONFIG1_CH2)
            self.phase = P_TEMP_SETTLE
        elif ph == P_TEMP_SETTLE and ticks_diff(now_us, self.deadline_us) >= 0:
            self.phase = P_TEMP_READ
            read = True
        elif ph == P_TEMP_READ:
            self._mux_all(CONFIG1_CH1)
            self.phase = P_ACC_SETTLE
        elif ph == P_ACC_SETTLE and ticks_diff(now_us, self.deadline_us) >= 0:
            self.phase = P_ACC
        if read or self.phase == P_ACC:         # RDATA to every working ADC (no call per ADC but the port's)
            spi, tx, rx = self.spi, self.tx1, self.rx1
            tx[0] = CMD_RDATA
            for i in range(self.n):
                if not (failed >> i) & 1:
                    spi.transfer(i, tx, rx, 1)

    def _mux_all(self, config1):
        """CONFIG0/CONFIG1 to every working ADC (one frame, a transfer each): the input multiplexer."""
        failed = self.failed
        spi, rx = self.spi, self.rx4
        tx = self._wreg_frame(REG_CONFIG0, CONFIG0_RUN, config1)
        for i in range(self.n):
            if not (failed >> i) & 1:
                spi.transfer(i, tx, rx, 4)
        dl = ticks_add(self.now_us, SETTLE_WAIT_US)
        self.deadline_us = dl
        last = self.last_answer_us
        for i in range(self.n):                   # switching is not silence: restart the watchdog
            last[i] = dl

    def on_drdy(self, i):
        """DRDY falling edge of ADC ``i``: clock out its 4-byte word."""
        rx = self.rx4
        self.spi.transfer(i, self.zeros, rx, 4)
        v = decode_word(rx[0], rx[1], rx[2], rx[3])
        self.last_answer_us[i] = self.now_us
        if self.phase == P_TEMP_READ:
            self.temp_count[i] = v
            self.temp_new |= 1 << i
            if self.on_temperature is not None:
                self.on_temperature(i)
        elif self.phase == P_ACC:
            self.acc_count[i] = v
            self.acc_new |= 1 << i
