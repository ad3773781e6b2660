import pytest


@pytest.fixture(scope="session")
def micropython():
    from hil.mpy_runtime import MicroPython
    mp = MicroPython()
    mp.load_package()
    yield mp
    mp.close()
