"""``tgins board deploy``: one unit's firmware onto a MicroPython board with ``mpremote`` (issue 17).

What goes on the board (``files(unit)``):
* ``main.py``, three lines that call ``mcu_twin.boards.<unit>_main.main()`` (MicroPython runs
  ``main.py`` after boot, as source);
* the ``mcu_twin`` modules that ``mcu_twin.boards.<unit>_main`` imports, followed through every
  ``import`` of ``mcu_twin`` (``import_closure``), with their packages' ``__init__.py`` -- not
  the whole package: a pyboard v1.1 has ~95 KB of internal flash file system, the JSD's closure
  is ~108 KB of source and ~31 KB of ``.mpy``;
* the JN: its unit configuration as ``unit.json`` (``--unit-config``, default
  ``config/unit.json``): all the unit knows of itself.

``--mpy`` copies the modules as ``mpy-cross`` output for the Cortex-M4F (``-march=armv7emsp``):
smaller, and no compiling on the board.  ``--dry-run`` lists what it would copy (and compiles the
``.mpy`` it would copy, so their sizes are real) without a board.
"""
import ast
import os
import shutil
import subprocess
import sys
import tempfile

from hil.replay.micropython import THUMB_ARCH as MPY_ARCH      # the STM32F4's Cortex-M4 with the FPU
from hil.replay.micropython import MicroPythonError, compile_mpy

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
UNITS = ("jsd", "jn")


class BoardError(RuntimeError):
    """Deploy cannot go on: one line saying why."""


def main_py(unit):
    """The ``main.py`` of ``unit``."""
    return ("# TG-INS %s firmware (tgins board deploy)\nfrom mcu_twin.boards.%s_main import main\nmain()\n"
            % (unit.upper(), unit))


def _module_path(name):
    """The source file of module ``name`` of this checkout (a package: its ``__init__.py``); None if
    it is not in the tree."""
    base = os.path.join(REPO, *name.split("."))
    if os.path.isdir(base):
        p = os.path.join(base, "__init__.py")
        return p if os.path.exists(p) else None
    p = base + ".py"
    return p if os.path.exists(p) else None


def _imports(path, package):
    """The ``mcu_twin`` modules a file imports (``from mcu_twin.x import y`` counts ``mcu_twin.x``
    and, when it is one, the module ``mcu_twin.x.y``), at any depth of the file (functions too)."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == package)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0 \
                and node.module.split(".")[0] == package:
            out.add(node.module)
            for a in node.names:
                sub = node.module + "." + a.name
                if _module_path(sub):
                    out.add(sub)
    return out


def import_closure(root, package="mcu_twin"):
    """Every ``package`` module ``root`` needs, the packages above each included, sorted."""
    seen = set()
    todo = [root]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = _module_path(name)
        if path is None:
            raise BoardError("the firmware imports %s, which is not in %s" % (name, REPO))
        seen.add(name)
        parts = name.split(".")
        todo.extend(".".join(parts[:k]) for k in range(1, len(parts)))
        todo.extend(_imports(path, package))
    return sorted(seen)


def files(unit, unit_config=None):
    """[(path on the board, local source or None, text or None)] of ``unit``'s deploy."""
    if unit not in UNITS:
        raise BoardError("--unit must be one of: " + ", ".join(UNITS))
    out = [("main.py", None, main_py(unit))]
    for name in import_closure("mcu_twin.boards.%s_main" % unit):
        p = _module_path(name)
        out.append((os.path.relpath(p, REPO).replace(os.sep, "/"), p, None))
    if unit == "jn":
        cfg = unit_config or os.path.join(REPO, "config", "unit.json")
        if not os.path.exists(cfg):
            raise BoardError("--unit-config: no file %s" % cfg)
        out.append(("unit.json", cfg, None))
    return out


