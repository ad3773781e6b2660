"""Both units on a chip's terms (issue 17, first part): the float32 Cortex-M4F MicroPython in QEMU
(``--mcu-runtime m4-float32``) runs the unchanged firmware on its recorded port traffic, from a
ROMFS image of mpy-cross output, in a 128 KiB heap; the outputs are compared with the CPython
run's and the handlers' instruction counts and allocations measured (``hil.replay.qemu``)."""
import os
import shutil

import pytest

from hil.replay import jn as rjn, jsd as rjsd, qemu
from hil.rigs.jsd import JsdRig
from hil.rigs.system import CHUNK_S, SystemRig
from hil.world import scenarios
from tools import cli


def test_the_board_computes_in_float32():
    out = qemu.run("import sys, gc\nprint(1.0 + 1e-8 == 1.0, repr(1 / 3), sys.implementation._machine)\n"
                   "gc.collect()\nprint(gc.mem_alloc() + gc.mem_free())\n")
    assert out[0].split()[:2] == ["True", "0.33333334"] and "Cortex-M4F" in out[0], out
    assert 120_000 < int(out[1]) <= 131_072                     # the 128 KiB heap of the budget


def test_the_jsd_runs_on_the_float32_board_without_allocating(tmp_path):
    """Its steady state (from 1 s after the tick started: GPS fixes, magnetometer samples,
    temperature readings and status included) runs with the heap locked: a handler that
    allocated anything would stop the replay (``ReplayMismatch``)."""
    rig = JsdRig(scenarios.get("drive"), 1, record_hal=True, keep_can=False)
    rig.world.run(3.0, CHUNK_S)
    rig.close()
    r = rjsd.replay(rig, str(tmp_path / "jsd.bin"), runtime="m4-float32", lock=True)   # CAN ids checked there
    assert r["can_frames"] == len(rig.can.sent) > 800 and r["identical_frames"] > 0
    assert r["max_abs_diff"] < 1e-3, r                          # float32 arithmetic, not a different program
    h = r["budget"]["handlers"]
    assert set(h) == {"V", "T", "R", "D"} and all(x["steady"]["calls"] > 500 for x in h.values())
    assert r["budget"]["locked_calls"] == sum(x["steady"]["calls"] for x in h.values())
    assert h["V"]["mean_kinsn"] > 1.0 and h["V"]["max_kinsn"] >= h["V"]["mean_kinsn"]
    assert h["D"]["steady"]["max_kinsn"] < 30                   # no collection, no 1 ms clock glitch
    # the 1 ms tick's budget (issue 17): an instruction count, the same on every run under -icount
    assert h["V"]["steady"]["max_kinsn"] <= 100, h["V"]
    # ... and every handler's: the GPS callback only frames its sentences (a fix's parse in it was
    # ~414 k), the parse runs in slices in the ticks (``nmea.NmeaParser.work``)
    assert all(x["steady"]["max_kinsn"] <= 100 for x in h.values()), h
    hp = r["budget"]["heap"]
    assert 0 < hp["after_setup_bytes"] < hp["heap_bytes"] <= 131_072


def test_an_allocation_in_the_locked_steady_state_is_named(tmp_path, monkeypatch):
    """The check can fail: a handler that makes a float object in the steady state stops the
    locked replay, naming the handler."""
    rig = JsdRig(scenarios.get("drive"), 1, record_hal=True, keep_can=False)
    rig.world.run(2.2, CHUNK_S)
    rig.close()
    src = os.path.join(os.path.dirname(rjsd.__file__), "..", "..", "mcu_twin", "drivers", "dsp3100.py")
    text = open(src).read()
    hot = "                self.count = c\n"
    assert hot in text
    bad = tmp_path / "dsp3100.py"
    bad.write_text(text.replace(hot, "                self.count = c\n                self.rate = c * 0.5\n"))
    real = qemu._sources

    def sources():
        return [(rel, str(bad) if rel == "mcu_twin/drivers/dsp3100.py" else p) for rel, p in real()]
    monkeypatch.setattr(qemu, "_sources", sources)
    with pytest.raises(rjsd.ReplayMismatch, match="allocated in its steady state.*UART rx interrupt"):
        rjsd.replay(rig, str(tmp_path / "jsd.bin"), runtime="m4-float32", lock=True)


