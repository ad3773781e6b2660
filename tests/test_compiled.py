"""tools/compiled.py: Cython copies of the hot modules -- same bytes as pure Python, never stale."""
import json
import os
import subprocess
import sys

import pytest

from tools import compiled

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _env(**kw):
    env = {k: v for k, v in os.environ.items() if k != compiled.PURE_ENV}
    env.update(kw)
    env["PYTHONPATH"] = REPO + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _py(code, env, cwd=None):
    r = subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def _write_pkg(root, body):
    os.makedirs(os.path.join(root, "tgc_pkg"), exist_ok=True)
    open(os.path.join(root, "tgc_pkg", "__init__.py"), "w").close()
    with open(os.path.join(root, "tgc_pkg", "hot.py"), "w") as f:
        f.write(body)


def test_a_compiled_copy_is_loaded_only_while_it_matches_its_source(tmp_path):
    root, cache = str(tmp_path / "src"), str(tmp_path / "cache")
    _write_pkg(root, "def f(x):\n    return 3 * x\n")
    mods = ("tgc_pkg.hot",)
    assert compiled.build(mods, root=root, directory=cache) == ["tgc_pkg.hot"]
    assert compiled.build(mods, root=root, directory=cache) == []          # up to date: nothing to do
    probe = ("import sys; sys.path.insert(0, %r); from tools import compiled; "
             "print(compiled.activate(%r, root=%r, directory=%r)); import tgc_pkg.hot as h; "
             "print(h.f(2), h.__file__.endswith(compiled.EXT_SUFFIX))") % (root, mods, root, cache)
    assert _py(probe, _env()).splitlines() == ["['tgc_pkg.hot']", "6 True"]
    assert _py(probe, _env(TGINS_PURE_PYTHON="1")).splitlines() == ["[]", "6 False"]
    _write_pkg(root, "def f(x):\n    return 5 * x\n")                        # edited: the copy is stale
    assert compiled.status(mods, root=root, directory=cache) == [("tgc_pkg.hot", None)]
    assert _py(probe, _env()).splitlines() == ["[]", "10 False"]


def test_a_typed_class_keeps_python_semantics_and_takes_other_attributes(tmp_path, monkeypatch):
    """A class of TYPED_CLASSES becomes an extension type: its own attributes are struct slots, anything
    else set on an instance goes to its __dict__, and the arithmetic stays Python's."""
    root, cache = str(tmp_path / "src"), str(tmp_path / "cache")
    _write_pkg(root, "class K:\n    def __init__(self, x):\n        self.x, self.n = x, 0\n\n"
                     "    def step(self):\n        self.n += 1\n        self.x = self.x * 3 + 2 ** 70\n"
                     "        return self.x // 7, self.x / 7\n")
    mods = ("tgc_pkg.hot",)
    monkeypatch.setitem(compiled.TYPED_CLASSES, "tgc_pkg.hot", ("K",))
    assert "cdef public object n\n    cdef public object x" in compiled._declarations(
        open(os.path.join(root, "tgc_pkg", "hot.py"), "rb").read(), ("K",))
    assert compiled.build(mods, root=root, directory=cache) == ["tgc_pkg.hot"]
    probe = ("import sys; sys.path.insert(0, %r); from tools import compiled; "
             "compiled.TYPED_CLASSES['tgc_pkg.hot'] = ('K',); compiled.activate(%r, root=%r, directory=%r); "
             "import tgc_pkg.hot as h; k = h.K(1.5); r = [k.step() for _ in range(3)]; k.extra = 'x'; "
             "print(type(h.K.__dict__['x']).__name__, r, k.n, k.extra)") % (root, mods, root, cache)
    pure = ("import sys; sys.path.insert(0, %r); import tgc_pkg.hot as h; k = h.K(1.5); "
            "r = [k.step() for _ in range(3)]; print(r, k.n)") % root
    typed = _py(probe, _env())
    assert typed.startswith("getset_descriptor ")
    assert typed[len("getset_descriptor "):] == _py(pure, _env(TGINS_PURE_PYTHON="1")) + " x"


