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


@pytest.fixture
def cpu_for_processes():
    """One test at a time of those that run several processes in wall-clock time (the HIL chain,
    the Dask campaigns): the two pytest workers would otherwise put a chain paced to real time
    beside two Dask workers on two cores.  The other worker goes on with the rest meanwhile."""
    import fcntl
    import tempfile
    with open(os.path.join(tempfile.gettempdir(), "tgins-tests-processes.lock"), "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
