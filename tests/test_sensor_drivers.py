"""Firmware drivers (mcu_twin) against the hil device models and hand-made frames."""
import struct

import numpy as np
import pytest

from hil.world import scenarios
from hil.world.clock import NS_PER_MS
from hil.rigs.ports import SimUart
from hil.world.world import World
from hil.rigs.ports import SimResetPin, SimSpi
from mcu_twin.drivers import ads1282, dsp3100, hmr2300, neo6, ubx


def test_gyro_parser_frames_checksums_and_junk():
    p = dsp3100.GyroParser()
    b = bytearray(10)
    dsp3100.encode_into(b, 0, -4194, 1)
    dsp3100.encode_into(b, 5, 123, 1)
    p.on_burst(b, 5)
    assert p.new and p.count == -4194 and p.count * dsp3100.LSB_DPS == pytest.approx(-4194 * 2.384e-5)
    p.on_burst(b, 10)                                 # two frames joined by a missed idle
    assert p.count == 123 and p.good == 3
    bad = bytearray(b[:5])
    bad[4] ^= 1
    p.on_burst(bad, 5)
    p.on_burst(b, 7)                                  # 1.4 frames: junk, not mixed
    inv = bytearray(5)
    dsp3100.encode_into(inv, 0, 99, 0)
    p.on_burst(inv, 5)
    assert (p.good, p.bad_checksum, p.bad_length, p.invalid, p.count) == (3, 1, 1, 1, 123)


def test_gyro_parser_on_the_world_with_checksum_faults():
    sc = scenarios.get("ideal")
    sc.faults.gyro_checksum_error_rate = 0.01
    w = World(sc, seed=4, noise=False, gyro_mode="deliver")
    parsers = [dsp3100.GyroParser() for _ in range(3)]
    for line, p in zip(w.gyro_lines, parsers):
        line.connect(lambda t, data, p=p: p.on_burst(data, len(data)))
    w.run(2.0)
    for g, p in zip(w.gyros, parsers):
        # every frame sent arrives (but one still on the wire when the run ends), none is merged or split
        assert g.frames_sent - 1 <= p.good + p.bad_checksum <= g.frames_sent
        assert p.bad_checksum == g.bad_frames_sent > 0 and p.bad_length == 0


def _world(seed, over):
    """The drive scenario with dotted-name overrides, random errors off."""
    sc = scenarios.get("ideal")
    for k, v in over.items():
        sc.override(k, v)
    return World(sc, seed=seed, noise=False)