def _mpy_cross(src, dst):
    """``src`` compiled for the board's Cortex-M4F into ``dst``."""
    try:
        data = compile_mpy(src, MPY_ARCH)
    except ImportError:
        raise BoardError("--mpy needs mpy-cross: pip install -e \".[board]\" (or pip install mpy-cross)") from None
    except MicroPythonError as e:
        raise BoardError(str(e).splitlines()[0]) from None
    with open(dst, "wb") as f:
        f.write(data)


def stage(unit, into, mpy=False, unit_config=None):
    """Write ``unit``'s deploy into the directory ``into`` as it will be on the board; returns
    [(path on the board, bytes)]."""
    listing = []
    for rel, src, text in files(unit, unit_config):
        if mpy and src and rel.endswith(".py"):
            rel = rel[:-3] + ".mpy"
        dst = os.path.join(into, *rel.split("/"))
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        if text is not None:
            with open(dst, "w", encoding="utf-8") as f:
                f.write(text)
        elif rel.endswith(".mpy"):
            _mpy_cross(src, dst)
        else:
            shutil.copyfile(src, dst)
        listing.append((rel, os.path.getsize(dst)))
    return listing


# Run on the board before the copy: the old mcu_twin tree removed (a .py left beside a new .mpy, or
# a module the new closure dropped, would be imported); nothing when there is none
RM_OLD = """import os
def _rm(p):
    for e in os.ilistdir(p):
        q = p + '/' + e[0]
        if e[1] == 0x4000:
            _rm(q)
        else:
            os.remove(q)
    os.rmdir(p)
try:
    os.stat('mcu_twin')
except OSError:
    pass
else:
    _rm('mcu_twin')
"""


def mpremote_commands(port, top_level):
    """The ``mpremote`` argument list that copies the staged tree (run in its directory) and resets
    the board, after ``RM_OLD``."""
    cmd = ["connect", port, "exec", RM_OLD]
    for name in top_level:
        cmd += ["+", "fs", "cp", "-r", name, ":"] if name == "mcu_twin" else ["+", "fs", "cp", name, ":" + name]
    return cmd + ["+", "reset"]


PROBE_S = 15          # [s] a board's REPL answers within a second or two
COPY_S = 600          # [s] ~120 KB over a 115200 baud UART: ~20 s; USB: seconds


