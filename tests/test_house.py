"""The house rules: which room may import what, no reaching into other objects' underscore
attributes, firmware classes of a readable size (README: "The rooms and what they may import")."""
import ast
import os

ROOT = os.path.join(os.path.dirname(__file__), "..")
PACKAGES = ("mcu_twin", "hil", "tools", "estimator", "mavlink_out")

# room -> the project rooms it must never import (its own and the others are allowed); a room is a
# package folder, the longest matching prefix decides
NEVER = {
    "mcu_twin": ("hil", "tools", "estimator", "mavlink_out"),
    "hil": ("tools", "estimator", "mavlink_out"),
    "hil/world": ("hil.rigs", "hil.replay", "tools", "estimator", "mavlink_out"),
    "hil/rigs": ("tools", "estimator", "mavlink_out"),
    "hil/replay": ("hil.world", "tools", "estimator", "mavlink_out"),
    "estimator": ("hil", "tools", "mavlink_out"),
    "mavlink_out": ("hil", "tools", "estimator"),
    "tools": (),
}
# third-party modules a room may use besides the standard library and the project
THIRD_PARTY = {
    "mcu_twin": (),                      # MicroPython's modules only: test_mcu_twin_portability.py
    "hil": (),
    "hil/world": ("numpy", "scipy"),
    "hil/rigs": ("numpy", "can"),                   # pyserial ports come in as objects (tools.serial_port)
    "hil/replay": ("numpy", "mpy_cross", "mpremote", "uctypes"),   # uctypes: MicroPython's (hil/replay/mpy/m4_main.py)
    "estimator": ("numpy", "scipy", "gtsam"),
    "mavlink_out": ("pymavlink",),
    "tools": None,                       # anything
}
PROJECT = {"mcu_twin", "hil", "tools", "estimator", "mavlink_out"}
# one file's own allowance beyond its room's: numpy in the firmware only through compat, as ulab's
# CPython stand-in (the brief; ``compat.np``)
THIRD_PARTY_FILES = {"mcu_twin/compat.py": ("numpy",)}


def _files(top):
    for dp, _, fs in os.walk(os.path.join(ROOT, top)):
        for f in sorted(fs):
            if f.endswith(".py"):
                yield os.path.relpath(os.path.join(dp, f), ROOT)


def _room(path):
    parts = path.split(os.sep)
    for k in range(len(parts) - 1, 0, -1):
        key = "/".join(parts[:k])
        if key in NEVER:
            return key
    raise KeyError(path)


def _source(path):
    return path, open(os.path.join(ROOT, path)).read()


def _imports(text):
    tree = ast.parse(text)
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            for a in n.names:
                yield n.lineno, a.name
        elif isinstance(n, ast.ImportFrom) and n.level == 0:
            yield n.lineno, n.module or ""


def import_violations(sources):
    """``sources``: (path from the top, text) pairs; the path says the room."""
    bad = []
    for p, text in sources:
        room = _room(p)
        for line, mod in _imports(text):
            top = mod.split(".")[0]
            if any(mod == f or mod.startswith(f + ".") for f in NEVER[room]):
                bad.append(f"{p}:{line} imports {mod} (room {room} never imports it)")
            elif (top not in PROJECT and THIRD_PARTY[room] is not None and top in _THIRD and top not in THIRD_PARTY[room]
                  and top not in THIRD_PARTY_FILES.get(p.replace(os.sep, "/"), ())):
                bad.append(f"{p}:{line} imports {mod} (not a dependency of room {room})")
    return bad


# the third-party distributions this project depends on (pyproject), by import name
_THIRD = {"numpy", "scipy", "serial", "can", "pymap3d", "pymavlink", "gtsam", "matplotlib", "Cython", "mpy_cross",
          "pytest", "hypothesis", "pynmea2", "pyubx2", "allantools"}


def test_each_room_imports_only_what_it_may():
    bad = import_violations([_source(p) for top in PACKAGES for p in _files(top)])
    assert not bad, "\n".join(bad)


def test_the_import_rule_catches_a_violation():
    bad = import_violations([
        (os.path.join("hil", "world", "x.py"), "from hil.rigs.system import SystemRig\nimport tools.recorder\nimport can\n"),
        (os.path.join("estimator", "x.py"), "from hil.world import scenarios\nimport numpy\n"),
        (os.path.join("hil", "rigs", "x.py"), "from hil.world.world import World\nfrom hil.replay.hal_log import HalRecorder\n")])
    assert len(bad) == 4, bad          # the rig, the host, python-can in the world; the world in the estimator


def test_numpy_in_the_firmware_only_through_compat():
    bad = import_violations([(os.path.join("mcu_twin", "compat.py"), "import numpy as np\n"),
                             (os.path.join("mcu_twin", "nav", "x.py"), "import numpy\n")])
    assert bad == ["mcu_twin/nav/x.py:1 imports numpy (not a dependency of room mcu_twin)"], bad


def underscore_reaches(sources):
    """``x._name`` where x is not ``self``/``cls``: reaching into another object's internals."""
    bad = []
    for p, text in sources:
        tree = ast.parse(text)
        for n in ast.walk(tree):
            if (isinstance(n, ast.Attribute) and n.attr.startswith("_") and not n.attr.startswith("__")
                    and not (isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"))):
                bad.append(f"{p}:{n.lineno} .{n.attr}")
    return bad


def test_no_module_reaches_into_another_objects_underscore_attributes():
    bad = underscore_reaches([_source(p) for top in PACKAGES for p in _files(top)])
    assert not bad, "\n".join(bad)


def test_the_underscore_rule_catches_a_reach():
    bad = underscore_reaches([("x.py", "def f(rig):\n    return rig.jn._tick, other._x, self._ok, obj.__dict__\n")])
    assert [b.split()[-1] for b in bad] == ["._tick", "._x"]


def big_classes(sources, limit=250):
    return [(p, n.name, n.end_lineno - n.lineno + 1) for p, text in sources for n in ast.parse(text).body
            if isinstance(n, ast.ClassDef) and n.end_lineno - n.lineno + 1 > limit]


def test_no_firmware_class_is_over_250_lines():
    assert not big_classes([_source(p) for p in _files("mcu_twin")])
    assert big_classes([("x.py", "class A:\n" + "    x = 1\n" * 250)]) == [("x.py", "A", 251)]
