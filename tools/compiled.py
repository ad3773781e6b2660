"""Cython-compiled copies of the simulation's hot modules, used only while they match the sources.

The simulation spends its time in ~75 small Python calls per simulated millisecond (the device
models, the event loop, the firmware twin: docs/speed.md).  Cython compiles the *unchanged*
sources -- no type annotations in them, Python semantics kept (float32 through ``array('f')``,
Python ints and floats) -- into extension modules that run the same calls with less interpreter
overhead; the hottest classes (``TYPED_CLASSES``) become extension types whose attributes are
struct slots holding the same Python objects.  Byte-identical output (tests/test_compiled.py);
speed: docs/speed.md.  The firmware source stays what MicroPython runs; only the CPython host
loads the compiled copies.

``tgins compile`` (``build``) compiles them into a cache directory, one file per module named
by a hash of the exact source bytes it was compiled from.  ``activate()`` -- called by
``tgins demo``/``simulate`` and the benchmarks before anything imports these modules -- puts
a finder first on ``sys.meta_path`` that loads a compiled copy only when the hash of the
current source file equals its name: an edited source is always run as its ``.py`` (no stale
builds), and nothing is ever written into the source tree.  ``TGINS_PURE_PYTHON=1`` (or
``--pure-python``) keeps everything in pure Python.

Cache: ``$TGINS_COMPILED_DIR``, else ``$XDG_CACHE_HOME/tgins/compiled``, else
``~/.cache/tgins/compiled``.
"""
import hashlib
import importlib.abc
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile

HOT_MODULES = (
    "hil.world.clock", "hil.world.wires", "hil.world.world", "hil.world.sensors",
    "hil.rigs.ports", "hil.rigs.jsd", "hil.rigs.system", "tools.recorder",
    "hil.world.devices.ads1282", "hil.world.devices.dsp3100", "hil.world.devices.hmr2300", "hil.world.devices.neo6",
    "mcu_twin.hal",
    "mcu_twin.drivers.ads1282", "mcu_twin.drivers.dsp3100", "mcu_twin.drivers.hmr2300", "mcu_twin.drivers.neo6",
    "mcu_twin.drivers.ubx", "mcu_twin.drivers.nmea", "mcu_twin.drivers.nmea_fields",
    "mcu_twin.dsp.fir", "mcu_twin.dsp.sem", "mcu_twin.dsp.tempcomp",
    "mcu_twin.link.can_frames", "mcu_twin.link.serial_frames", "mcu_twin.link.jsd_data", "mcu_twin.link.host_link",
    "mcu_twin.link.can_tx",
    "mcu_twin.nav.earth", "mcu_twin.nav.attitude", "mcu_twin.nav.align", "mcu_twin.nav.mechanisation",
    "mcu_twin.nav.covariance", "mcu_twin.nav.ekf", "mcu_twin.nav.cf", "mcu_twin.nav.output",
    "mcu_twin.nav.aiding.gps", "mcu_twin.nav.aiding.mag", "mcu_twin.nav.aiding.zupt", "mcu_twin.nav.aiding.nhc",
    "mcu_twin.nav.measurements", "mcu_twin.nav.process_noise", "mcu_twin.nav.mag_cal", "mcu_twin.twofloat",
    "mcu_twin.units.jsd", "mcu_twin.units.jn",
)

