"""mcu_twin stays MicroPython-compatible: imports, mpy-cross, a real interpreter."""
import ast
import os
import subprocess

import pytest

ROOT = os.path.join(os.path.dirname(__file__), "..", "mcu_twin")
ALLOWED = {"array", "struct", "math", "micropython", "gc", "sys", "time", "json", "mcu_twin"}
# a board's hardware modules and memory by address (uctypes: boards/memory.py): only in mcu_twin/boards
BOARD_ONLY = {"pyb", "machine", "uctypes"}
# numpy (ulab's CPython stand-in) and ulab: only through compat
COMPAT_ONLY = {"numpy", "ulab"}


def _files():
    for dp, _, fs in os.walk(ROOT):
        for f in sorted(fs):
            if f.endswith(".py"):
                yield os.path.join(dp, f)


def test_only_micropython_imports():
    bad = []
    for p in _files():
        tree = ast.parse(open(p).read())
        for n in ast.walk(tree):
            if isinstance(n, ast.Import):
                names = [a.name for a in n.names]
            elif isinstance(n, ast.ImportFrom) and n.level == 0:
                names = [n.module or ""]
            else:
                continue
            ok = ALLOWED | (BOARD_ONLY if os.sep + "boards" + os.sep in p else set())
            ok = ok | (COMPAT_ONLY if os.path.basename(p) == "compat.py" and os.path.dirname(p) == ROOT else set())
            bad += [f"{p}:{n.lineno} {m}" for m in names if m.split(".")[0] not in ok]
    assert not bad, bad


def test_import_checker_catches_a_bad_import(tmp_path):
    tree = ast.parse("import numpy\nfrom dataclasses import dataclass\n")
    mods = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    mods += [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert [m for m in mods if m.split(".")[0] not in ALLOWED] == ["numpy", "dataclasses"]


@pytest.mark.parametrize("path", list(_files()), ids=lambda p: os.path.relpath(p, ROOT))
def test_mpy_cross_compiles(path, tmp_path):
    import mpy_cross
    from hil.replay.micropython import mpy_cross_args
    out = tmp_path / "x.mpy"                  # a *_thumb.py module: Cortex-M4F inline assembler, for that arch
    r = mpy_cross.run(*mpy_cross_args(path), path, "-o", str(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, err = r.communicate()
    assert r.returncode == 0, err.decode()
    assert out.read_bytes()[:2] == b"M\x06"   # .mpy magic, version 6


def test_runs_in_real_micropython(micropython):
    out = micropython.exec("import sys\nprint(sys.implementation.name)\n"
                           "from mcu_twin import compat\nprint(compat.IS_MICROPYTHON, compat.const(7))\n"
                           "t=compat.ticks_us(); print(compat.ticks_diff(compat.ticks_add(t, 5), t))")
    assert out.split() == ["micropython", "True", "7", "5"]


def test_same_results_in_micropython_and_cpython(micropython):
    """Protocol encoders and the DSP/Earth helpers agree between the two Pythons."""
    from mcu_twin.drivers import dsp3100, neo6
    from mcu_twin.dsp import sem, tempcomp
    from mcu_twin.nav import earth
    code = ("from mcu_twin.drivers import dsp3100, neo6\nfrom mcu_twin.dsp import sem, tempcomp\n"
            "from mcu_twin.nav import earth\nfrom array import array\n"
            "b = bytearray(15)\nfor i, c in enumerate((-8388608, -1, 4194303)):\n    dsp3100.encode_into(b, 5*i, c, 1)\n"
            "print(list(b))\nprint(list(neo6.CFG_PRT_115200))\n"
            "print(repr(tempcomp.delta_a(tempcomp.reexpand(tempcomp.THESIS_POLY[2], 0.313), -0.012)))\n"
            "u = array('f', [0.0]*3)\nsem.apply(sem.THESIS_ACC, array('f', [0.1, 0.2, 1.1]), u)\nprint([round(x, 5) for x in u])\n"
            "print(repr(earth.gravity(0.874, 312.5)))\nprint(repr(earth.lla_to_ned(0.8741, 0.2517, 305.0, 0.874, 0.2516, 300.0)[1]))\n")
    mp = micropython.exec(code).strip().split("\n")
    b = bytearray(15)
    for i, c in enumerate((-8388608, -1, 4194303)):
        dsp3100.encode_into(b, 5 * i, c, 1)
    assert mp[0] == str(list(b))
    assert mp[1] == str(list(neo6.CFG_PRT_115200))
    assert abs(float(mp[2]) - tempcomp.delta_a(tempcomp.reexpand(tempcomp.THESIS_POLY[2], 0.313), -0.012)) < 1e-15
    u = [0.0] * 3
    sem.apply(sem.THESIS_ACC, [0.1, 0.2, 1.1], u)
    assert mp[3] == str([round(x, 5) for x in u])
    assert float(mp[4]) == earth.gravity(0.874, 312.5)          # double on both
    assert abs(float(mp[5]) - earth.lla_to_ned(0.8741, 0.2517, 305.0, 0.874, 0.2516, 300.0)[1]) < 1e-9


def test_compiled_mpy_runs_in_micropython():
    from hil.replay.micropython import MicroPython
    with MicroPython() as mp:
        mp.load_package(compiled=True)
        out = mp.exec("from mcu_twin.drivers import dsp3100\nprint(dsp3100.__file__, dsp3100.checksum(1, 2, 3, 1))")
    path, ck = out.split()
    assert path.endswith(".mpy") and int(ck) == 248


def test_micropython_errors_surface():
    from hil.replay.micropython import MicroPython, MicroPythonError
    with MicroPython() as mp:
        with pytest.raises(MicroPythonError, match="ZeroDivisionError"):
            mp.exec("1/0")


def test_the_fpu_kernels_fall_back_to_bytecode_off_the_board(micropython):
    """The WebAssembly MicroPython has no Thumb assembler: ``fir_thumb``/``sem_thumb`` do not import
    and the bytecode runs (the board's side: tests/test_m4_float32.py)."""
    out = micropython.exec("from mcu_twin.dsp import fir, sem\nprint(fir._push_phase is None, sem._apply9 is None)")
    assert out.split() == ["True", "True"]
