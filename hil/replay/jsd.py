"""Run the JSD firmware inside a real MicroPython on the identical port traffic (host side).

The CPython run (a ``JsdRig`` with ``record_hal=True``) records every port
interaction (hil/replay/hal_log.py).  ``replay`` writes that log, loads ``mcu_twin``
into the MicroPython WebAssembly interpreter (hil/replay/micropython.py), runs
hil/replay/mpy/jsd_main.py there -- the same ``Jsd`` class on ports that feed the
recorded inputs and answers and check every request against the recording --
and compares the CAN frames with the CPython run's: same ids in the same
order, values equal within float32 rounding.  The world does not react to
the MicroPython firmware itself; it does not need to, because any request
that differs from the CPython firmware's stops the replay with the place.
"""
import struct

import numpy as np

from hil.replay.micropython import MicroPython, MicroPythonError
from mcu_twin.link import can_frames as cf


class ReplayMismatch(RuntimeError):
    """The MicroPython firmware asked something else of the hardware, or sent other CAN frames."""


def _values(can_id, data):
    v = cf.unpack(can_id, data)
    return np.array(v, dtype=float) if v is not None else np.frombuffer(data, np.uint8).astype(float)


def replay(rig, events_path, heap_bytes=64 * 1024 * 1024, unit_kwargs=None):
    """Replay ``rig``'s recorded port traffic into MicroPython; returns a summary dict.

    ``unit_kwargs``: the parameters the CPython unit was built with (tools/twin_params.py)."""
    if rig.hal is None:
        raise ValueError("the rig was not built with record_hal=True")
    with open(events_path, "wb") as f:
        f.write(rig.hal.buf)
    unit_kw = dict(unit_kwargs or {}, imu_only=rig.unit.imu_only, boot_wait_us=rig.unit.boot_wait_us,
                   power_up_us=rig.power_up_us)
    with MicroPython(heap_bytes) as mp:
        mp.load_package("mcu_twin")
        mp.load_package("hil/replay/mpy")
        mp.put_file("/events.bin", rig.hal.buf)
        try:
            out = mp.exec("from hil.replay.mpy import jsd_main\nprint(*jsd_main.run('/events.bin', '/can.bin', %r))"
                          % unit_kw)
        except MicroPythonError as e:
            raise ReplayMismatch(str(e).strip().splitlines()[-1])
        frames = mp.read_file("/can.bin")
    events = int(out.split()[0])
    mine = [(struct.unpack_from("<H", frames, k)[0], frames[k + 2:k + 10]) for k in range(0, len(frames), 10)]
    ref = [(i, d) for _, i, d in rig.can.sent]
    if [i for i, _ in mine] != [i for i, _ in ref]:
        raise ReplayMismatch(f"CAN id sequence differs ({len(mine)} vs {len(ref)} frames)")
    worst, identical = 0.0, 0
    for (i, a), (_, b) in zip(mine, ref):
        if a == b:
            identical += 1
            continue
        va, vb = _values(i, a), _values(i, b)
        tol = np.maximum(np.abs(vb) * 2.0 ** -23, 1e-30)     # one float32 ulp
        if np.any(np.abs(va - vb) > tol):
            raise ReplayMismatch(f"CAN 0x{i:03X} differs beyond float32 rounding: {va} vs {vb}")
        worst = max(worst, float(np.abs(va - vb).max()))
    return {"events": events, "can_frames": len(mine), "identical_frames": identical,
            "max_abs_diff": worst, "log_bytes": len(rig.hal.buf)}
