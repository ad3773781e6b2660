"""A JSD CAN log (any python-can format) as a ``SensorRecord``, its damage told in one line: the
reader ``tgins allan`` and ``tgins calibrate export`` share."""
from estimator.sensor_record import from_can
from hil.rigs.can_replay import CanLogError, read_log


def sensor_record(path, min_samples, error=ValueError):
    """The record of ``path``; ``error`` (a ValueError subclass) for a log that cannot be read or
    holds fewer than ``min_samples`` inertial samples."""
    try:
        rec = from_can(read_log(path))
    except CanLogError as e:
        raise error(str(e))
    n = len(rec.imu["t"])
    if n < min_samples:
        raise error(f"{path}: {n} inertial samples in the CAN log (not a JSD CAN log?)")
    return rec


def is_can_csv(path):
    """A CSV is python-can's log format (its header names ``arbitration_id``), not a table."""
    with open(path, newline="") as f:
        return "arbitration_id" in f.readline()
