"""Device models against independent oracles: pynmea2, pyubx2, the scalar encoders, hand frames."""
import struct

import numpy as np
import pynmea2
import pytest
from pyubx2 import UBXReader

from hil.world import scenarios
from hil.world import sensors
from hil.world.clock import NS_PER_MS, NS_PER_S, SimClock
from hil.world.devices.dsp3100 import encode_frames
from hil.world.devices.hmr2300 import Hmr2300
from hil.world.streams import read_stream
from hil.world.world import World
from hil.world.wires import UartLine
from mcu_twin.drivers import ads1282 as adsp, dsp3100, hmr2300, neo6, ubx
from mcu_twin.dsp import sem


# ------------------------------------------------------------------ DSP-3100
def test_gyro_frames_match_scalar_encoder_and_hand_frame():
    counts = [0, 1, -1, 0x7FFFFF, -0x800000, 123456, -98765]
    fr = encode_frames(counts, dsp3100.STATUS_VALID)
    for c, row in zip(counts, fr):
        b = bytearray(5)
        dsp3100.encode_into(b, 0, c, dsp3100.STATUS_VALID)
        assert bytes(row) == bytes(b)
        assert dsp3100.decode_count(b[0], b[1], b[2]) == c
    # hand-computed: -1 -> FF FF FF, status 01, checksum (0xFF - 766) & 0xFF = -511 mod 256 = 0x01
    assert bytes(fr[2]) == bytes([0xFF, 0xFF, 0xFF, 0x01, 0x01])


def test_world_gyro_stream_rates_and_content(tmp_path):
    from tools import simulate
    sc = scenarios.get("ideal")
    s = simulate.run(sc, 5.0, 7, str(tmp_path), noise=False, progress=False)
    for i, ax in enumerate("xyz"):
        data, idx = read_stream(str(tmp_path / "streams"), "gyro_" + ax)
        rate = s["gyro_rates_hz"][i]
        assert 980 <= rate <= 1020
        n = len(idx)
        assert abs(n - 5.0 * rate) <= 6                       # first frame within 5 ms of power-up
        assert idx["t_ns"][0] <= 6 * NS_PER_MS
        per = np.diff(idx["t_ns"])
        assert np.all(np.abs(per - NS_PER_S / rate) <= 1)     # own clock, integer ns rounding
        fr = np.frombuffer(data, np.uint8).reshape(-1, 5)
        ck = (0xFF - fr[:, :4].astype(int).sum(1)) & 0xFF
        assert np.all(ck == fr[:, 4]) and np.all(fr[:, 3] == 1)
        # static level unit at yaw 130.5: raw counts = inverse SEM of the body-frame Earth rate
        v = (fr[:, 0].astype(np.int64) << 16) | (fr[:, 1].astype(np.int64) << 8) | fr[:, 2]
        v = np.where(v & 0x800000, v - 0x1000000, v)
        lat, psi = np.radians(sc.lat0_deg), np.radians(sc.yaw0_deg)
        w_n = 7.292115e-5 * np.array([np.cos(lat), 0.0, -np.sin(lat)])
        w_b = np.degrees([w_n[0] * np.cos(psi), -w_n[0] * np.sin(psi), w_n[2]])
        expect = sensors.sem_inverse(sem.THESIS_GYRO, w_b[None, :])[0, i] / dsp3100.LSB_DPS
        assert np.all(np.abs(v - expect) <= 0.5 + 1e-6)       # quantised to the nearest LSB, no noise
    # three gyros are not synchronised
    t0 = [read_stream(str(tmp_path / "streams"), "gyro_" + a)[1]["t_ns"][0] for a in "xyz"]
    assert len(set(t0)) == 3


def test_gyro_checksum_fault_injects_bad_frames(tmp_path):
    from tools import simulate
    sc = scenarios.get("faults")
    s = simulate.run(sc, 3.0, 1, str(tmp_path), progress=False)
    data, _ = read_stream(str(tmp_path / "streams"), "gyro_x")
    fr = np.frombuffer(data, np.uint8).reshape(-1, 5)
    bad = int(np.sum(((0xFF - fr[:, :4].astype(int).sum(1)) & 0xFF) != fr[:, 4]))
    assert bad == s["gyro_bad_frames"][0] and bad > 0


