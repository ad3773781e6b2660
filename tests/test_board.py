"""The board port (issue 17): the pins' timer and CAN settings, ``tgins board deploy`` (what it copies,
``--mpy``, ``--dry-run``, one-line errors) and both units booting from their deploy on QEMU's
emulated STM32F405 (float32), their ports bound to its peripherals through ``boards.stm32f4``."""
import os
import subprocess
import sys

import pytest

from mcu_twin.boards import pins
from tools import board, cli

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_timer_and_can_settings():
    assert pins.timer_divisors(1000) == (83, 999)               # TIM3 1 kHz from 84 MHz
    assert pins.timer_divisors(10000) == (83, 9999)             # TIM2 100 Hz
    assert pins.timer_divisors(1000, 1_000_000_000) == (999, 999)
    with pytest.raises(ValueError):
        pins.timer_divisors(1000, 84_500_000)                    # not whole MHz: the period would not be exact
    with pytest.raises(ValueError):
        pins.timer_divisors(70000)                               # > a 16-bit counter at 1 MHz
    assert pins.can_bit_rate() == pins.CAN_BAUD == 1_000_000
    used = [r[6] for r in pins.JSD_UARTS] + list(pins.ADC_CS) + list(pins.ADC_DRDY) + [pins.ADC_RESET] \
        + list(pins.JSD_CAN_PINS)
    assert len(used) == len(set(used)), "a JSD pin is used twice"


def test_deploy_lists_each_units_closure(capsys):
    jsd = [rel for rel, _, _ in board.files("jsd")]
    jn = [rel for rel, _, _ in board.files("jn")]
    assert jsd[0] == jn[0] == "main.py"
    assert "mcu_twin/boards/jsd_main.py" in jsd and "mcu_twin/units/jsd.py" in jsd and "mcu_twin/dsp/fir.py" in jsd
    assert not any(r.startswith("mcu_twin/nav/") for r in jsd)  # the JSD carries no navigation
    assert "mcu_twin/nav/ekf.py" in jn and "unit.json" in jn and "mcu_twin/units/jsd.py" not in jn
    for rel in jsd + jn:                                          # every package above a module goes too
        parts = rel.split("/")[:-1]
        for k in range(1, len(parts) + 1):
            assert "/".join(parts[:k]) + "/__init__.py" in (jsd if rel in jsd else jn), rel
    assert cli.main(["board", "deploy", "--unit", "jn", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "dry run: nothing copied" in out and "unit.json" in out and "main.py" in out


def test_deploy_mpy_is_real_mpy_cross_output(tmp_path):
    src = dict(board.stage("jsd", str(tmp_path / "py")))
    mpy = dict(board.stage("jsd", str(tmp_path / "mpy"), mpy=True))
    assert "mcu_twin/units/jsd.mpy" in mpy and "main.py" in mpy     # main.py stays source: MicroPython runs it so
    with open(tmp_path / "mpy" / "mcu_twin" / "units" / "jsd.mpy", "rb") as f:
        head = f.read(4)
    assert head[0] == ord("M") and head[1] == 6                 # .mpy version 6
    assert sum(mpy.values()) < 0.5 * sum(src.values())          # ~95 KB of flash file system on a pyboard


def test_deploy_errors_are_one_line(tmp_path, capsys):
    assert cli.main(["board", "deploy", "--unit", "jsd", "--unit-config", "x.json"]) == 2
    assert "JN's" in capsys.readouterr().err
    assert cli.main(["board", "deploy", "--unit", "jn", "--unit-config", str(tmp_path / "none.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert cli.main(["board"]) == 2
    shadow = tmp_path / "shadow" / "mpremote"                  # an mpremote that does not import
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError('not installed')\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "shadow"))
    r = subprocess.run([sys.executable, "-m", "tools.cli", "board", "deploy", "--unit", "jsd", "--port", "/dev/null"],
                       cwd=REPO, env=env, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "needs mpremote" in r.stderr, r.stderr


def test_deploy_reports_a_port_without_a_board(tmp_path):
    """mpremote really runs, on a pty nobody answers: its failure comes back as one line."""
    master, slave = os.openpty()
    name = os.ttyname(slave)
    env = dict(os.environ, PATH="/nonexistent")                 # mpremote as this Python's module, not from PATH
    try:
        r = subprocess.run([sys.executable, "-m", "tools.cli", "board", "deploy", "--unit", "jsd", "--port",
                            name], cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    finally:
        os.close(master)
        os.close(slave)
    assert r.returncode == 2 and "no MicroPython answered on " + name in r.stderr, (r.stdout, r.stderr)
    assert r.stderr.strip().count("\n") == 0


def test_jn_boots_on_the_emulated_stm32f405():
    r = board.qemu_check("jn", run_s=1.0)
    (n, psc, arr, updates, cnt), = r["timers"]
    assert (n, psc, arr) == (2, 999, 9999)                      # TIM2, 10 ms at QEMU's 1 GHz timer clock
    assert updates == cnt // (arr + 1) and 95 <= updates <= 100
    assert r["systick_left"] == 0                               # every 10 ms step was served
    assert any("$$;" in ln and "Waiting for data of sensors" in ln for ln in r["console"]), r["console"]
    assert r["heap_free"] > 16_000                              # in the STM32F405's 112 KiB heap, code included


def test_jsd_boots_syncs_and_sends_on_the_emulated_stm32f405():
    r = board.qemu_check("jsd", run_s=2.0)
    (n, psc, arr, updates, cnt), = r["timers"]
    assert (n, psc, arr) == (3, 999, 999)                       # TIM3 1 kHz
    assert r["synced"] and r["ticks"] == updates > 500          # the tick started at a gyro burst
    assert r["can_sent"] > 6 * 40                               # >= 6 frames per 10 ms cycle once all gyros are good
    assert r["adc_failed_mask"] == 7                            # nothing answers on QEMU's SPI bus: all three marked
    assert r["usart2_bytes"].startswith(b"\x1b\r*99P\r*99WE *99B\r")   # the HMR2300 set-up, on USART2
    assert min(r["gyro_good"]) > 0 and r["heap_free"] > 16_000


def test_deploy_removes_the_old_tree_on_a_real_micropython():
    """``RM_OLD`` in the WebAssembly MicroPython (a writable file system): the old tree goes, other
    files stay, and it does nothing where there is none; the copy commands name every top-level entry."""
    from hil.replay.micropython import MicroPython
    with MicroPython() as mp:
        mp.put_file("/d/mcu_twin/__init__.py", b"")
        mp.put_file("/d/mcu_twin/units/jsd.py", b"x = 1\n")
        mp.put_file("/d/mcu_twin/units/jsd.mpy", b"M")
        mp.put_file("/d/unit.json", b"{}")
        mp.exec("import os\nos.chdir('/d')\n")
        mp.exec(board.RM_OLD)
        assert mp.exec("print(sorted(os.listdir('/d')))").strip() == "['unit.json']"
        mp.exec(board.RM_OLD)                                   # again, with nothing to remove
    cmd = board.mpremote_commands("/dev/ttyACM0", ["main.py", "mcu_twin", "unit.json"])
    assert cmd[:3] == ["connect", "/dev/ttyACM0", "exec"] and cmd[-2:] == ["+", "reset"]
    joined = " ".join(cmd[4:])
    assert "+ fs cp -r mcu_twin : +" in joined and "fs cp main.py :main.py" in joined and "unit.json :unit.json" in joined
