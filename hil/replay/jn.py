"""Run the navigation-unit firmware inside a real MicroPython on the identical port traffic (host side).

The CPython run (a ``SystemRig`` with ``record_hal=True``) records the JN's port interactions
(``hil.replay.hal_log``); ``replay_jn`` replays them into the same ``Jn`` inside MicroPython
(``hil/replay/mpy/jn_main.py``) and compares its VCP output with the CPython run's, message by
message (``compare_serial``).
"""
import json
import math

from hil.replay.hal_log import writes
from hil.replay.jsd import ReplayMismatch
from hil.replay.micropython import run_replay
from mcu_twin.link import serial_frames as sf


def replay_jn(srig, events_path, heap_bytes=64 * 1024 * 1024, unit_kwargs=None, runtime="micropython", lock=False,
              probe=None):
    """Replay a SystemRig's recorded JN port traffic into MicroPython; compare the VCP bytes.

    ``runtime`` "m4-float32": the float32 QEMU board (``hil.replay.jsd.run_m4``); the outputs are
    then compared field by field and the differences reported, not refused (float32 arithmetic
    is not float32 rounding of double results), with the handlers' budgets (and ``probe``'s lines:
    ``hil.replay.jsd.run_m4``)."""
    if srig.jn_hal is None:
        raise ValueError("the system rig was not built with record_hal=True")
    buf = bytes(srig.jn_hal.buf)
    with open(events_path, "wb") as f:
        f.write(buf)
    kw = dict(unit_kwargs or {}, power_up_us=srig.power_up_us)
    if runtime == "m4-float32":
        from hil.replay.jsd import run_m4
        res = run_m4("jn", buf, "%r" % kw, json.dumps(srig.unit_config.values), lock=lock, probe=probe)
        ref = writes(buf, 6)
        cmp = compare_fields(ref, res["out"])
        return dict(cmp, events=res["records"], vcp_bytes=len(res["out"]), ref_bytes=len(ref),
                    budget={k: v for k, v in res.items() if k != "out"})
    out, vcp = run_replay({"/jn_events.bin": buf, "/unit.json": json.dumps(srig.unit_config.values).encode()},
                          "from hil.replay.mpy import jn_main\nprint(*jn_main.run('/jn_events.bin', '/vcp.bin', %r, "
                          "'/unit.json'))" % kw, "/vcp.bin", heap_bytes, ReplayMismatch)
    ref = writes(buf, 6)                  # what the CPython JN wrote to its VCP, from the log
    cmp = compare_serial(ref, vcp)
    return dict(cmp, events=int(out.split()[0]), vcp_bytes=len(vcp), ref_bytes=len(ref))


def decode_stream(stream):
    """(messages [("T", fields) | ("D", values)], the layout of its info message, bad bytes) of a JN output stream."""
    msgs, lay = [], [None]

    def on_text(f):
        msgs.append(("T", tuple(f)))
        if f and f[0] == b"002":
            lay[0] = sf.Layout.from_info(f)

    def on_data(b, x):
        content = bytes(b[:x])
        vals = lay[0].unpack(content)
        if lay[0].crc:             # the CRC field follows from the bytes before it: check it, not compare it
            head = b"##;%d;" % x
            crc = sf.crc16(head + content, 0, len(head) + x - 3)
            if crc != vals[-1]:
                raise ReplayMismatch("a data message fails its CRC-16")
            vals = vals[:-1]
        msgs.append(("D", vals))

    d = sf.Decoder(on_text=on_text, on_data=on_data)
    d.feed(stream)
    d.flush()
    return msgs, lay[0], d.bad


def compare_fields(ref, got):
    """Two JN output streams decoded and compared field by field, without a tolerance: the same
    messages (texts equal), and per data field the largest absolute difference -- latitude and
    longitude also in metres (``pos_diff_m``: the largest horizontal distance between the two
    positions of one message)."""
    a, lay, bad_a = decode_stream(ref)
    b, _, bad_b = decode_stream(got)
    if len(a) != len(b) or bad_a or bad_b:
        raise ReplayMismatch(f"{len(b)} messages from the board, {len(a)} recorded ({bad_b} bad bytes)")
    if not lay:
        raise ReplayMismatch("no info message in the JN's output")
    names = list(lay.names[:lay.n_values])
    diff = [0.0] * len(names)
    ilat, ilon = names.index("LAT[deg]"), names.index("LON[deg]")
    pos, identical, texts = 0.0, 0, 0
    for (ka, va), (kb, vb) in zip(a, b):
        if ka != kb or (ka == "T" and va != vb):
            raise ReplayMismatch("text messages differ: %r vs %r" % (va, vb))
        if ka == "T":
            texts += 1
            continue
        if va == vb:
            identical += 1
        for k, (x, y) in enumerate(zip(va, vb)):
            if x == x and y == y and abs(x - y) > diff[k]:
                diff[k] = abs(x - y)
        dn = (va[ilat] - vb[ilat]) * 111_320.0
        de = (va[ilon] - vb[ilon]) * 111_320.0 * math.cos(math.radians(va[ilat]))
        if dn == dn and de == de:
            pos = max(pos, math.hypot(dn, de))
    return {"messages": len(a), "text_messages": texts, "identical_messages": identical,
            "max_abs_diff": dict(zip(names, diff)), "pos_diff_m": pos}


def compare_serial(ref, got):
    """Decode two JN output streams by their info messages and compare message by message:
    texts exactly, data values within float32 rounding at the field's scale -- 2^-23 of the
    field's largest magnitude in the recording (float64 fields: 1e-12).  At the scale, because a
    value passing through zero (a pitch of 6e-5 deg) carries the absolute 1e-10 deg by which libm's
    last-bit differences, amplified by the filter, separate the two runs: relative to itself that
    is 1e-6, relative to the attitude's range nothing."""
    a, lay, bad_a = decode_stream(ref)
    b, _, bad_b = decode_stream(got)
    if len(a) != len(b) or bad_a or bad_b:
        raise ReplayMismatch(f"{len(b)} messages from MicroPython, {len(a)} recorded")
    worst, identical = 0.0, 0
    f64 = [t == 10 for t in lay.types[:lay.n_values]] if lay else []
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
