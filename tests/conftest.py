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


# The files whose tests run several processes paced to wall-clock time (``cpu_for_processes``) are
# one xdist group: under ``--dist loadgroup`` (.ci/run) they run one after another on one worker,
# never idle on each other's lock, while the other worker goes on with the CPU-bound rest.  Every
# other file is a group of its own: its tests on one worker, its module fixtures made once.
PROCESS_FILES = ("test_hil.py", "test_montecarlo.py", "test_twin.py")


@pytest.hookimpl(tryfirst=True)             # before xdist's own hook reads the marks
def pytest_collection_modifyitems(config, items):
    for item in items:
        f = os.path.basename(str(item.path))
        item.add_marker(pytest.mark.xdist_group("processes" if f in PROCESS_FILES else f))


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
