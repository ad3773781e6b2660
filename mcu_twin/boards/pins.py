"""Pins, peripherals and timer settings of the two boards (SPEC.md 3, 5, 6), as tables.

The JSD is an STM32F405 (the thesis' chip; a pyboard v1.1 is one), the JN an STM32F407.  Both run
the core at 168 MHz with APB1 at 42 MHz, so TIM2-TIM5 count at ``TIMER_CLOCK_HZ`` = 84 MHz
(the timer clock is twice APB1 when APB1 is divided).

Decisions where SPEC.md is silent (docs/board.md):
* CAN1 of the JSD on PD0 (RX) / PD1 (TX): the pyboard's default CAN1 pins PB8/PB9 collide with the
  ADCs' RESET on PB9.  MicroPython's stm32 port takes CAN pins from the board definition
  (``MICROPY_HW_CAN1_TX``/``_RX``), so a JSD board definition sets them (docs/board.md); the JN
  keeps PB8/PB9.
* The JN's 100 Hz pacing (the thesis' SysTick) is TIM2: MicroPython owns SysTick (its 1 ms tick).
* TIM5 (the thesis' 8 kHz timer for the 8 ms ADC settling) is not used: the firmware waits on the
  1 kHz tick's time stamps (``ads1282.SETTLE_WAIT_US``).
"""
from mcu_twin.compat import const
from mcu_twin.drivers import dsp3100, hmr2300, neo6

TIMER_CLOCK_HZ = const(84000000)     # [Hz] TIM2-TIM5 (APB1 42 MHz x 2)

# UART: (name, MicroPython UART id, baud, data bits, parity (None/0 even/1 odd), stop bits, rx pin)
JSD_UARTS = (
    ("gyro_x", 3, dsp3100.BAUD, 8, 1, 1, "B11"),       # KVH DSP-3100, RS-422, 8O1, receive only (SPEC 3.1)
    ("gyro_y", 4, dsp3100.BAUD, 8, 1, 1, "C11"),
    ("gyro_z", 6, dsp3100.BAUD, 8, 1, 1, "C7"),
    ("mag", 2, hmr2300.BAUD, 8, None, 1, "A3"),        # HMR2300, RS-232 8N1 (SPEC 3.3), TX PA2
    ("gps", 1, neo6.FACTORY_BAUD, 8, None, 1, "A10"),  # NEO-6, 8N1 (SPEC 3.4), TX PA9; its baud search moves it
)
JN_HOST_BAUD = const(115200)         # [baud] the JN's RS-232 to the PC (SPEC 6: USART1 115200 8N1)
JN_UARTS = (
    ("host", 1, JN_HOST_BAUD, 8, None, 1, "A10"),       # RS-232 to the PC, 8N1 (SPEC 6), TX PA9
)

# The ADS1282s on SPI1 (SPEC 3.2): PA5 SCK, PA6 MISO, PA7 MOSI, mode 0 (idle low, rising edge), MSB first
SPI_BUS = const(1)
SPI_BAUD = const(1312500)            # [Hz] 84 MHz / 64: the nearest divider step to the thesis' 1.3 MHz
ADC_CS = ("B0", "C4", "A4")          # X, Y, Z chip selects (active low)
ADC_DRDY = ("B1", "C5", "B6")        # X, Y, Z data ready (falling edge)
ADC_RESET = "B9"                     # common RESET (active low)

# CAN1, 1 Mbit/s: APB1 42 MHz / prescaler 3 = 14 MHz, 14 quanta per bit
CAN_BUS = const(1)
CAN_BAUD = const(1000000)            # [bit/s]
CAN_PRESCALER = const(3)
CAN_SJW = const(1)
CAN_BS1 = const(11)                  # sample point (1 + 11) / 14 = 85.7 %
CAN_BS2 = const(2)
APB1_HZ = const(42000000)            # [Hz] the CAN clock
JSD_CAN_PINS = ("D0", "D1")          # RX, TX (decision above)
JN_CAN_PINS = ("B8", "B9")

# Timers: (name, timer id, period [us])
JSD_TICK = ("tick", 3, 1000)         # TIM3, 1 kHz, started at the first gyro burst (SPEC 5)
JN_SYSTICK = ("systick", 2, 10000)   # TIM2, 100 Hz (SPEC 6)

LED = "A13"                          # the status LED (pyboard v1.1: LED(1) is A13)


def can_bit_rate(apb1_hz=APB1_HZ, prescaler=CAN_PRESCALER, bs1=CAN_BS1, bs2=CAN_BS2):
    """[bit/s] of the bxCAN settings: one bit = (1 + bs1 + bs2) quanta of ``prescaler`` APB1 clocks."""
    return apb1_hz // (prescaler * (1 + bs1 + bs2))


def timer_divisors(period_us, clock_hz=TIMER_CLOCK_HZ):
    """(prescaler, auto-reload) register values for a ``period_us`` [us] update period: the counter
    at 1 MHz (PSC = clock/1 MHz - 1) and ARR = period - 1, exact for whole microseconds."""
    psc = clock_hz // 1000000 - 1
    if (psc + 1) * 1000000 != clock_hz:
        raise ValueError("timer clock %d Hz is not a whole number of MHz" % clock_hz)
    arr = period_us - 1
    if not 0 <= arr <= 0xFFFF:
        raise ValueError("timer period %d us does not fit a 16-bit counter at 1 MHz" % period_us)
    return psc, arr