def test_the_jsd_kernels_run_bit_identical_to_the_bytecode_and_make_no_object():
    """``scale_thumb`` (words to units, the temperature reading and the correction's state from it,
    copies, the JN's sample to SI), ``can_frames.take_*`` (the JN's CAN callback), ``zupt_thumb.smooth``
    (its standstill detector), ``fir_thumb.take_output``, ``nmea_thumb`` (a field's number, degrees from minutes) and
    ``twofloat_thumb.f64_bits`` (the lossless frames' double) on random inputs on the board: the
    bytecode's bits, with the heap locked."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_jsd_kernels_check.py")).read())
    assert out == ["same 200 acc3=200 angle=200 can_take=200 copy_add=200 copy_pairs=200 dec=200 f64_bits=200 "
                   "mul_sub3=200 reading=200 scale3=200 take_output=200 zupt=200"], out


def test_the_nmea_receivers_kernels_take_what_its_bytecode_takes():
    """``nmea_thumb.digits`` and ``split`` on random fields and bodies, and ``body`` inside the whole
    receiver on a stream of real-shaped sentences with damage (state-machine bytes and a UBX start
    inside sentences, truncations, an over-long sentence, UBX ACKs between them) in random bursts:
    the same results as the bytecode's, every counter and the fix's bits, with the heap locked."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_nmea_kernels_check.py")).read())
    assert len(out) == 1 and out[0].startswith("same 300 digits=300 split=300 stream 1 good "), out
    good, malformed = int(out[0].split()[7]), int(out[0].split()[9])
    assert good > 100 and malformed > 5 and out[0].endswith("acked 1536"), out     # both paths exercised


def test_the_serial_frames_sums_run_on_the_board_as_its_bytecode_sums():
    """``frames_thumb`` (a data message's CRC-16 and checksum) on random buffers and spans on the
    board: the bytecode's sums, with the heap locked; CRC-16/CCITT-FALSE's check value 0x29b1."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_frames_kernels_check.py")).read())
    assert out == ["thumb True same 300 crc16=300 checksum=300 check 0x29b1"], out
    from mcu_twin.link import serial_frames
    assert serial_frames._thumb is None                          # CPython: the bytecode


def test_the_output_s_sigmas_and_message_run_on_the_board_as_its_bytecode_without_a_heap():
    """``output_thumb.sigmas`` against ``NavOutput.fill``'s bytecode on 200 random covariance
    diagonals (negative, zero, -0 and NaN entries among them) bit for bit, and the data message from
    the value storage (``DataEncoder.encode_into``) against ``encode`` of the same values, both
    layouts, byte for byte -- both with the heap locked."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_output_kernels_check.py")).read())
    assert out[-2] == "sigmas True 200 200 messages 100 100", out[-2:]
    from mcu_twin.nav import output
    assert output._sigmas is None and output._euler is None     # CPython: the bytecode
    # the Euler angles (``output_thumb.euler``, heap locked): near libm's on the board ...
    words, n, _, same, _, _, worst = out[-1].split()
    assert words == "angles" and int(n) == 9027 and int(same) > 0.5 * int(n) and int(worst) <= 8, out[-1]
    # ... and both measured against the angles in double from the same float32 entries: the kernel
    # within 2.5 float32 steps of the degrees (measured 2.40 / 2.30 / 2.16; libm's 2.02 / 4.29 / 1.97)
    err = _angle_errors([bytes.fromhex(line[2:]) for line in out if line.startswith("e ")])
    assert len(err["kernel"]) == 3009 and max(map(max, zip(*err["kernel"]))) <= 2.5, \
        [max(e) for e in zip(*err["kernel"])]
    assert max(map(max, zip(*err["libm"]))) > 1.0               # the measure can see an ulp


def _angle_errors(records):
    """Per record (five float32 entries c21, c22, c20, c10, c00, the kernel's roll, pitch, yaw [deg],
    the bytecode's): each angle's distance from the double-precision angle, in float32 steps there."""
    import math
    import struct
    import numpy as np
    deg = float(np.float32(math.pi / 180.0))
    out = {"kernel": [], "libm": []}
    for rec in records:
        w = struct.unpack("<11f", rec)
        c21, c22, c20, c10, c00 = w[:5]
        truth = (math.atan2(c21, c22) / deg, -math.asin(max(-1.0, min(1.0, c20))) / deg,
                 (math.atan2(c10, c00) / deg) % 360.0)
        for name, vals in (("kernel", w[5:8]), ("libm", w[8:11])):
            e = []
            for v, t in zip(vals, truth):
                if t > 359.999 and v < 0.001:             # the wrap: 360 - tiny is 0 in float32's steps
                    t -= 360.0
                e.append(abs(v - t) / float(np.spacing(np.float32(max(abs(t), 1e-30)))))
            out[name].append(e)
    return out


