import os

import pytest


@pytest.fixture(scope="session")
def micropython():
    from hil.replay.micropython import MicroPython
    mp = MicroPython()
    mp.load_package()
    yield mp
    mp.close()


# The suite runs the pure-Python modules whatever 'tgins compile' left in the cache; test_compiled.py
# builds its own copies and compares them with these.
os.environ.setdefault("TGINS_PURE_PYTHON", "1")