def _mpremote(args, cwd, timeout_s, where, late):
    """Run ``mpremote args``; a failure or ``timeout_s`` passed: ``BoardError`` (``late`` % (where, s))."""
    try:
        r = subprocess.run([sys.executable, "-m", "mpremote"] + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise BoardError(late % (where, timeout_s)) from None
    if r.returncode != 0:
        tail = [ln for ln in r.stdout.strip().splitlines() if ln.strip()][-1:] or ["exit %d" % r.returncode]
        raise BoardError("mpremote on %s failed: %s" % (where, tail[0]))
    return r.stdout


def deploy(unit, port=None, mpy=False, dry_run=False, unit_config=None, out=None):
    """Stage ``unit``'s firmware and copy it with ``mpremote`` to ``port`` (None: mpremote's
    ``auto``); ``dry_run`` only lists.  Returns the listing [(path on the board, bytes)]."""
    out = out or sys.stdout
    if not dry_run:
        try:
            import mpremote  # noqa: F401   (run as this Python's module: a venv's bin need not be on PATH)
        except ImportError:
            raise BoardError("deploy needs mpremote: pip install -e \".[board]\" (or pip install mpremote)") from None
    with tempfile.TemporaryDirectory() as d:
        listing = stage(unit, d, mpy, unit_config)
        total = sum(n for _, n in listing)
        print("%s firmware, %d files, %d bytes%s:" % (unit.upper(), len(listing), total,
                                                      " (mpy-cross -march=%s)" % MPY_ARCH if mpy else ""), file=out)
        for rel, n in listing:
            print("  %7d  %s" % (n, rel), file=out)
        if dry_run:
            print("dry run: nothing copied", file=out)
            return listing
        top = sorted({rel.split("/")[0] for rel, _ in listing})
        where = port or "auto"
        _mpremote(["connect", where, "exec", "print('tgins')"], d, PROBE_S, where,
                  "no MicroPython answered on %s within %d s (a board's REPL, not in use by another program?)")
        _mpremote(mpremote_commands(where, top), d, COPY_S, where, "the copy to %s did not end within %d s")
        print("copied to %s; the board was reset and runs main.py" % (port or "auto"), file=out)
    return listing


# ---------------------------------------------------------------------------- the QEMU STM32F405
GUEST = """
import gc, json, time
import f405_hw as hw
gc.collect()
heap0 = gc.mem_alloc()
from mcu_twin.boards import {unit}_main
t0 = time.ticks_us()
def until():
    return time.ticks_diff(time.ticks_us(), t0) > {run_us}
board, unit = {unit}_main.main(hw, {kw}until=until)
el = time.ticks_diff(time.ticks_us(), t0)
gc.collect()
r = {{"elapsed_us": el, "heap_code_and_unit": gc.mem_alloc() - heap0, "heap_free": gc.mem_free(),
      "timers": [[t.n, t.psc, t.arr, t.updates, t.counter()] for t in hw._timers],
      "uart_written": [[u.n, u.written, u.head] for u in hw._uarts]}}
{extra}
print("RESULT " + json.dumps(r))
"""
JSD_EXTRA = """r["synced"] = unit.synced
r["ticks"] = unit.ticks
r["can_sent"] = unit.p.can.c.sent
r["gyro_good"] = [g.good for g in unit.gyro]
r["gyro_bad"] = [[g.bad_length, g.bad_checksum, g.invalid] for g in unit.gyro]
r["adc_failed_mask"] = unit.adc.failed
r["adc_state"] = unit.adc.state
"""
JN_EXTRA = """r["state"] = unit.state
r["systick_left"] = unit.ticks
"""


# [s] host time between the gyro frames fed: the emulated chip runs in real time without icount,
# and its idle-line stand-in (f405_hw) needs to see the line quiet between frames -- at 1 ms a
# slower host's emulation polled the UARTs less often than frames came and saw one endless burst
FEED_GAP_S = 0.005


def _gyro_feeder(sock_paths, gap_s=FEED_GAP_S):
    """Connect to QEMU's gyro UART sockets and write a DSP-3100 frame to each every ``gap_s`` [s]
    of host time until ``stop`` is set; returns (thread, stop event, [frames sent])."""
    import socket
    import threading
    import time as _time
    from mcu_twin.drivers import dsp3100
    stop = threading.Event()
    sent = [0]

    def connect(path):
        for _ in range(400):
            s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                s.connect(path)
                return s
            except OSError:
                s.close()
                _time.sleep(0.025)
        return None

    def feed():
        socks = [connect(p) for p in sock_paths]
        buf = bytearray(dsp3100.FRAME_LEN)
        k = 0
        try:
            while not stop.is_set() and all(socks):
                for s in socks:
                    dsp3100.encode_into(buf, 0, 1000 + k % 100, dsp3100.STATUS_VALID)
                    s.sendall(bytes(buf))
                sent[0] += 1
                k += 1
                _time.sleep(gap_s)
        except OSError:
            pass
        finally:
            for s in socks:
                if s is not None:
                    s.close()
    t = threading.Thread(target=feed, daemon=True)
    t.start()
    return t, stop, sent


def qemu_check(unit, run_s=3.0, boot_wait_s=0.5, gyros=True, unit_config=None):
    """Boot ``unit``'s deploy (the ``.mpy`` files ``deploy --mpy`` copies) on QEMU's STM32F405
    (netduinoplus2: float32, 112 KiB heap) with ``boards.stm32f4`` bound to
    ``hil/replay/mpy/f405_hw.py``, run its main loop ``run_s`` of the chip's time and return
    what it measured (timers, UART bytes, heap; the JSD: the mag commands sent on USART2, sync on
    gyro frames fed to USART3; the JN: its status messages on USART1).  docs/board.md."""
    import json
    from hil.replay import qemu
    with tempfile.TemporaryDirectory() as d:
        stage_dir = os.path.join(d, "fs")
        stage(unit, stage_dir, mpy=False, unit_config=unit_config)
        shutil.copyfile(os.path.join(REPO, "hil", "replay", "mpy", "f405_hw.py"), os.path.join(stage_dir, "f405_hw.py"))
        listing = []
        for dp, _, fs in os.walk(stage_dir):
            for f in fs:
                p = os.path.join(dp, f)
                listing.append((os.path.relpath(p, stage_dir).replace(os.sep, "/"), p))
        img = qemu.romfs(sorted(listing))
        serials = []
        if unit == "jsd":
            mag = os.path.join(d, "usart2.bin")
            socks = [os.path.join(d, "gyro%d.sock" % i) for i in range(3)]
            srv = ["unix:%s,server=on,wait=off" % p for p in socks]
            # -serial 2..6 = USART2 (the magnetometer), USART3, UART4 (gyros X, Y), UART5, USART6 (gyro Z)
            serials = ["file:" + mag, srv[0], srv[1], "null", srv[2]]
            kw = "boot_wait_us=%d, " % int(boot_wait_s * 1e6)
            extra = JSD_EXTRA
            feeder = _gyro_feeder(socks, FEED_GAP_S) if gyros else None
        else:
            kw = "config_file='/rom/unit.json', "
            extra = JN_EXTRA
            feeder = None
        code = GUEST.format(unit=unit, run_us=int(run_s * 1e6), kw=kw, extra=extra)
        try:
            # the JN on the firmware with ``mcu_twin`` frozen (the deploy's main.py and unit.json from
            # the ROMFS), as a JN board's firmware is built (docs/board.md)
            lines = qemu.run(code, board=qemu.board_for(unit, qemu.F405), image=img, serials=serials)
        finally:
            if feeder is not None:
                feeder[1].set()
                feeder[0].join(timeout=2.0)
        res = [ln.split("RESULT ", 1) for ln in lines if "RESULT " in ln]
        if not res:
            raise BoardError("the QEMU STM32F405 printed no result: " + " | ".join(lines[-3:]))
        out = json.loads(res[-1][1])
        out["console"] = [ln for ln in lines if "RESULT " not in ln] + [res[-1][0]]
        out["gyro_frames_fed"] = feeder[2][0] if feeder else 0
        if unit == "jsd":
            with open(mag, "rb") as f:
                out["usart2_bytes"] = f.read()
    return out


def print_check(unit, r, out):
    """The ``qemu_check`` result as the lines ``tgins board qemu`` prints."""
    print("%s on QEMU's STM32F405 (netduinoplus2, float32): %.3f s of the chip's time" % (unit.upper(), r["elapsed_us"] / 1e6),
          file=out)
    print("  heap: code and unit %d B, %d B free of the 112 KiB heap" % (r["heap_code_and_unit"], r["heap_free"]), file=out)
    for n, psc, arr, updates, cnt in r["timers"]:
        period = (arr + 1) * (psc + 1) / 1e3        # [us] at QEMU's 1 GHz timer clock
        print("  TIM%d: PSC %d ARR %d = %.0f us; %d updates in the counter's %.3f s"
              % (n, psc, arr, period, updates, cnt * (psc + 1) / 1e9), file=out)
    for n, written, received in r["uart_written"]:
        print("  %s%d: %d bytes sent, %d received" % ("UART" if n in (4, 5) else "USART", n, written, received), file=out)
    if unit == "jsd":
        print("  synced to the gyros: %s; ticks %d; CAN frames %d; good gyro frames %s of %d fed; ADCs failed mask %d "
              "(no device on QEMU's SPI)" % (r["synced"], r["ticks"], r["can_sent"], r["gyro_good"], r["gyro_frames_fed"],
                                             r["adc_failed_mask"]), file=out)
        print("  USART2 (magnetometer): %r" % r["usart2_bytes"][:60], file=out)
    else:
        print("  state %d; status on USART1: %s" % (r["state"], " | ".join(ln for ln in r["console"] if "$$;" in ln)),
              file=out)
