"""``main.py`` of the JSD board (``tgins board deploy --unit jsd`` copies it as ``main.py``).

MicroPython runs it after boot: the ports bound to ``pyb`` (``boards.stm32f4``), the unit with the
thesis' calibration (``units.jsd`` defaults), the DRDY lines to its ADCs, then the main loop for
ever.  ``main(hw, ...)`` takes another hardware module for checks (the QEMU STM32F405)."""
import time

from mcu_twin.boards import stm32f4
from mcu_twin.units.jsd import Jsd


def main(hw=None, boot_wait_us=20000000, until=None):
    """The unit on ``hw`` (default ``pyb``); ``until()`` True ends the loop (a board never ends)."""
    if hw is None:
        import pyb as hw
    board, ports = stm32f4.jsd(hw)
    unit = Jsd(ports, boot_wait_us=boot_wait_us, power_up_us=time.ticks_us())
    stm32f4.bind_drdy(board, hw, unit)
    stm32f4.run(board, unit, time.ticks_us, idle=getattr(hw, "wfi", None), until=until)
    return board, unit


if __name__ == "__main__":
    main()
