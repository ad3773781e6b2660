"""The float32 Cortex-M4F MicroPython in QEMU: the interpreter an STM32F4 board runs (issue 17).

* **Build** (once, cached in ``~/.cache/tgins/m4`` or ``$TGINS_M4_DIR``): MicroPython's QEMU port
  with the ``MPS2_AN386`` board -- a Cortex-M4 with the single-precision FPU, so MicroPython's
  floats are float32 -- and ulab, from ``../shared/micropython-qemu`` (or
  ``$TGINS_M4_SOURCES``), with ``MICROPY_HEAP_SIZE=131072``: the 128 KiB heap of the budget.
  Needs ``qemu-system-arm``, ``arm-none-eabi-gcc`` (+ newlib) and ``make``; missing ones are named
  in one line (``M4Unavailable``).
* **Firmware**: ``mcu_twin`` and the replay harness ``hil/replay/mpy`` compiled by ``mpy-cross``
  into a ROMFS image (mpremote's builder), loaded at the board's ROMFS partition (0x21000000):
  MicroPython mounts it at ``/rom`` (on ``sys.path``) and runs the ``.mpy`` from ROM, as a board
  runs its romfs.
* **Input**: the HAL log loaded into the board's PSRAM at ``m4_main.LOG_ADDR`` (viewed in place
  by ``uctypes``: not streamed over the emulated UART, which moves ~16 kB/s); at most
  ``MAX_LOG`` bytes.
* **Run**: the raw REPL on the emulated UART (stdio); ``-icount shift=0``: one guest
  instruction = 1 ns of guest time, so ``time.ticks_us`` counts thousands of instructions.
"""
import contextlib
import hashlib
import io
import os
import shutil
import subprocess
import tarfile
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
ROMFS_ADDR = 0x21000000
LOG_ADDR = 0x21100000          # = hil/replay/mpy/m4_main.py LOG_ADDR (the guest side)
MAX_LOG = 0x22000000 - LOG_ADDR
HEAP_BYTES = 131072
MACHINE = "mps2-an386"
BOARD = "MPS2_AN386"
TOOLS = (("qemu-system-arm", "qemu-system-arm"), ("arm-none-eabi-gcc", "gcc-arm-none-eabi libnewlib-arm-none-eabi"),
         ("make", "make"))


class M4Unavailable(RuntimeError):
    """QEMU, the toolchain or the sources are missing (one line naming what)."""


class M4Error(RuntimeError):
    """The firmware raised inside the QEMU MicroPython (message: its traceback's last line)."""