def test_the_strapdown_kernel_runs_on_the_board_as_its_bytecode():
    """``mechanisation_thumb.step`` against ``Mechanisation.advance`` on the board: 600 random steps
    of a turning car with corrections between them and four rotations beyond the series (the
    bytecode's steps) -- every word of the state and its history bit for bit -- and a twentieth of
    the heap the bytecode's step takes (the Earth's terms every 10 steps, the interval, the height);
    the covariance interval's sums (``covariance_thumb.accumulate``) as ``Ekf.predict``'s bytecode;
    the output's values copied from the kernel's storage (``NavOutput.fill``) as from its results."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_strapdown_kernel_check.py")).read())
    assert len(out) == 5 and out[0] == "sums same", out
    assert out[1].startswith("thumb True steps 600 fast 4 differ None bytes/step "), out
    kernel, bytecode = int(out[1].split()[-3]), int(out[1].split()[-1])
    assert bytecode > 4000 and kernel < bytecode / 15, out
    # the output's extrapolation on the FPU: the bytecode's numbers, ~2.4 KB -> < 0.5 KB of float objects
    assert out[2].startswith("extrapolations 40 of 40 the same; bytes each ") and int(out[2].split()[-1]) < 500, out
    # and a correction (the filter's injection): ~2.5 KB -> < 0.4 KB
    assert out[3].startswith("corrections 30 of 30 the same; bytes each ") and int(out[3].split()[-1]) < 400, out
    # the output's values from the kernel's storage, the angles by its kernel: ~650 -> < 100 B a fill
    assert out[4].startswith("fills 40 of 40 the same; bytes each ") and int(out[4].split()[-1]) < 100, out
    from mcu_twin.nav import mechanisation
    assert mechanisation._thumb is None                          # CPython: the bytecode


def test_the_jn_runs_on_the_float32_board(tmp_path):
    kw = {"layout": "extended", "init_s": 4.0}
    srig = SystemRig(scenarios.get("drive"), 1, jn_kwargs=kw, record_hal=True)
    srig.run(8.0)
    # the interrupt handlers -- the CAN receive callback (its values' bytes into float32 storage, the
    # rest queued for the main loop: jsd_data) and the timer -- run with the heap locked in the steady
    # state (from 1 s of the filter on): a handler that allocated would stop the replay
    r = rjn.replay_jn(srig, str(tmp_path / "jn.bin"), unit_kwargs=kw, runtime="m4-float32", lock="KT")
    hb = r["budget"]["handlers"]
    assert hb["T"]["steady"]["calls"] >= 200 and hb["K"]["steady"]["calls"] >= 5 * hb["T"]["steady"]["calls"], hb
    assert r["budget"]["locked_calls"] == hb["T"]["steady"]["calls"] + hb["K"]["steady"]["calls"]
    assert hb["K"]["alloc_bytes_per_call"] == 0 and hb["K"]["allocating_calls"] == 0, hb["K"]
    assert r["messages"] > 300 and r["text_messages"] >= 3              # info + status texts identical
    assert r["pos_diff_m"] < 0.2 and r["max_abs_diff"]["YAW[deg]"] < 0.01, r     # cm level (4.3 m before the two-floats)
    h = r["budget"]["handlers"]
    assert {"V", "T", "K"} <= set(h) and h["V"]["max_kinsn"] > h["V"]["mean_kinsn"] > 0
    # every pass stays in the 10 ms cycle's 1 M instructions, the garbage collections included: the
    # covariance step and each aiding source in cycles of their own, the strapdown, the output's
    # extrapolation and the corrections on the FPU, the collections in the cycles that have the time
    # (``ekf.SLOT_IDLE_*``: twice an interval, ~0.4 M each with the firmware frozen) -- ~0.8 M worst
    assert h["V"]["mean_kinsn"] < h["V"]["max_kinsn_no_gc"] <= h["V"]["max_kinsn"] <= 1000, h["V"]
    assert h["V"]["collected"] >= 50, h["V"]            # 4 s of the filter: ~80 scheduled collections
    import io
    from tools.simulate import print_budget
    out = io.StringIO()
    print_budget(r["budget"], out)
    load = [ln for ln in out.getvalue().splitlines() if ln.strip().startswith("load:")]
    want = sum(x["calls"] * x["mean_kinsn"] for x in h.values()) / h["T"]["calls"]
    assert len(load) == 1 and "over the run" in load[0] and abs(float(load[0].split()[1]) - want) < 0.06, load


def test_the_jn_collects_its_garbage_in_the_cycles_that_have_the_time(monkeypatch):
    """The collections' schedule (CPython's ``collect_garbage`` does nothing; counted here): every 5
    alignment samples, then only in the two idle cycles of each covariance interval."""
    from mcu_twin.nav import ekf
    from mcu_twin.units import jn as jn_mod
    calls = []
    kw = {"init_s": 4.0}
    srig = SystemRig(scenarios.get("drive"), 1, jn_kwargs=kw)
    unit = srig.jn
    monkeypatch.setattr(jn_mod, "collect_garbage",
                        lambda: calls.append((unit.state, getattr(unit.filter, "acc_n", None))))
    srig.run(8.0)
    init = [c for c in calls if c[0] == jn_mod.ST_INIT]
    run = [c for c in calls if c[0] == jn_mod.ST_RUN]
    assert 70 <= len(init) <= 81, len(init)                     # 4 s of alignment, every 5th sample
    assert 60 <= len(run) <= 82, len(run)                       # ~4 s of the filter, twice in 0.1 s
    assert {c[1] for c in run} == {ekf.SLOT_IDLE_A, ekf.SLOT_IDLE_B}
    busy = {ekf.SLOT_GPS, ekf.SLOT_GPS_VEL, ekf.SLOT_MAG, ekf.SLOT_CAR, 0}
    assert not busy & {ekf.SLOT_IDLE_A, ekf.SLOT_IDLE_B} and len(busy) == 5


def test_the_frozen_firmware_is_rebuilt_when_its_sources_or_flags_change(tmp_path, monkeypatch):
    src = tmp_path / "m.py"
    src.write_text("x = 1\n")
    monkeypatch.setattr(qemu, "_sources", lambda: [("mcu_twin/m.py", str(src)), ("hil/h.py", str(src))])
    b = qemu.Board("m", "B", "build-x", 0, ("A=1",), frozen=("mcu_twin",))
    s0 = qemu._build_stamp(b)
    src.write_text("x = 2\n")
    s1 = qemu._build_stamp(b)
    flags, frozen = s1.split()
    assert s0.split()[0] == flags and s0.split()[1] != frozen            # the sources moved
    assert qemu._build_stamp(qemu.Board("m", "B", "build-x", 0, ("A=2",), frozen=("mcu_twin",))).split()[0] != flags
    assert qemu._build_stamp(qemu.Board("m", "B", "build-x", 0, ("A=1",))).split()[1] != frozen   # none frozen


def test_without_qemu_the_runtime_is_told_in_one_line(tmp_path, capsys, monkeypatch):
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    assert cli.main(["simulate", "--duration", "1", "--mcu-runtime", "m4-float32", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "apt-get install qemu-system-arm" in err[0], err


def test_the_temperature_model_is_expanded_on_the_host():
    """On the float32 board the re-expansion's cancellation loses ~1e-5 V (13 ug on y over a
    warm-up); the firmware takes the expansion made in double (``tempcomp.THESIS_D``, the parameters
    files), which the board evaluates to float32 rounding."""
    from mcu_twin.dsp import tempcomp
    assert tempcomp.THESIS_D == tuple(tempcomp.reexpand(p, tempcomp.TAU_REF_DEFAULT) for p in tempcomp.THESIS_POLY)
    out = qemu.run("from mcu_twin.dsp import tempcomp as tc\n"
                   "print(repr(tc.delta_a(tc.reexpand(tc.THESIS_POLY[1], 0.313), -0.015)))\n"
                   "print(repr(tc.delta_a(tc.THESIS_D[1], -0.015)))\n")
    exact = tempcomp.delta_a(tempcomp.THESIS_D[1], -0.015)
    on_chip, from_host = float(out[0]), float(out[1])
    assert abs(on_chip - exact) > 1e-6 and abs(from_host - exact) < 2e-8, (on_chip, from_host, exact)


# ---------------------------------------------------------------- two-floats (mcu_twin.twofloat)
def test_two_floats_carry_what_float32_cannot():
    """A latitude [deg] stepped 100 times a second by a car's ~1e-7 deg, in float32 arithmetic
    (numpy's, as the board's): as a two-float it stays within 1e-10 deg (11 um) of the exact sum
    over an hour; a plain float32 does not move (each step is below half its spacing)."""
    import numpy as np
    from fractions import Fraction
    from mcu_twin import twofloat
    f = np.float32
    rng = np.random.default_rng(1)
    steps = (rng.uniform(0.5, 1.5, 360_000) * 1e-7).astype(np.float32)
    p, plain = [f(50.087), f(0.0)], f(50.087)
    for d in steps:
        twofloat.add(p, d)
        plain = f(plain + d)
    exact = Fraction(float(f(50.087))) + sum(Fraction(float(d)) for d in steps)
    assert abs(Fraction(float(p[0])) + Fraction(float(p[1])) - exact) < Fraction(1, 10 ** 10)
    assert abs(Fraction(float(plain)) - exact) > Fraction(3, 100)        # 0.036 deg: 4 km lost


def test_float64_bytes_from_and_to_two_floats_exactly():
    """The board's integer path (``pack_f64_words``/``unpack_f64_words``, fed float32 values here):
    a double splits into float32 hi + lo that sum to it exactly, and hi + lo packs to its exact double."""
    import struct
    import numpy as np
    from fractions import Fraction
    from mcu_twin import twofloat
    rng = np.random.default_rng(0)
    for _ in range(5000):
        v = float(rng.uniform(-180, 180)) * 10.0 ** int(rng.integers(-3, 3))
        hi, lo = twofloat.unpack_f64_words(struct.pack("<d", v), 0)
        assert float(np.float32(hi)) == hi and hi + lo == v
        lo32, buf = float(np.float32(lo)), bytearray(8)
        twofloat.pack_f64_words(buf, 0, hi, lo32)
        assert Fraction(struct.unpack("<d", buf)[0]) == Fraction(hi) + Fraction(lo32)


def test_float64_bytes_from_the_float32_pair_s_bytes_by_integers():
    """``twofloat.pack_f64_bits`` (the board's lossless frames: no float read) gives the bits of
    ``pack_f64_words`` for float32 pairs of every sign and size, zeros included."""
    import random
    import struct
    import numpy as np
    from mcu_twin import twofloat
    rnd = random.Random(3)
    for n in range(5000):
        hi = np.float32(rnd.choice([1, -1]) * rnd.uniform(0.001, 200) * 10 ** rnd.randint(-3, 3))
        lo = np.float32(rnd.uniform(-0.5, 0.5) * float(np.spacing(abs(hi))))
        if n % 50 == 0:
            lo = np.float32(0.0)
        if n % 97 == 0:
            hi = np.float32(0.0)
        a, b = bytearray(8), bytearray(8)
        if hi != 0:
            twofloat.pack_f64_words(a, 0, float(hi), float(lo))
        else:
            struct.pack_into("<d", a, 0, float(lo))
        twofloat.pack_f64_bits(b, 0, struct.pack("<ff", hi, lo))
        assert a == b, (hi, lo)


def test_the_board_parses_a_fix_to_a_millimetre():
    """NMEA ddmm.mmmmm on the float32 board: hi + lo within 1e-9 deg (0.1 mm) of the exact angle,
    where the float32 angle alone is off by up to 2e-6 deg (0.2 m); and through the CAN frame 0x152
    (the board's path: ``nmea_thumb`` and ``twofloat.pack_f64_bits``, no float object made)."""
    from fractions import Fraction
    code = ("from mcu_twin.drivers.nmea_fields import NmeaFields\nfrom mcu_twin.link import can_frames as cf\n"
            "from mcu_twin import twofloat\nfrom mcu_twin.compat import byte_view, float_array\n"
            "f = NmeaFields()\nb = b'GPGGA,101500.00,5005.21989,N,01425.25937,E'\n"
            "f.buf[:len(b)] = b\nf.n = len(b)\nf.split()\nv = float_array(4)\nf.position_into(2, v, 0, 2, 1, 3)\n"
            "buf = bytearray(8)\ntwofloat.pack_f64_bits(buf, 0, byte_view(v, 0, 8))\n"
            "print(repr(v[0]), repr(v[1]), repr(v[2]), repr(v[3]), buf.hex(), cf.unpack(cf.ID_LAT_F64, buf))\n")
    import numpy as np
    out = qemu.run(code)[0].split()
    la, la_lo, lo, lo_lo = (Fraction(float(np.float32(x))) for x in out[:4])   # the board's float32 values
    exact_la = 50 + Fraction(521989, 100000 * 60)
    exact_lo = 14 + Fraction(2525937, 100000 * 60)
    assert abs(la + la_lo - exact_la) < Fraction(1, 10 ** 9) and abs(lo + lo_lo - exact_lo) < Fraction(1, 10 ** 9)
    assert abs(la - exact_la) > Fraction(1, 10 ** 7)              # what float32 alone would send
    import struct
    assert abs(Fraction(struct.unpack("<d", bytes.fromhex(out[4]))[0]) - exact_la) < Fraction(1, 10 ** 9)


FPU_KERNELS = """
from array import array
import random, struct
from mcu_twin.dsp import fir, sem
print(fir._push_phase is not None, sem._apply9 is not None)
def fir_run():
    d = fir.Decimator(fir.design("thesis"), 10, 6)
    x = array("f", [0.0] * 6)
    outs = []
    for i in range(300):
        for c in range(6):
            x[c] = random.uniform(-3, 3)
        if d.push(x):
            outs.append(struct.pack("6f", *d.out))
    return outs
random.seed(7); a = fir_run()
kernel, fir._push_phase = fir._push_phase, None
random.seed(7); b = fir_run()
fir._push_phase = kernel
pp = sem.prepare(sem.THESIS_GYRO)
same = 0
for k in range(200):
    y = array("f", [random.uniform(-300, 300) for _ in range(3)])
    u1 = array("f", [0.0] * 6); u2 = array("f", [0.0] * 6)
    sem.apply(sem.THESIS_GYRO, y, u1, 3); sem.apply_prepared(pp, y, u2, 3)
    same += struct.pack("6f", *u1) == struct.pack("6f", *u2)
print(len(a), a == b, same)
"""


def test_the_fpu_kernels_run_on_the_board_bit_identical_to_its_bytecode():
    """The FIR's and the SEM's inline-assembler kernels (``fir_thumb``, ``sem_thumb``) are what the
    float32 board runs, and give the bytes its bytecode gives; elsewhere the bytecode runs."""
    out = qemu.run(FPU_KERNELS)
    assert out[0] == "True True", out
    assert out[1] == "30 True 200", out
    from mcu_twin.dsp import fir, sem
    assert fir._push_phase is None and sem._apply9 is None      # CPython


def test_the_error_dynamics_run_on_the_board_as_their_bytecode_without_a_heap():
    """``covariance_thumb.means`` (the interval's mean C_nb and f_n, 1 / T, the sums cleared) and
    ``covariance_thumb.dynamics`` (F from ``covariance.DYNAMICS``) against the bytecode side by side
    on 30 random intervals, zeros of either sign among the inputs: every word; no float object."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_dynamics_check.py")).read())
    d = out[-1].split()
    assert d[:3] == ["dynamics", "True", "True"] and d[4:6] == ["0", "0"], out
    assert int(d[7]) > 100 and int(d[8]) > 200, out             # the bytecode made float objects


def test_the_slow_states_injection_and_decay_are_their_bytecodes_sums_without_a_float_object():
    """``scale_thumb.combine`` (``Ekf._inject``: x[IE:] into ``Ekf.est``, the GPS, magnetometer,
    mounting, latency, thermal slope and misalignment estimates) against the bytecode on 40 random
    updates, zeros of either sign among the estimates: every word; no float object (the bytecode's
    sums ~576 B); the latency read from its place.  its products (``StepNoise.decay``)
    and the output's interval (``output_thumb.interval``) likewise; the car's constraint's rows
    staged on the FPU (``measurements.NhcRows``) as the bytecode's."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_ekf_check.py")).read())
    d = out[-5].split()
    assert d[:3] == ["inject", "True", "True"] and d[4] == "0" and d[8] == "True", out
    assert int(d[6]) > 300, out                                 # the bytecode made float objects
    # the Gauss-Markov states' decay (``StepNoise.decay``) likewise, on 40 random steps
    d = out[-4].split()
    assert d[:3] == ["decay", "True", "True"] and d[4] == "0" and int(d[6]) > 50, out
    # the output's extrapolation interval (``output_thumb.interval``): the bytecode's word on 200
    # random times and ages (the tick counter's wrap among them), no float object
    assert out[-3].split() == ["interval", "True", "200", "bytes", "0"], out
    # the car's constraint (``Ekf.update_nhc``) with its rows staged by ``measurements.NhcRows``
    # (``angles_thumb`` MODE_DCM, ``measurements_thumb.nhc_row``): every word of P, the slow states
    # and the state as the bytecode's rows give them, on 20 random states; only the correction's
    # read-backs left of the bytecode's ~4.5 KB a call
    d = out[-2].split()
    assert d[:3] == ["nhc", "True", "20"] and int(d[4]) <= 64 and int(d[6]) > 3000, out
    # the misalignment's turn and compensation (``covariance_thumb.turn``): 40 random intervals
    # (zero estimates of either sign among them), every word and the pending flag, no float object
    assert out[-1].split() == ["turn", "True", "40", "bytes", "0"], out


def _mag_errors(lines):
    """Per record of tests/m4_mag_check.py (the float32 inputs; the kernel's and the bytecode's
    heading [deg], z [rad], r [rad^2], H): each one's distance from the double-precision value of
    the same formulas -- heading and z absolute, r and H relative."""
    import math
    import struct
    import numpy as np
    out = {"kernel": [], "bytecode": []}
    for ln in lines:
        if not ln.startswith("m "):
            continue
        _, a, kern, byte, one = ln.split()
        assert one == "True", ln                                  # H's 1 on the magnetometer's state
        w, x, y, z, m0, m1, m2, g0, g1, g2, decl, ts, tn, sig2, emag, age = struct.unpack("<16f", bytes.fromhex(a))
        c = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        r, p = math.atan2(c[2, 1], c[2, 2]), -math.asin(max(-1.0, min(1.0, c[2, 0])))
        sr, cr, sp, cp = math.sin(r), math.cos(r), math.sin(p), math.cos(p)
        n, e = m0 * cp + (m1 * sr + m2 * cr) * sp, m1 * cr - m2 * sr
        deg = math.pi / 180.0
        rate = (g1 * sr + g2 * cr) / cp * deg
        z0 = math.atan2(-e, n) + decl + rate * (tn - ts) - math.atan2(c[1, 0], c[0, 0])
        k = 1.0 / (n * n + e * e)
        h = np.cross(c @ [e * cp * k, (e * sr * sp - n * cr) * k, (e * cr * sp + n * sr) * k], c @ [m0, m1, m2])
        truth = ((math.atan2(-e, n) + decl) / deg % 360.0, math.atan2(math.sin(z0), math.cos(z0)) - emag,
                 sig2 + (rate * age) ** 2)
        for name, hx in (("kernel", kern), ("bytecode", byte)):
            v = struct.unpack("<6f", bytes.fromhex(hx))
            dh = abs(v[0] - truth[0])
            out[name].append((min(dh, 360.0 - dh), abs(v[1] - truth[1]), abs(v[2] - truth[2]) / truth[2],
                              float(np.linalg.norm(np.array(v[3:]) - h) / np.linalg.norm(h))))
    return {k: np.array(v) for k, v in out.items()}


def test_the_magnetometers_heading_and_its_update_row_on_the_fpu_are_as_near_the_truth_as_libm():
    """``angles_thumb.angles`` MODE_HEADING and MODE_ROW (``aiding.mag`` on a board: the output's
    magnetic heading; the update's z, r and H into the covariance's staged row) on 400 random
    attitudes (every tenth steeply tilted), fields of any magnitude and yaw rates, the heap locked
    (it makes no object): each within what the board's bytecode (libm's float32) misses the
    double-precision values by -- measured 2.2e-5 deg, 6.0e-7 rad, 5.8e-8 and 3.7e-7 relative
    (bytecode 2.1e-5, 5.2e-7, 1.7e-7, 3.7e-7)."""
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_mag_check.py")).read())
    assert out[-1] == "mag done" and len(out) == 401, out[-3:]
    e = _mag_errors(out)
    kern, byte = e["kernel"].max(axis=0), e["bytecode"].max(axis=0)
    assert kern[0] < 5e-5 and kern[1] < 1.5e-6 and kern[2] < 3e-7 and kern[3] < 1e-6, (kern, byte)
    assert (kern <= 2.0 * byte + 1e-9).all(), (kern, byte)       # no worse than libm's by more than 2x


def test_the_earths_terms_on_the_fpu_are_as_near_the_truth_as_libm():
    """``earth_thumb.terms`` (the strapdown's Earth terms, the covariance step's rates, the
    correction's radii on a board: R_M, R_N, cos(lat), g, 2 w_ie + w_en, w_ie + w_en) on 300 random
    latitudes, heights and velocities and nine edges (+-0, pi/4's two sides, 89.99 deg), the heap
    locked: against the double-precision values of the same float32 inputs, in float32 steps (of
    the vector's norm for the rates) -- to 80 deg within 3 steps and 1 of the board's bytecode
    (libm's float32; measured 2.7 at most, the bytecode 2.7), beyond within what 1 / cos(lat)
    leaves both (the D rates ~17 / ~14 steps at 89.99 deg, the bytecode ~9 / ~14)."""
    import struct
    import numpy as np
    from mcu_twin.nav import earth
    out = qemu.run(open(os.path.join(os.path.dirname(__file__), "m4_earth_check.py")).read())
    assert out[-1] == "earth done" and len(out) == 310, out[-3:]
    err = {"kernel": [], "bytecode": []}
    lats = []
    for ln in out[:-1]:
        _, a, kern, byte = ln.split()
        lat, h, vn, ve = struct.unpack("<4f", bytes.fromhex(a))
        rm, rn, cl, wie, wen, g = earth.step_terms(lat, h, vn, ve)
        t = np.array((rm, rn, cl, g) + tuple(2 * wie[i] + wen[i] for i in range(3)) + tuple(wie[i] + wen[i] for i in range(3)))
        scale = np.abs(t)
        scale[4:7], scale[7:10] = np.linalg.norm(t[4:7]), np.linalg.norm(t[7:10])
        step = np.array([float(np.spacing(np.float32(x))) for x in scale])
        for name, hx in (("kernel", kern), ("bytecode", byte)):
            err[name].append(np.abs(np.array(struct.unpack("<10f", bytes.fromhex(hx))) - t) / step)
        lats.append(abs(lat))
    kern, byte, low = np.array(err["kernel"]), np.array(err["bytecode"]), np.array(lats) < 1.4
    assert (kern[low].max(axis=0) <= 3.0).all() and (kern[low].max(axis=0) <= byte[low].max(axis=0) + 1.0).all(), \
        (kern[low].max(axis=0), byte[low].max(axis=0))
    assert (kern.max(axis=0) <= 20.0).all(), kern.max(axis=0)


def test_the_covariance_kernels_run_on_the_board_bit_identical_to_its_bytecode():
    """``covariance_thumb`` (the scaling, Phi = I + A + A^2/2, Phi P, M Phi^T; P H^T, the gain and the
    state, the Joseph update) on
    random covariances and transitions of the EKF's pattern: the same bytes as the bytecode on the
    board, without allocating, in a fraction of its instructions."""
    code = open(os.path.join(os.path.dirname(__file__), "m4_covariance_check.py")).read()
    out = qemu.run(code)
    assert out[0] == "thumb True" and out[1].startswith("identical True"), out
    th, bc = out[2].split(), out[3].split()
    assert th[0] == "thumb" and bc[0] == "bytecode"
    assert th[5] == "0"                                          # propagate allocates nothing
    assert int(th[3]) * 20 < int(bc[3])                          # > 20x fewer instructions (measured ~88x)
    assert int(th[8]) * 4 < int(bc[8])                           # the scalar update (measured 7.3x)
    assert th[10] == "0"                                         # nor does the scalar update (its innovation a kernel)
    assert out[4:6] == ["row 8 True True", "row 9 True True"], out     # the longest row; a longer one: bytecode
    g = out[6].split()                                           # the gate's verdicts across its edge, the same
    assert g[:2] == ["gate", "True"] and 0 < int(g[2]) < 41, out
    # the process noise's step (process_noise.StepNoise, its sums by covariance_thumb.add_scaled): the
    # bytecode's words over 70 steps, and no float object a steady step (the bytecode's loop ~960 B)
    n = out[7].split()
    assert n[:3] == ["noise", "True", "True"] and n[4] == "0" and int(n[6]) > 500, out
    from mcu_twin.nav import covariance
    assert covariance._thumb is None                             # CPython: the bytecode