def test_a_planned_series_waits_in_turn_and_is_delivered_at_idle_line_times():
    """plan_series/queue_series: bursts closer than their own length go out back to back; each
    reaches the receiver one character time after its last stop bit, in order; the recorder gets
    the start times."""
    clock = SimClock()
    line = UartLine(clock, 230400, 11)
    char = 11 * NS_PER_S / 230400                  # 47.7 us per character
    got, rec = [], []

    class Rec:
        def write_many(self, t, blob, lens, flags):
            rec.append((list(t), bytes(blob), list(lens)))
    line.recorders.append(Rec())
    line.connect(lambda t, d: got.append((clock.now_ns, t, d)))
    t = [1_000_000, 1_100_000, 1_200_000, 5_000_000]   # the 2nd and 3rd start before the 1st has ended
    blob = bytes(range(20))
    plan = line.plan_series(t, 5)
    dur = int(round(5 * char))
    assert list(plan[0]) == [t[0], t[0] + dur, t[0] + 2 * dur, t[3]]
    line.queue_series(plan, blob, 5)
    clock.run_until(10_000_000)
    idle = [s + dur + int(round(char)) for s in plan[0]]
    assert got == [(i, i, blob[5 * k:5 * k + 5]) for k, i in enumerate(idle)]
    assert rec == [(list(plan[0]), blob, [5] * 4)] and line.bytes_sent == 20
    assert line.busy_until_ns == t[3] + dur


# ------------------------------------------------------------------ ADS1282
@pytest.fixture
def adc_world():
    w = World(scenarios.get("ideal"), seed=3, noise=False)
    w.run(1.0)
    return w


def test_ads1282_reset_registers_and_config(adc_world):
    adc = adc_world.adcs[0]
    t = adc_world.clock.now_ns
    adc.transfer(t, bytes([adsp.CMD_SDATAC]))
    rx = adc.transfer(t, bytes([adsp.CMD_RREG | 0, adsp.NUM_REGS - 1]) + bytes(adsp.NUM_REGS))
    regs = list(rx[2:])
    assert regs[0] & adsp.ID_RESET_MASK == 0 and regs[1:] == list(adsp.RESET_VALUES[1:])
    adc.transfer(t, bytes([adsp.CMD_WREG | adsp.REG_CONFIG0, 0, adsp.CONFIG0_RUN]))
    rx = adc.transfer(t, bytes([adsp.CMD_RREG | adsp.REG_CONFIG0, 1, 0, 0]))
    assert list(rx[2:]) == [adsp.CONFIG0_RUN, adsp.CONFIG1_CH1]
    # register access is ignored in RDATAC mode
    adc.transfer(t, bytes([adsp.CMD_RDATAC]))
    adc.transfer(t, bytes([adsp.CMD_WREG | adsp.REG_HPF0, 0, 0x99]))
    adc.transfer(t, bytes([adsp.CMD_SDATAC]))
    assert adc.transfer(t, bytes([adsp.CMD_RREG | adsp.REG_HPF0, 0, 0]))[2] == 0x32
    # RESET command restores defaults
    adc.transfer(t, bytes([adsp.CMD_RESET]))
    adc.transfer(t, bytes([adsp.CMD_SDATAC]))
    assert adc.transfer(t, bytes([adsp.CMD_RREG | adsp.REG_CONFIG0, 0, 0]))[2] == 0x52
    # RESET pin: too short a pulse does nothing, >= 2 fCLK periods resets
    adc.transfer(t, bytes([adsp.CMD_WREG | adsp.REG_CONFIG0, 0, adsp.CONFIG0_RUN]))
    adc.reset_pulse(t, t + 200)
    assert adc.transfer(t, bytes([adsp.CMD_RREG | adsp.REG_CONFIG0, 0, 0]))[2] == adsp.CONFIG0_RUN
    adc.reset_pulse(t, t + 600)
    adc.transfer(t, bytes([adsp.CMD_SDATAC]))
    assert adc.transfer(t, bytes([adsp.CMD_RREG | adsp.REG_CONFIG0, 0, 0]))[2] == 0x52


