"""The firmware on a real STM32F4 MicroPython board (issue 17): the ``mcu_twin.hal`` ports bound to
``pyb`` (``stm32f4``), the pins and peripherals of SPEC.md (``pins``), and each unit's ``main.py``
(``jsd_main``, ``jn_main``; ``tgins board deploy`` copies them)."""