# Classes compiled as extension types (cdef classes), module -> class names: their attributes become
# C struct slots of type ``object`` -- the same Python objects, found without a dictionary lookup.
# Declared by ``_declarations`` from the attributes the class's own code assigns (an augmenting
# ``.pxd`` beside the compiled copy, written at build time: nothing is declared twice by hand); an
# instance keeps a ``__dict__`` for anything else set on it from outside.  Only classes without
# base classes and without class-level attributes qualify.
TYPED_CLASSES = {
    "hil.world.clock": ("SimClock", "SameInstant"),
    "hil.world.wires": ("UartLine",),
    "hil.world.devices.ads1282": ("Ads1282",),
    "mcu_twin.dsp.fir": ("Decimator",),
    "mcu_twin.drivers.dsp3100": ("GyroParser",),
    "mcu_twin.drivers.ads1282": ("Ads1282Bank",),
    "mcu_twin.units.jsd": ("Jsd",),
    "mcu_twin.units.jn": ("Jn",),
    "mcu_twin.nav.ekf": ("Ekf",),
    "mcu_twin.nav.mechanisation": ("Mechanisation",),
    "mcu_twin.nav.output": ("NavOutput",),
    "mcu_twin.nav.aiding.gps": ("GpsAiding",),
    "mcu_twin.nav.aiding.mag": ("MagAiding",),
    "mcu_twin.nav.mag_cal": ("MagCalibration",),
    "mcu_twin.nav.aiding.zupt": ("ZuptAiding",),
    "mcu_twin.nav.aiding.nhc": ("NhcAiding",),
    "mcu_twin.link.jsd_data": ("JsdData",),
    "mcu_twin.link.host_link": ("HostLink",),
    "mcu_twin.link.can_tx": ("JsdCanTx",),
    "mcu_twin.nav.align": ("Align",),
    "mcu_twin.link.serial_frames": ("DataEncoder", "Decoder"),
}

# Python semantics throughout (no C division, no wraparound, bounds checks on); plain C functions
# rather than introspectable ones (binding: no ``inspect`` of these functions is needed)
DIRECTIVES = {"language_level": 3, "binding": False}
CFLAGS = "-O2 -g0"          # as fast as the interpreter's -O3 -g here, half the compile time, 1/6 the size
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))     # where hil/ and mcu_twin/ live
EXT_SUFFIX = sysconfig.get_config_var("EXT_SUFFIX")
PURE_ENV = "TGINS_PURE_PYTHON"


class CompileError(Exception):
    """The compiler is missing or failed: one line, with where the full log is."""


def cache_dir():
    d = os.environ.get("TGINS_COMPILED_DIR")
    if d:
        return d
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "tgins", "compiled")


def source_path(name, root=ROOT):
    return os.path.join(root, *name.split(".")) + ".py"


def _declarations(source, classes):
    """The augmenting ``.pxd`` text that makes ``classes`` of ``source`` extension types."""
    import ast
    out = []
    for node in ast.parse(source).body:
        if not (isinstance(node, ast.ClassDef) and node.name in classes):
            continue
        if node.bases or any(isinstance(n, (ast.Assign, ast.AnnAssign)) for n in node.body):
            raise ValueError(f"{node.name}: base classes or class attributes, cannot be an extension type")
        attrs = set()
        for n in ast.walk(node):
            targets = n.targets if isinstance(n, ast.Assign) else [n.target] if isinstance(n, ast.AugAssign) else []
            for t in targets:
                for e in (t.elts if isinstance(t, ast.Tuple) else [t]):
                    if isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name) and e.value.id == "self":
                        attrs.add(e.attr)
        out.append(f"cdef class {node.name}:\n    cdef dict __dict__\n"
                   + "".join(f"    cdef public object {a}\n" for a in sorted(attrs)))
    return "".join(out)


def _key_and_declarations(source, name):
    """(hash of the source bytes, its derived declarations, the compiler settings and the interpreter
    ABI -- the compiled copy's name --, the declarations or None)."""
    pxd = _declarations(source, TYPED_CLASSES[name]) if name in TYPED_CLASSES else None
    h = hashlib.sha256(source)
    if pxd is not None:
        h.update(pxd.encode())
    h.update(repr(sorted(DIRECTIVES.items())).encode())
    h.update(EXT_SUFFIX.encode())
    h.update(CFLAGS.encode())
    return h.hexdigest()[:20], pxd


def source_key(source, name=None):
    return _key_and_declarations(source, name)[0]


def _copy_path(name, key, directory):
    return os.path.join(directory, f"{name}.{key}{EXT_SUFFIX}")


def compiled_path(name, source, directory=None):
    return _copy_path(name, source_key(source, name), directory or cache_dir())


def _read(path):
    with open(path, "rb") as f:
        return f.read()


def status(modules=HOT_MODULES, root=ROOT, directory=None):
    """Per module: (name, compiled copy matching the current source or None)."""
    out = []
    for name in modules:
        try:
            p = compiled_path(name, _read(source_path(name, root)), directory)
        except (OSError, ValueError):       # no source, or a typed class that no longer qualifies
            p = None
        out.append((name, p if p and os.path.exists(p) else None))
    return out