def test_ads1282_rdata_drdy_and_scaling(adc_world):
    w = adc_world
    got = []
    for adc in w.adcs:
        adc.drdy_cb = lambda axis: got.append((axis, w.clock.now_ns))
    t = w.clock.now_ns
    for adc in w.adcs:
        adc.transfer(t, bytes([adsp.CMD_SDATAC]))
        adc.transfer(t, bytes([adsp.CMD_RDATA]))
    w.clock.run_until(t + 200_000)
    assert [a for a, _ in got] == [0, 1, 2]
    assert len({tt for _, tt in got}) == 1 and 0 < got[0][1] - t <= 125_000      # same instant, next conversion
    words = [adsp.decode_word(*w.adcs[i].transfer(got[0][1], bytes(4))) for i in range(3)]
    acc_g = [x * adsp.HSCA_Z for x in words]
    # level and static: z reads about -1 g through the inverse SEM and a temperature drift of a few mg
    assert abs(acc_g[2] - (-1.0 / 0.934953 + 0.091908)) < 0.06
    assert abs(acc_g[0] - 0.091199) < 0.06


def test_ads1282_mux_settling_and_temperature(adc_world):
    w = adc_world
    adc = w.adcs[1]
    t = w.clock.now_ns
    adc.transfer(t, bytes([adsp.CMD_SDATAC]))
    adc.transfer(t, bytes([adsp.CMD_WREG | adsp.REG_CONFIG1, 0, adsp.CONFIG1_CH2]))
    n = adc.latest_conversion(t)
    early = adc.value_at(n + 10)
    settled = adc.value_at(n + 1 + adsp.SETTLE_CONVERSIONS)
    temp_c = settled * adsp.HSCA_T - adsp.KELVIN_OFFSET
    assert 20.0 < temp_c < 45.0
    assert abs(early - settled) > 1000          # a read before 64 conversions is a blend of the two inputs
    assert adc.code(n + 5, 2) == pytest.approx(settled, abs=3000)


def test_the_drdy_word_is_the_output_code_of_its_conversion():
    """The DRDY edge's word (its settled read is written out inline) is value_at's: with noise (so
    that neighbouring conversions differ), on both inputs, before, across and after the settling,
    and past the prepared conversions (the last one held)."""
    w = World(scenarios.get("ideal"), seed=3)
    w.run(1.0)
    adc = w.adcs[2]
    adc.drdy_cb = lambda axis: None
    t = w.clock.now_ns - 50 * NS_PER_MS         # the conversions from there on are all prepared
    n = adc.latest_conversion(t)
    adc.transfer(t, bytes([adsp.CMD_SDATAC]))
    checked = set()
    for config1 in (adsp.CONFIG1_CH2, adsp.CONFIG1_CH1):
        adc.transfer(t, bytes([adsp.CMD_WREG | adsp.REG_CONFIG1, 0, config1]))
        for m in list(range(n - 2, n + 2 * adsp.SETTLE_CONVERSIONS)) + [n + 10**9]:
            adc._drdy_fall(m)
            assert adc.out == (adc.value_at(m) & 0xFFFFFFFF).to_bytes(4, "big"), (config1, m)
            checked.add(adc.out)
    assert len(checked) > 40        # the words differ (the noise is held over groups of 8 conversions)


def test_ads1282_dead_and_stopping():
    sc = scenarios.get("ideal")
    sc.faults.dead_adc = 0
    sc.faults.adc_stops_axis, sc.faults.adc_stops_at_s = 2, 0.5
    w = World(sc, seed=1, noise=False)
    w.run(1.0)
    t = w.clock.now_ns
    assert w.adcs[0].transfer(t, bytes([adsp.CMD_RREG, 0, 0])) == b"\xff\xff\xff"
    assert w.adcs[2].transfer(t, bytes([adsp.CMD_RREG, 0, 0])) == b"\xff\xff\xff"
    assert w.adcs[2].answering(int(0.4 * NS_PER_S)) and not w.adcs[2].answering(t)
    assert w.adcs[1].transfer(t, bytes([adsp.CMD_SDATAC, adsp.CMD_RREG | 1, 0, 0]))[3] == 0x52


