"""``main.py`` of the JN board (``tgins board deploy --unit jn`` copies it as ``main.py``, with the
unit configuration as ``unit.json`` beside it).

MicroPython runs it after boot: the configuration read from ``unit.json`` (all the unit knows of
itself: ``mcu_twin.config``), the ports bound to ``pyb`` (``boards.stm32f4``), the unit started
(its 100 Hz TIM2 and the first status message), then the main loop for ever."""
import gc
import json
import time

from mcu_twin import config
from mcu_twin.boards import stm32f4
from mcu_twin.units.jn import Jn

CONFIG_FILE = "unit.json"


def main(hw=None, config_file=CONFIG_FILE, until=None):
    """The unit on ``hw`` (default ``pyb``); ``until()`` True ends the loop (a board never ends)."""
    if hw is None:
        import pyb as hw
    with open(config_file) as f:
        cfg = config.UnitConfig(json.load(f))
    gc.collect()            # the imports' compile garbage gone before the filter's large buffers are made
    board, ports = stm32f4.jn(hw)
    unit = Jn(ports, cfg, power_up_us=time.ticks_us())
    unit.start()
    stm32f4.run(board, unit, time.ticks_us, idle=getattr(hw, "wfi", None), until=until)
    return board, unit


if __name__ == "__main__":
    main()