class _Finder(importlib.abc.MetaPathFinder):
    def __init__(self, table):
        self.table = table           # module name -> compiled file

    def find_spec(self, fullname, path=None, target=None):
        so = self.table.get(fullname)
        return None if so is None else importlib.util.spec_from_file_location(fullname, so)


def activate(modules=HOT_MODULES, root=ROOT, directory=None):
    """Load the compiled copies that match the current sources from now on; returns the names
    that will be compiled.  A module imported before this call stays as it was imported."""
    if os.environ.get(PURE_ENV, "") not in ("", "0"):
        return []
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _Finder)]
    table = {name: p for name, p in status(modules, root, directory) if p and name not in sys.modules}
    if table:
        sys.meta_path.insert(0, _Finder(table))
    return sorted(table)


def loaded():
    """Names of the hot modules that run compiled in this process."""
    return [m for m in HOT_MODULES if getattr(sys.modules.get(m), "__file__", "").endswith(EXT_SUFFIX)]


def build(modules=HOT_MODULES, root=ROOT, directory=None, jobs=None):
    """Compile the modules whose current source has no compiled copy yet; returns their names.

    The sources are copied first and compiled from the copies, so the name of each result is
    the hash of exactly what it was compiled from.  Raises ``CompileError`` (one line) when
    Cython or the C compiler is missing or fails."""
    directory = directory or cache_dir()
    todo = {}                      # name -> (source, key, declarations or None)
    for name in modules:
        src = _read(source_path(name, root))
        try:
            key, pxd = _key_and_declarations(src, name)
        except ValueError as e:
            raise CompileError(f"{name}: {e} (tools/compiled.py TYPED_CLASSES)")
        if not os.path.exists(_copy_path(name, key, directory)):
            todo[name] = (src, key, pxd)
    if not todo:
        return []
    try:
        import Cython  # noqa: F401
    except ImportError:
        raise CompileError("Cython is not installed (pip install cython)")
    os.makedirs(directory, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="tgins-compile-") as tmp:
        for name, (src, _, pxd) in todo.items():
            dst = source_path(name, os.path.join(tmp, "src"))
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            with open(dst, "wb") as f:
                f.write(src)
            if pxd is not None:
                with open(dst[:-3] + ".pxd", "w") as f:
                    f.write(pxd)
        cmd = [sys.executable, "-m", "tools.compiled", tmp, str(jobs or os.cpu_count() or 1), *todo]
        env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""),
                   CFLAGS=CFLAGS + " " + os.environ.get("CFLAGS", ""))
        r = subprocess.run(cmd, cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        if r.returncode != 0:
            log_path = os.path.join(directory, "last-build.log")
            with open(log_path, "wb") as f:
                f.write(r.stdout)
            last = r.stdout.decode(errors="replace").strip().splitlines()[-1:] or ["no output"]
            raise CompileError(f"compiling failed ({last[0].strip()}); full log: {log_path}")
        for name, (_, key, _) in todo.items():
            built = os.path.join(tmp, "lib", *name.split(".")) + EXT_SUFFIX
            final = _copy_path(name, key, directory)
            part = final + ".part"
            shutil.copyfile(built, part)
            os.replace(part, final)          # a reader never sees a half-written copy
    return list(todo)


def _compile_worker(tmp, jobs, names):
    """Child process of ``build``: cythonize the copies under ``tmp/src`` and compile them into ``tmp/lib``."""
    from Cython.Build import cythonize
    from setuptools import Distribution, Extension
    src = os.path.join(tmp, "src")
    exts = [Extension(name, [source_path(name, src)]) for name in names]
    exts = cythonize(exts, build_dir=os.path.join(tmp, "c"), compiler_directives=DIRECTIVES, quiet=True,
                     nthreads=jobs, include_path=[src])      # the augmenting .pxd files beside the copies
    dist = Distribution({"ext_modules": exts, "script_name": "tgins-compile"})
    cmd = dist.get_command_obj("build_ext")
    cmd.build_lib, cmd.build_temp, cmd.parallel = os.path.join(tmp, "lib"), os.path.join(tmp, "obj"), jobs
    cmd.ensure_finalized()
    cmd.run()


if __name__ == "__main__":
    _compile_worker(sys.argv[1], int(sys.argv[2]), sys.argv[3:])