def test_a_class_with_bases_or_class_attributes_is_not_made_an_extension_type(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="base classes or class attributes"):
        compiled._declarations(b"class A(object):\n    pass\n", ("A",))
    root, cache = str(tmp_path / "src"), str(tmp_path / "cache")
    _write_pkg(root, "class A:\n    after = None\n")
    monkeypatch.setitem(compiled.TYPED_CLASSES, "tgc_pkg.hot", ("A",))
    assert compiled.status(("tgc_pkg.hot",), root=root, directory=cache) == [("tgc_pkg.hot", None)]   # pure Python
    with pytest.raises(compiled.CompileError, match="tgc_pkg.hot: A: base classes or class attributes"):
        compiled.build(("tgc_pkg.hot",), root=root, directory=cache)


def test_a_failed_compilation_is_one_line_with_the_log(tmp_path):
    root, cache = str(tmp_path / "src"), str(tmp_path / "cache")
    _write_pkg(root, "def f(x):\n    return (3 * x\n")
    with pytest.raises(compiled.CompileError) as e:
        compiled.build(("tgc_pkg.hot",), root=root, directory=cache)
    msg = str(e.value)
    assert "\n" not in msg and "last-build.log" in msg
    assert os.path.getsize(os.path.join(cache, "last-build.log")) > 0
    assert compiled.status(("tgc_pkg.hot",), root=root, directory=cache) == [("tgc_pkg.hot", None)]


def test_the_compiled_demo_writes_the_same_bytes_as_pure_python(tmp_path):
    """All hot modules compiled (the real build but at gcc -O0: the same C from the same Cython,
    a third of -O2's compile time in CI; without -ffast-math no -O level moves a float), then
    `tgins demo` past the alignment (EKF running) with and without them: identical capture and
    identical figures."""
    cache = str(tmp_path / "cache")
    env = _env(TGINS_COMPILED_DIR=cache, CFLAGS="-O0")
    r = subprocess.run([sys.executable, "-m", "tools.cli", "compile"], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"0 of {len(compiled.HOT_MODULES)} hot modules were compiled already" in r.stdout
    r = subprocess.run([sys.executable, "-m", "tools.cli", "compile", "--status"], env=env, capture_output=True,
                       text=True)
    lines = r.stdout.strip().splitlines()
    assert r.returncode == 0 and len(lines) == len(compiled.HOT_MODULES)
    assert all(" compiled: " + cache in line for line in lines)
    reports, captures = {}, {}
    for mode in ("compiled", "pure"):
        out = str(tmp_path / mode)
        cmd = [sys.executable, "-m", "tools.cli", "demo", "--duration", "100", "--no-plots", "--quiet", "--out", out]
        r = subprocess.run(cmd + (["--pure-python"] if mode == "pure" else []), env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        with open(os.path.join(out, "report.json")) as f:
            reports[mode] = json.load(f)
        with open(os.path.join(out, "capture.bin"), "rb") as f:
            captures[mode] = f.read()
    assert reports["pure"]["compiled_modules"] == 0
    assert reports["compiled"]["compiled_modules"] >= len(compiled.HOT_MODULES) - 2     # all the run imports
    assert len(captures["pure"]) > 100_000 and captures["compiled"] == captures["pure"]
    for key in ("pos_h_rmse_m", "yaw_rmse_deg", "nees_in_bounds_frac", "data_messages", "gps_updates"):
        assert reports["compiled"][key] == reports["pure"][key]


def test_compile_rejects_a_bad_job_count_in_one_line():
    r = subprocess.run([sys.executable, "-m", "tools.cli", "compile", "--jobs", "0"], env=_env(), capture_output=True,
                       text=True)
    assert r.returncode == 2 and r.stderr.strip() == "tgins: error: --jobs must be >= 1"
