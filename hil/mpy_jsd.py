"""Run the JSD firmware inside a real MicroPython on the identical port traffic (host side).

The CPython run (a ``JsdRig`` with ``record_hal=True``) records every port
interaction (hil/hal_log.py).  ``replay`` writes that log, loads ``mcu_twin``
into the MicroPython WebAssembly interpreter (hil/mpy_runtime.py), runs
hil/mpy_jsd_replay.py there -- the same ``Jsd`` class on ports that feed the
recorded inputs and answers and check every request against the recording --
and compares the CAN frames with the CPython run's: same ids in the same
order, values equal within float32 rounding.  The world does not react to
the MicroPython firmware itself; it does not need to, because any request
that differs from the CPython firmware's stops the replay with the place.
"""
import base64
import os
import struct

import numpy as np

from hil.mpy_runtime import MicroPython, MicroPythonError
from mcu_twin.link import can_frames as cf

HERE = os.path.dirname(os.path.abspath(__file__))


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
    unit_kw = dict(unit_kwargs or {}, imu_only=rig.unit.imu_only, boot_wait_us=rig.unit.boot_wait_us)
    with MicroPython(heap_bytes) as mp:
        mp.load_package("mcu_twin")
        mp._request({"binfiles": {"/events.bin": base64.b64encode(bytes(rig.hal.buf)).decode()}})
        script = (open(os.path.join(HERE, "mpy_replay_ports.py")).read() + "\n"
                  + open(os.path.join(HERE, "mpy_jsd_replay.py")).read())
        try:
            out = mp.exec("EVENTS = '/events.bin'\nOUT = '/can.bin'\nUNIT_KW = %r\n" % unit_kw + script)
        except MicroPythonError as e:
            raise ReplayMismatch(str(e).strip().splitlines()[-1])
        frames = base64.b64decode(mp._request({"read": "/can.bin"})["out"])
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


def replay_jn(srig, events_path, heap_bytes=64 * 1024 * 1024, unit_kwargs=None):
    """Replay a SystemRig's recorded JN port traffic into MicroPython; compare the VCP bytes."""
    if srig.jn_hal is None:
        raise ValueError("the system rig was not built with record_hal=True")
    buf = bytes(srig.jn_hal.buf)
    with open(events_path, "wb") as f:
        f.write(buf)
    with MicroPython(heap_bytes) as mp:
        mp.load_package("mcu_twin")
        mp._request({"binfiles": {"/jn_events.bin": base64.b64encode(buf).decode()}})
        script = (open(os.path.join(HERE, "mpy_replay_ports.py")).read() + "\n"
                  + open(os.path.join(HERE, "mpy_jn_replay.py")).read())
        try:
            out = mp.exec("EVENTS = '/jn_events.bin'\nOUT = '/vcp.bin'\nUNIT_KW = %r\n" % (unit_kwargs or {}) + script)
        except MicroPythonError as e:
            raise ReplayMismatch(str(e).strip().splitlines()[-1])
        vcp = base64.b64decode(mp._request({"read": "/vcp.bin"})["out"])
    ref = _writes(buf, 6)                  # what the CPython JN wrote to its VCP, from the log
    cmp = compare_serial(ref, vcp)
    return dict(cmp, events=int(out.split()[0]), vcp_bytes=len(vcp), ref_bytes=len(ref))


def compare_serial(ref, got):
    """Decode two JN output streams by their info messages and compare message by message:
    texts exactly, data values within float32 rounding at the field's scale -- 2^-23 of the
    field's largest magnitude in the recording (float64 fields: 1e-12).  At the scale, because a
    value passing through zero (a pitch of 6e-5 deg) carries the absolute 1e-10 deg by which libm's
    last-bit differences, amplified by the filter, separate the two runs: relative to itself that
    is 1e-6, relative to the attitude's range nothing."""
    from mcu_twin.link import serial_frames as sf

    def decode(stream):
        msgs, lay = [], [None]

        def on_text(f):
            msgs.append(("T", tuple(f)))
            if f and f[0] == b"002":
                lay[0] = sf.Layout.from_info(f)

        d = sf.Decoder(on_text=on_text, on_data=lambda b, x: msgs.append(("D", lay[0].unpack(b[:x]))))
        d.feed(stream)
        d.flush()
        return msgs, lay[0], d.bad

    a, lay, bad_a = decode(ref)
    b, _, bad_b = decode(got)
    if len(a) != len(b) or bad_a or bad_b:
        raise ReplayMismatch(f"{len(b)} messages from MicroPython, {len(a)} recorded")
    worst, identical = 0.0, 0
    f64 = [t == 10 for t in lay.types] if lay else []
    scale = [0.0] * len(f64)
    for ka, va in a:
        if ka == "D":
            for k, x in enumerate(va):
                if x == x and abs(x) > scale[k]:
                    scale[k] = abs(x)
    for (ka, va), (kb, vb) in zip(a, b):
        if ka != kb or (ka == "T" and va != vb):
            raise ReplayMismatch("text messages differ: %r vs %r" % (va, vb))
        if ka == "D":
            if va == vb:
                identical += 1
                continue
            for k, (x, y) in enumerate(zip(va, vb)):
                if x != x and y != y:                                    # NaN == NaN here
                    continue
                s_k = scale[k] + 1e-30
                if abs(x - y) > s_k * (1e-12 if f64[k] else 2.0 ** -23):
                    raise ReplayMismatch("%s differs beyond float32 rounding: %r vs %r" % (lay.names[k], x, y))
                worst = max(worst, abs(x - y) / s_k)
    return {"messages": len(a), "identical_messages": identical, "within_float32": True, "max_rel_diff": worst}


def _writes(buf, port):
    """Concatenated W records of ``port`` in a hal_log."""
    out, i, n = bytearray(), 0, len(buf)
    while i < n:
        tag = buf[i]
        i += 1
        if tag == 0x56:
            i += 8
        elif tag in (0x52, 0x57):
            k, m = struct.unpack_from("<BH", buf, i)
            if tag == 0x57 and k == port:
                out += buf[i + 3:i + 3 + m]
            i += 3 + m
        elif tag == 0x4B:
            i += 10
        elif tag in (0x54, 0x4D):
            pass
        elif tag in (0x44, 0x50):
            i += 1
        elif tag == 0x53:
            i += 2 + 2 * buf[i + 1]
        elif tag == 0x42:
            i += 5
        elif tag == 0x43:
            i += 2
        else:
            raise ValueError("corrupt hal log at byte %d" % (i - 1))
    return bytes(out)