def _uart_driver(w, tx_line, rx_line, baud, make, main=None):
    """A driver on a SimUart, polled every simulated millisecond (and ``main(drv)``, the rest of a
    main loop's pass)."""
    uart = SimUart(w.clock, tx_line, rx_line, baud)
    drv = make(uart)
    uart.on_rx(drv.on_burst)
    if main is None:
        w.clock.every(NS_PER_MS, lambda t: drv.poll(t // NS_PER_MS))
    else:
        w.clock.every(NS_PER_MS, lambda t: (drv.poll(t // NS_PER_MS), main(drv)))
    return drv


def _mag_rig(**over):
    w = _world(2, over)
    return w, _uart_driver(w, w.mag_rx, w.mag_tx, hmr2300.BAUD, hmr2300.Hmr2300Driver)


def test_hmr2300_driver_configures_the_device_and_decodes_samples():
    w, drv = _mag_rig()
    w.run(3.0)
    assert drv.state == hmr2300.ST_RUNNING and drv.retries == 0
    assert w.mag.binary and w.mag.continuous and w.mag.rate == 100 and w.mag.avg and w.mag.sr_auto
    assert 180 <= drv.samples <= 300 and drv.junk <= 2          # 100 Hz once configured
    ref = w.mag_model.counts(3.0, w.chunk.c_nb[-1])
    assert np.allclose(list(drv.mag_mgauss), [c / 15.0 for c in ref], atol=0.2)


def test_hmr2300_driver_retries_then_fails_on_a_mute_device():
    w, drv = _mag_rig()
    w.mag_tx.receivers.clear()                 # replies never reach the MCU
    w.run(2.0)
    assert drv.state == hmr2300.ST_FAILED and drv.retries == hmr2300.MAX_TRIES


def test_hmr2300_driver_takes_late_replies_and_keeps_a_reply_once_seen():
    """A host in the loop answers late (250 ms here) and a retried command's reply comes twice:
    the driver still configures the device, without failing it."""
    class LateDevice:
        def __init__(self):
            self.pending = []          # (due ms, reply)
            self.written = []

        def write(self, b):
            self.written.append(bytes(b))
            for cmd, reply in hmr2300.CONFIG_SEQUENCE:
                if bytes(b) == cmd and reply is not None:
                    self.pending.append((now[0] + 250, reply))

        def on_rx(self, cb):
            pass
    now = [0]
    dev = LateDevice()
    drv = hmr2300.Hmr2300Driver(dev)
    for t in range(0, 5000):
        now[0] = t
        for due, reply in [p for p in dev.pending if p[0] <= t]:
            dev.pending.remove((due, reply))
            drv.on_burst(reply, len(reply))
            stale = reply[:-1] + b"?"             # a burst of the same length, not the reply, after it
            drv.on_burst(stale, len(stale))
        drv.poll(t)
    assert drv.state == hmr2300.ST_RUNNING and drv.retries == 0, (drv.state, drv.retries)
    assert dev.written[-1] == b"*99C\r"


def test_hmr2300_samples_with_cr_data_bytes():
    class U:
        def write(self, b):
            pass
    drv = hmr2300.Hmr2300Driver(U())
    drv.state = hmr2300.ST_RUNNING
    s = struct.pack(">hhh", 0x0D0D, -15000, 0x0D00) + b"\r"
    drv.on_burst(s + s, 14)
    assert drv.samples == 2 and list(drv.mag_mgauss) == pytest.approx([0x0D0D / 15, -1000.0, 0x0D00 / 15])
    drv.on_burst(b"OK\r", 3)
    drv.on_burst(s[:6] + b"\n", 7)
    assert drv.junk == 2 and drv.samples == 2


def test_drivers_run_in_micropython(micropython):
    out = micropython.exec(
        "from mcu_twin.drivers import dsp3100, hmr2300\np = dsp3100.GyroParser()\nb = bytearray(5)\n"
        "dsp3100.encode_into(b, 0, -77, 1)\np.on_burst(b, 5)\n"
        "class U:\n    def write(self, b):\n        self.last = bytes(b)\n"
        "u = U()\nd = hmr2300.Hmr2300Driver(u)\nfor t in range(0, 200, 5):\n    d.poll(t)\n"
        "d.on_burst(b'BINARY ON\\r', 10)\nfor t in range(200, 400, 5):\n    d.poll(t)\n"
        "print(p.count, d._step, u.last)")
    assert out.split()[:2] == ["-77", "3"] and "99TN" in out


# ------------------------------------------------------------------ NEO-6


def _gps_rig(**over):
    w = _world(5, over)
    # the NMEA sentences' parse, a slice a millisecond (the JSD: one in each tick without a CAN cycle)
    return w, _uart_driver(w, w.gps_rx, w.gps_tx, neo6.FACTORY_BAUD, neo6.Neo6Driver, lambda d: d.nmea.work())


@pytest.mark.parametrize("stored", [9600, 38400, 115200, 4800])
def test_neo6_driver_finds_the_stored_baud_and_configures_5hz(stored):
    w, drv = _gps_rig(**{"gps.remembered_baud": stored})
    w.run(6.0)
    assert drv.state == neo6.G_RUNNING and drv.baud_found == stored
    assert w.gps.baud == 115200 and w.gps.meas_ms == 200
    n0 = drv.nmea.good
    w.run(8.0)                                         # continue: 2 s more at 5 Hz, 3 sentences each
    p = drv.nmea
    assert 27 <= p.good - n0 <= 33 and p.bad_checksum == 0
    assert p.quality == 1 and abs(p.lat_deg - 50.087) < 0.01 and abs(p.lon_deg - 14.421) < 0.01


def test_neo6_driver_fails_when_nothing_answers():
    w, drv = _gps_rig()
    w.gps_tx.receivers.clear()
    w.run(3 * 6 * 0.3 + 1.0)
    assert drv.state == neo6.G_FAILED


def test_ubx_ack_parser_against_pyubx2_frames():
    from pyubx2 import UBXMessage
    p = ubx.UbxAckParser()
    for b in UBXMessage("ACK", "ACK-ACK", 0, clsID=6, msgID=8).serialize():
        p.byte(b)
    assert p.acked == 0x0608
    for b in UBXMessage("ACK", "ACK-NAK", 0, clsID=6, msgID=0).serialize():
        p.byte(b)
    assert p.naked == 0x0600
    bad = bytearray(ubx.ack(6, 1, True))
    bad[-1] ^= 0xFF
    for b in bad:
        p.byte(b)
    assert p.acked == 0x0608 and p.bad == 1


# ------------------------------------------------------------------ ADS1282


def _adc_rig(**over):
    w = _world(6, over)
    bank = ads1282.Ads1282Bank(SimSpi(w.clock, w.adcs), SimResetPin(w.clock, w.adcs))
    for adc in w.adcs:
        adc.drdy_cb = bank.on_drdy
    log = []

    def tick(t_ns):
        bank.tick(t_ns // 1000)
        if bank.acc_new:
            log.append((t_ns, bank.acc_new, list(bank.acc_count)))
            bank.acc_new = 0
    w.clock.every(NS_PER_MS, tick)
    return w, bank, log


def test_ads1282_bank_starts_configures_and_reads():
    w, bank, log = _adc_rig()
    w.run(3.0)
    assert bank.state == ads1282.S_RUN and bank.failed == 0 and bank.reinits == 0
    assert all(a.regs[ads1282.REG_CONFIG0] == ads1282.CONFIG0_RUN for a in w.adcs)
    # 1 kHz reads but for the temperature windows (2 x 8 ms a second)
    assert 2700 <= len(log) <= 2990
    g = [c * ads1282.HSCA_Z for c in log[-1][2]]
    assert abs(g[2] - (-1.0 / 0.934953 + 0.091908)) < 0.06 and abs(g[0] - 0.091199) < 0.06
    # temperature once a second, settled (not a blend): 25..40 degC
    assert bank.temp_new == 0b111
    temps = [c * ads1282.HSCA_T - ads1282.KELVIN_OFFSET for c in bank.temp_count]
    assert all(20.0 < t < 40.5 for t in temps)
    # no read is a blend of channels: every acceleration sample is within 0.01 g of the last one
    z = np.array([e[2][2] for e in log]) * ads1282.HSCA_Z
    assert np.abs(np.diff(z)).max() < 0.01


def test_ads1282_dead_adc_is_reported_and_the_others_flow():
    w, bank, log = _adc_rig(**{"faults.dead_adc": 1})
    w.run(2.0)
    assert bank.state == ads1282.S_RUN and bank.failed == 0b010 and bank.tries[1] == ads1282.MAX_TRIES
    late = [m for t, m, _ in log if t > 1.5e9]
    assert late and all(m == 0b101 for m in late)


def test_ads1282_stopping_adc_triggers_reinit_within_32ms():
    w, bank, log = _adc_rig(**{"faults.adc_stops_axis": 2, "faults.adc_stops_at_s": 1.5})
    reinit_t = []
    orig = bank.reinit

    def spy():
        reinit_t.append(w.clock.now_ns)
        orig()
    bank.reinit = spy
    w.run(3.0)
    assert reinit_t and 0 < reinit_t[0] - 1.5e9 <= 33 * NS_PER_MS
    assert bank.failed == 0b100 and bank.state == ads1282.S_RUN
    late = [m for t, m, _ in log if t > 2.5e9]
    assert late and all(m == 0b011 for m in late)


def test_ads1282_bank_start_up_in_micropython(micropython):
    """The bank's start-up under MicroPython against a scripted SPI answering datasheet registers."""
    out = micropython.exec(
        "from mcu_twin.drivers import ads1282 as a\n"
        "class Spi:\n"
        "    def __init__(self):\n        self.reset()\n"
        "    def reset(self):\n        self.regs = [list(a.RESET_VALUES) for _ in range(3)]\n        self.regs[2][3] = 0x99\n"
        "    def transfer(self, cs, tx, rx, n):\n"
        "        c = tx[0]\n"
        "        if c & 0xE0 == a.CMD_RREG:\n"
        "            for k in range((tx[1] & 31) + 1):\n                rx[2 + k] = self.regs[cs][(c & 31) + k]\n"
        "        elif c & 0xE0 == a.CMD_WREG:\n"
        "            for k in range((tx[1] & 31) + 1):\n                self.regs[cs][(c & 31) + k] = tx[2 + k]\n"
        "class Pin:\n    def value(self, v=None):\n        if v == 0:\n            s.reset()\n        return 1\n"
        "s = Spi()\nb = a.Ads1282Bank(s, Pin())\n"
        "for t in range(40):\n    b.poll(t * 1000)\n"
        "print(b.state, b.failed, s.regs[0][1], list(b.tries))")
    assert out.split() == [str(ads1282.S_RUN), "4", str(ads1282.CONFIG0_RUN), "[0,", "0,", "5]"]