# ------------------------------------------------------------------ HMR-2300
def test_hmr2300_configuration_replies_and_binary_samples():
    clock = SimClock()
    tx = UartLine(clock, hmr2300.BAUD, 10)
    rx = UartLine(clock, hmr2300.BAUD, 10)
    got = []
    tx.connect(lambda t, d: got.append((t, d)))
    dev = Hmr2300(clock, tx, lambda t: (100, -200, 0x0D0D))
    rx.connect(dev.receive)
    t = 0
    replies = []
    for cmd, reply in hmr2300.CONFIG_SEQUENCE:
        clock.run_until(t)
        n0 = len(dev.replies)
        rx.send(t, cmd)
        clock.run_until(t + 40 * NS_PER_MS)
        replies.append(dev.replies[n0:])
        assert dev.replies[n0:] == ([reply] if reply else []), cmd
        t += 50 * NS_PER_MS
    clock.run_until(t + NS_PER_S)
    samples = [d for tt, d in got if tt > t]
    assert 99 <= len(samples) <= 101                             # 100 Hz
    assert samples[0] == struct.pack(">hhh", 100, -200, 0x0D0D) + b"\r"   # data bytes may be 0x0D
    times = [tt for tt, d in got if tt > t]
    assert abs(np.median(np.diff(times)) - 10 * NS_PER_MS) < 1000
    # a wrong command gets '?', ESC stops the stream
    rx.send(clock.now_ns, b"*99R=77\r")
    clock.run_until(clock.now_ns + 20 * NS_PER_MS)
    assert dev.replies[-1] == b"?\r"
    rx.send(clock.now_ns, b"\x1b\r")
    clock.run_until(clock.now_ns + 20 * NS_PER_MS)
    n = len(got)
    clock.run_until(clock.now_ns + NS_PER_S)
    assert len(got) == n


# ------------------------------------------------------------------ NEO-6
def test_ubx_config_messages_equal_thesis_bytes_and_parse_in_pyubx2():
    prt = bytes.fromhex("B5 62 06 00 14 00 01 00 00 00 D0 08 00 00 00 C2 01 00 07 00 03 00 00 00 00 00 C0 7E")
    rate = bytes.fromhex("B5 62 06 08 06 00 C8 00 01 00 01 00 DE 6A")
    assert neo6.CFG_PRT_115200 == prt and neo6.CFG_RATE_200MS == rate
    m = UBXReader.parse(prt)
    assert m.identity == "CFG-PRT" and m.baudRate == 115200
    m = UBXReader.parse(rate)
    assert m.identity == "CFG-RATE" and m.measRate == 200
    ack = UBXReader.parse(ubx.ack(6, 0, True))
    assert ack.identity == "ACK-ACK" and ack.clsID == 6 and ack.msgID == 0
    assert UBXReader.parse(ubx.ack(6, 8, False)).identity == "ACK-NAK"


def _split_ubx(data):
    out, i = [], 0
    while True:
        i = data.find(b"\xb5\x62", i)
        if i < 0 or i + 8 > len(data):
            return out
        n = data[i + 4] | (data[i + 5] << 8)
        out.append(data[i:i + 8 + n])
        i += 8 + n