def cache_dir():
    return os.environ.get("TGINS_M4_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "tgins", "m4")


def sources_dir():
    return os.environ.get("TGINS_M4_SOURCES") or os.path.join(os.path.dirname(REPO), "shared", "micropython-qemu")


def check_tools(build=True):
    """``M4Unavailable`` naming the Debian packages of what is missing: QEMU to run, and to build
    (``build``) the ARM toolchain and make."""
    missing = [pkg for exe, pkg in (TOOLS if build else TOOLS[:1]) if not shutil.which(exe)]
    if missing:
        raise M4Unavailable("--mcu-runtime m4-float32 needs QEMU and the ARM toolchain: apt-get install "
                            + " ".join(missing))


class Board:
    """One QEMU machine and the MicroPython build for it."""

    def __init__(self, machine, board, build, romfs_addr, make_args=(), psram=False, frozen=()):
        """``psram``: the machine has the PSRAM the port log is loaded into; ``frozen``: packages of
        this checkout compiled into the firmware (rebuilt when their sources change)."""
        self.machine, self.board, self.build, self.romfs_addr = machine, board, build, romfs_addr
        self.make_args = tuple(make_args)
        self.psram, self.frozen = psram, tuple(frozen)


# The float32 board of the budgets (an MPS2 with 128 KiB of heap, ulab, the ROMFS and the log in PSRAM)
# The garbage collector's mark stack 256 deep (MicroPython's default 64): the JN's objects overflowed
# it, and each overflow re-scans every marked block -- a collection 0.74 M instructions instead of
# 0.40 M with the JN's 66 KB live (1 KB of static RAM; docs/board.md)
GC_STACK = "CFLAGS_EXTRA=-DMICROPY_ALLOC_GC_STACK_SIZE=256"
M4 = Board(MACHINE, BOARD, "build-tgins", ROMFS_ADDR, (f"MICROPY_HEAP_SIZE={HEAP_BYTES}", "USER_C_MODULES={ulab}",
                                                      GC_STACK), psram=True)
# The same board with ``mcu_twin`` frozen into its firmware, as a production board build freezes its
# firmware (``FROZEN_MANIFEST``): the modules' code, constants and names stay in flash, where from
# the ROMFS their names, constants and code structures are made in RAM -- 40.9 KB live after
# importing the JN against 17.4 KB frozen, and every garbage collection scans them (0.47 M against
# 0.10 M instructions; docs/board.md).  The JN's budgets are measured on it
M4_FROZEN = Board(MACHINE, BOARD, "build-tgins-frozen", ROMFS_ADDR, M4.make_args, psram=True, frozen=("mcu_twin",))
# The STM32F405 (netduinoplus2): its 128 KiB SRAM (112 KiB heap), the ROMFS in the upper half of
# its 1 MiB flash; SysTick at the chip's 168 MHz so ticks_us counts microseconds (docs/board.md)
F405_ROMFS_ADDR = 0x08080000
F405 = Board("netduinoplus2", "NETDUINOPLUS2", "build-f405", F405_ROMFS_ADDR,
             (f"MICROPY_HW_ROMFS_PART0_START={F405_ROMFS_ADDR:#x}", "MICROPY_HW_ROMFS_PART0_SIZE=0x80000",
              "CFLAGS_EXTRA=-DCPU_FREQ_HZ=168000000u"))
# ... with ``mcu_twin`` frozen, for the JN (as its production build, docs/board.md): from the ROMFS its
# imports leave too little of the 112 KiB in one piece for the filter's matrices
F405_FROZEN = Board(F405.machine, F405.board, "build-f405-frozen", F405_ROMFS_ADDR, F405.make_args, frozen=("mcu_twin",))
BOARDS = (M4, M4_FROZEN, F405, F405_FROZEN)     # every build the tests use (``.ci/run`` makes them first)


def board_for(unit, chip=M4):
    """The build ``unit`` ("jsd" or "jn") runs on, of ``chip`` (``M4`` or ``F405``): the JN's with
    ``mcu_twin`` frozen (it collects garbage: docs/board.md), the JSD's -- which allocates nothing --
    from the ROMFS, as ``mpremote romfs deploy`` puts it on a board."""
    return {M4: M4_FROZEN, F405: F405_FROZEN}[chip] if unit == "jn" else chip


def firmware(build=True, log=None, board=M4):
    """Path of ``board``'s float32 firmware ELF, built first if it is not in the cache or was built
    with other make arguments or other frozen sources (its ``.stamp``)."""
    elf = os.path.join(cache_dir(), "micropython", "ports", "qemu", board.build, "firmware.elf")
    stamp = _build_stamp(board)

    def built():
        """The stamp of the build in the cache ('' if none)."""
        if not os.path.exists(elf):
            return ""
        with contextlib.suppress(OSError), open(elf + ".stamp") as f:
            return f.read()
        return "?"

    check_tools(build=built() != stamp)
    if built() == stamp or not build:
        if not os.path.exists(elf):
            raise M4Unavailable(f"no m4-float32 firmware at {elf}")
        return elf
    import fcntl
    os.makedirs(cache_dir(), exist_ok=True)
    with open(os.path.join(cache_dir(), ".build.lock"), "w") as lock:    # one build at a time (pytest -n 2)
        fcntl.flock(lock, fcntl.LOCK_EX)
        old = built()
        if old == stamp:
            return elf
        if old and old.split()[0] != stamp.split()[0]:        # other flags: make would keep the objects
            shutil.rmtree(os.path.dirname(elf), ignore_errors=True)
        _build(board, elf)
        with open(elf + ".stamp", "w") as f:
            f.write(stamp)
        return elf


def _frozen_files(board):
    return [(rel, p) for rel, p in _sources() if rel.split("/")[0] in board.frozen]


def _build_stamp(board):
    """What ``board``'s build is made of: the hashes of its make arguments and of its frozen sources."""
    h = hashlib.sha256()
    for rel, p in _frozen_files(board):
        h.update(rel.encode())
        with open(p, "rb") as f:
            h.update(f.read())
    return "%s %s" % (hashlib.sha256(repr(board.make_args).encode()).hexdigest()[:16], h.hexdigest()[:16])


def _build(board, elf):
    """Unpack the sources (once) and make ``board``'s firmware."""
    src = sources_dir()
    tars = [os.path.join(src, n) for n in ("micropython-qemu-min.tar.xz", "ulab-src.tar.xz")]
    for t in tars:
        if not os.path.exists(t):
            raise M4Unavailable(f"--mcu-runtime m4-float32: the MicroPython QEMU sources are missing ({t}; "
                                f"set TGINS_M4_SOURCES to the folder that holds them)")
    root = cache_dir()
    os.makedirs(root, exist_ok=True)
    if not os.path.isdir(os.path.join(root, "micropython", "ports", "qemu")):
        with tarfile.open(tars[0]) as tf:
            tf.extractall(root, filter="data")
    ulab = os.path.join(root, "ulab")
    if not os.path.isdir(os.path.join(ulab, "code")):
        os.makedirs(ulab, exist_ok=True)
        with tarfile.open(tars[1]) as tf:
            tf.extractall(ulab, filter="data")
    manifest, env = "", None
    if board.frozen:
        try:
            import mpy_cross
        except ImportError:
            raise M4Unavailable("freezing the firmware needs mpy-cross: pip install -e \".[board]\"") from None
        manifest = os.path.join(root, board.build + "-manifest.py")
        with open(manifest, "w") as f:      # MicroPython's manifest language (tools/makemanifest.py)
            f.write("".join("package(%r, base_path=%r)\n" % (pkg, REPO) for pkg in board.frozen))
        mpy_cross.fix_perms()
        env = dict(os.environ, MICROPY_MPYCROSS=mpy_cross.mpy_cross)    # the mpy-cross of the ROMFS, not a build
    cmd = ["make", "-C", os.path.join(root, "micropython", "ports", "qemu"), f"BOARD={board.board}",
           "FROZEN_MANIFEST=" + manifest, "MICROPY_MPYCROSS_DEPENDENCY=", f"BUILD={board.build}",
           f"-j{os.cpu_count() or 2}"]
    cmd += [a.replace("{ulab}", os.path.join(ulab, "code")) for a in board.make_args]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    if r.returncode != 0 or not os.path.exists(elf):
        tail = r.stdout.strip().splitlines()[-1:] or ["?"]
        raise M4Unavailable(f"building the {board.board} MicroPython failed: {tail[0]}")
    return elf


def _sources():
    """(path in the image, path here) of every firmware and harness source."""
    out = [("hil/__init__.py", None), ("hil/replay/__init__.py", None)]
    for top in ("mcu_twin", os.path.join("hil", "replay", "mpy")):
        for dp, dns, fs in os.walk(os.path.join(REPO, top)):
            dns[:] = sorted(d for d in dns if d != "__pycache__")
            for f in sorted(fs):
                if f.endswith(".py"):
                    p = os.path.join(dp, f)
                    out.append((os.path.relpath(p, REPO).replace(os.sep, "/"), p))
    return out


def romfs(files=None):
    """Path of the ROMFS image of ``files`` [(path in the image, path here or None: empty)] --
    default: this checkout's firmware and the replay harness (``_sources``) -- cached by their hash."""
    try:
        import mpy_cross
        from mpremote import romfs as rf
    except ImportError:
        raise M4Unavailable("the board's ROMFS needs mpy-cross and mpremote: pip install -e \".[board]\"") from None
    files = _sources() if files is None else files
    h = hashlib.sha256(getattr(mpy_cross, "__version__", "").encode())
    for rel, p in files:
        h.update(rel.encode())
        if p:
            with open(p, "rb") as f:
                h.update(f.read())
    path = os.path.join(cache_dir(), "romfs-%s.img" % h.hexdigest()[:16])
    if os.path.exists(path):
        return path
    from hil.replay.micropython import compile_mpy, mpy_cross_args
    with tempfile.TemporaryDirectory() as d:
        for rel, p in files:
            dst = os.path.join(d, rel)
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            if p and mpy_cross_args(p):          # inline assembler: compiled for the Cortex-M4F here
                with open(dst[:-3] + ".mpy", "wb") as f:
                    f.write(compile_mpy(p))
            elif p:
                shutil.copyfile(p, dst)
            else:
                open(dst, "w").close()
        with contextlib.redirect_stdout(io.StringIO()):
            img = rf.make_romfs(d, mpy_cross=True)
    os.makedirs(cache_dir(), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(img)
    os.replace(tmp, path)
    return path


def run(code, log_bytes=b"", timeout_s=3600.0, icount=True, board=M4, image=None, serials=()):
    """Run ``code`` (MicroPython source) on the emulated ``board`` with ``log_bytes`` at ``LOG_ADDR``
    (the M4 board's PSRAM) and the ROMFS ``image`` (default: ``romfs()``); ``serials``: QEMU
    ``-serial`` backends of the UARTs after the first (the REPL's).  Returns the lines it printed.
    A traceback raises ``M4Error``."""
    if len(log_bytes) > MAX_LOG:
        raise M4Unavailable(f"the port traffic ({len(log_bytes) / 1e6:.1f} MB) exceeds the board's "
                            f"{MAX_LOG / 1e6:.0f} MB for it: replay a shorter run")
    if log_bytes and not board.psram:
        raise ValueError("a port log needs the M4 board's PSRAM")
    elf = firmware(board=board)
    img = image or romfs()
    with tempfile.TemporaryDirectory() as d:
        cmd = ["qemu-system-arm", "-machine", board.machine, "-nographic", "-monitor", "null", "-semihosting",
               "-serial", "stdio"]
        for sb in serials:
            cmd += ["-serial", sb]
        cmd += ["-kernel", elf, "-device", f"loader,file={img},addr={board.romfs_addr:#x},force-raw=on"]
        if board.psram:
            lp = os.path.join(d, "log.bin")
            with open(lp, "wb") as f:
                f.write(bytes(log_bytes) or b"\0")
            cmd += ["-device", f"loader,file={lp},addr={LOG_ADDR:#x},force-raw=on"]
        if icount:
            cmd += ["-icount", "shift=0"]
        p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0)
        buf = bytearray()               # QEMU's output read but not yet consumed
        try:
            _read_until(p, buf, b">>> ")
            p.stdin.write(b"\x01")
            _read_until(p, buf, b"raw REPL; CTRL-B to exit\r\n>")
            p.stdin.write(code.encode() + b"\x04")
            _read_until(p, buf, b"OK")
            out = _read_until(p, buf, b"\x04")[:-1]
            err = _read_until(p, buf, b"\x04")[:-1]
        finally:
            p.kill()
            p.wait()
    lines = out.decode(errors="replace").replace("\r\n", "\n").splitlines()
    if err.strip():
        tb = err.decode(errors="replace").strip().splitlines()
        where = [ln.strip() for ln in tb if ln.strip().startswith("File ")]
        e = M4Error(tb[-1] + (" (" + where[-1] + ")" if where else ""))
        e.lines = lines                 # what it printed before
        raise e
    return lines


def _read_until(p, buf, token):
    """Bytes up to and including ``token`` from QEMU's stdout; ``buf`` holds what was read after it,
    for the next call."""
    while True:
        k = buf.find(token)
        if k >= 0:
            out = bytes(buf[:k + len(token)])
            del buf[:k + len(token)]
            return out
        c = os.read(p.stdout.fileno(), 65536)
        if not c:
            raise M4Error("QEMU ended: " + bytes(buf[-200:]).decode(errors="replace"))
        buf += c
