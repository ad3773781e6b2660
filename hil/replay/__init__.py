"""The MicroPython replay harness: the port traffic of a CPython run recorded (``hal_log``),
replayed into the same firmware inside a real MicroPython (``micropython``: the interpreter;
``mpy/``: the modules that run inside it) and compared (``jsd``, ``jn``)."""