def test_gps_baud_detection_ack_and_nmea(tmp_path):
    from tools import simulate
    sc = scenarios.get("ideal")
    sc.override("gps.remembered_baud", 38400)
    s = simulate.run(sc, 8.0, 2, str(tmp_path), progress=False)
    data, idx = read_stream(str(tmp_path / "streams"), "gps")
    assert s["gps_baud_final"] == 115200
    # ACK-ACK for CFG-PRT at the remembered 38400, then the module switched; CFG-RATE acked at 115200
    acks = [(int(r["flags"]), UBXReader.parse(f).identity, UBXReader.parse(f).msgID)
            for r in idx for f in _split_ubx(data[r["offset"]:r["offset"] + r["length"]])]
    assert (38400, "ACK-ACK", 0) in acks and (115200, "ACK-ACK", 8) in acks
    # after configuration: 5 Hz GGA/RMC/VTG at 115200, all parse in pynmea2 with valid checksums
    late = idx[(idx["t_ns"] > 4 * NS_PER_S) & (idx["flags"] == 115200)]
    assert abs(len(late) - 5 * (8.0 - 4.0)) <= 2
    text = b"".join(data[r["offset"]:r["offset"] + r["length"]] for r in late).decode()
    msgs = [pynmea2.parse(line, check=True) for line in text.split("\r\n") if line]
    kinds = [m.sentence_type for m in msgs]
    assert kinds[:3] == ["GGA", "RMC", "VTG"] and kinds.count("GGA") == len(late)
    gga = [m for m in msgs if m.sentence_type == "GGA"]
    assert all(abs(m.latitude - 50.087) < 1e-3 and abs(m.longitude - 14.421) < 1e-3 for m in gga)
    assert all(m.gps_qual == 1 for m in gga)
    # epochs on 200 ms boundaries + 60 ms latency
    assert all((int(t) - 60 * NS_PER_MS) % (200 * NS_PER_MS) == 0 for t in late["t_ns"])


def test_gps_outage_and_nmea_noise(tmp_path):
    from tools import simulate
    sc = scenarios.get("ideal")
    sc.override("gps.outages", [[3.0, 2.0]])
    sc.override("gps.nmea_error_rate", 0.2)
    simulate.run(sc, 8.0, 2, str(tmp_path), progress=False)
    data, idx = read_stream(str(tmp_path / "streams"), "gps")
    late = idx[(idx["t_ns"] > 2 * NS_PER_S) & (idx["flags"] == 115200)]
    bad = void = good = 0
    for r in late:
        for line in data[r["offset"]:r["offset"] + r["length"]].decode(errors="replace").split("\r\n"):
            if not line:
                continue
            try:
                m = pynmea2.parse(line, check=True)
            except pynmea2.ParseError:
                bad += 1
                continue
            if m.sentence_type == "GGA":
                t = r["t_ns"] / NS_PER_S
                if 3.1 < t < 5.0:
                    void += m.gps_qual == 0
                else:
                    good += m.gps_qual == 1
    assert bad > 0 and void >= 8 and good >= 10


def test_device_wrong_baud_gets_garbage_and_no_ack():
    sc = scenarios.get("ideal")
    w = World(sc, seed=1, noise=False)
    w.gps_rx.set_baud(19200)                       # module remembers 9600
    w.gps_rx.send(0, neo6.CFG_PRT_115200)
    w.run(0.5)
    assert w.gps.acks == 0 and w.gps.baud == 9600
    w.gps_rx.set_baud(9600)
    w.gps_rx.send(w.clock.now_ns, ubx.cfg_rate(1000)[:-1] + b"\x00")  # bad checksum: ignored
    w.gps_rx.send(w.clock.now_ns, ubx.ubx_frame(6, 0x01, b"\x01\x02\x03"))  # CFG-MSG: NAK
    w.run(1.0)
    assert w.gps.acks == 0 and w.gps.naks == 1


def test_recorded_adc_streams_show_dead_and_stopping_adcs(tmp_path):
    from tools import simulate
    sc = scenarios.get("ideal")
    sc.override("faults.dead_adc", 0)
    sc.override("faults.adc_stops_axis", 2)
    sc.override("faults.adc_stops_at_s", 1.0)
    simulate.run(sc, 2.5, 1, str(tmp_path), progress=False)
    d = str(tmp_path / "streams")
    assert len(read_stream(d, "adc_x")[1]) == 0
    y, z = read_stream(d, "adc_y")[1], read_stream(d, "adc_z")[1]
    assert abs(len(y) - 2503) <= 3 and np.sum(y["flags"] == 2) == 3          # 1 kHz ch1 + temperature at 0, 1, 2 s
    assert z["t_ns"].max() < NS_PER_S and abs(len(z) - 1001) <= 3
