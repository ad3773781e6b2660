"""The twin's NMEA receiver on real u-blox captures against gpsd's independent decodes (.chk),
on our own simulated NEO-6 output against pynmea2, and on damaged input."""
import json
import os

import pynmea2
import pytest
from hypothesis import given, settings, strategies as st

from hil.world.devices.neo6 import nmea
from mcu_twin.drivers.nmea import NEW_GGA, NEW_GLL, NEW_RMC, NEW_VTG, NmeaParser

GPSD = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "real", "gpsd")
LOGS = ["neo-m8n.log", "ublox-lea-5h.log", "nmea-fuzzy-cases.log"]


def _decode(name):
    """Our fixes, speeds, courses and altitudes from a capture, fed line by line."""
    p = NmeaParser()
    fixes, alts, rmc = [], set(), {}
    for line in open(os.path.join(GPSD, name), "rb"):
        if line.startswith(b"#"):
            continue
        p.feed(line)
        if (p.new & NEW_GGA and p.quality > 0) or (p.new & NEW_RMC and p.rmc_valid) or p.new & NEW_GLL:
            fixes.append((p.lat_deg, p.lon_deg))
        if p.new & NEW_GGA and p.quality > 0:
            alts.add(round(p.alt_msl_m, 4))
        if p.new & NEW_RMC and p.rmc_valid:
            rmc[round(p.utc_s, 2)] = (p.speed_mps, p.course_deg if p.course_ok else None)
        p.new = 0
    return p, fixes, alts, rmc


def _near(a, pts, tol=2e-9):
    return any(abs(a[0] - b[0]) <= tol and abs(a[1] - b[1]) <= tol for b in pts)


@pytest.mark.parametrize("name", LOGS)
def test_real_captures_match_gpsd(name):
    p, fixes, alts, rmc = _decode(name)
    tpv = [json.loads(line) for line in open(os.path.join(GPSD, name + ".chk")) if '"TPV"' in line]
    ref = [(t["lat"], t["lon"]) for t in tpv if "lat" in t]
    assert len(ref) >= 14
    # every position gpsd reports we decode too, to 2e-9 deg (0.2 mm; gpsd prints 9 decimals)
    assert all(_near(r, fixes) for r in ref), [r for r in ref if not _near(r, fixes)]
    # and we decode nothing gpsd does not know, but for one cycle gpsd never closed: the last one
    # of neo-m8n.log, the RMC just before the splice comment of ublox-lea-5h.log
    extra = {f for f in fixes if not _near(f, ref)}
    assert len(extra) <= 1, extra
    # speed and track per epoch, where the epoch had an RMC (elsewhere gpsd derives speed itself)
    matched = 0
    for t in tpv:
        if "time" not in t or "speed" not in t:
            continue
        hh, mm, ss = t["time"][11:23].split(":")
        key = round(int(hh) * 3600 + int(mm) * 60 + float(ss), 2)
        if key in rmc:
            matched += 1
            assert abs(rmc[key][0] - t["speed"]) <= 0.0006, t
            if "track" in t:
                assert abs(rmc[key][1] - t["track"]) <= 1e-4, t
    assert matched >= 10
    assert {round(t["altMSL"], 4) for t in tpv if "altMSL" in t} <= alts
    assert p.bad_checksum == 0 and p.malformed == 0          # real receivers send clean sentences


def test_simulated_sentences_decode_like_pynmea2():
    p = NmeaParser()
    for body in ("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,",
                 "GPRMC,101500.20,A,5005.21999,N,01425.26010,E,27.204,130.50,200515,,,A",
                 "GPVTG,130.50,T,,M,27.204,N,50.382,K,A"):
        s = nmea(body).decode()
        p.feed(s.encode())
        ref = pynmea2.parse(s.strip(), check=True)
        if ref.sentence_type in ("GGA", "RMC"):
            assert abs(p.lat_deg - ref.latitude) < 1e-12 and abs(p.lon_deg - ref.longitude) < 1e-12
    assert p.new == NEW_GGA | NEW_RMC | NEW_VTG
    assert p.alt_msl_m == 254.3 and p.geoid_sep_m == 45.0 and p.quality == 1 and p.num_sats == 9
    assert abs(p.speed_mps - 27.204 * 0.514444444444) < 1e-9 and p.course_deg == 130.5
    assert abs(p.utc_s - (10 * 3600 + 15 * 60 + 0.2)) < 1e-9


def test_outage_sentences_report_no_fix():
    p = NmeaParser()
    p.feed(nmea("GPGGA,101500.20,,,,,0,00,99.99,,,,,,") + nmea("GPRMC,101500.20,V,,,,,,,200515,,,N"))
    assert p.quality == 0 and not p.rmc_valid and p.good == 2 and p.malformed == 0


def test_damaged_sentences_are_counted_and_dropped():
    good = nmea("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,")
    p = NmeaParser()
    bad_ck = good[:-4] + (b"00" if good[-4:-2] != b"00" else b"11") + b"\r\n"
    bad_num = nmea("GPGGA,101500.20,50x5.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,")
    truncated = good[:30]
    p.feed(bad_ck + bad_num + truncated + good)
    assert p.bad_checksum == 1 and p.malformed == 2 and p.good == 1
    assert abs(p.lat_deg - (50 + 5.21999 / 60)) < 1e-12


@settings(max_examples=150, deadline=None)
@given(junk=st.binary(max_size=200), cut=st.integers(0, 80))
def test_junk_never_crashes_and_the_next_sentence_survives(junk, cut):
    good = nmea("GNRMC,171926.00,A,4404.14063,N,12118.85478,W,0.117,,180315,,,A")
    p = NmeaParser()
    p.feed(junk + good[:cut] + good)
    assert p.rmc_valid and abs(p.lat_deg - (44 + 4.14063 / 60)) < 1e-12
    assert abs(p.lon_deg + (121 + 18.85478 / 60)) < 1e-12


def test_parser_runs_in_micropython(micropython):
    s = open(os.path.join(GPSD, "ublox-lea-5h.log"), "rb").read()
    s = b"".join(line for line in s.splitlines(True) if not line.startswith(b"#"))
    micropython.exec("from mcu_twin.drivers.nmea import NmeaParser\np = NmeaParser()")
    out = micropython.exec("p.feed(%r)\nprint('%%.9f %%.9f %%d %%d' %% (p.lat_deg, p.lon_deg, p.good, p.malformed))" % s)
    p = NmeaParser()
    p.feed(s)
    assert out.strip() == "%.9f %.9f %d %d" % (p.lat_deg, p.lon_deg, p.good, p.malformed)


# ---------------------------------------------------------------- issue 11: the reproducers
RMC_OK = b"$GPRMC,123519.00,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*3F\r\n"


def _with_ck(body):
    """``$body*hh\\r\\n`` with the right checksum."""
    return nmea(body)


def _state(p):
    return (p.lat_deg, p.lon_deg, p.utc_hhmmss, p.utc_s, p.alt_msl_m, p.quality, p.rmc_valid, p.speed_mps, p.new)


def test_a_malformed_sentence_changes_nothing():
    p = NmeaParser()
    p.feed(_with_ck("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,"))
    p.new = 0
    before = _state(p)
    for body in ("GPRMC,12x519.00,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",   # bad time
                 "GPGGA,,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",               # empty time
                 "GPRMC,256199.00,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",   # no such time
                 "GPRMC,123519.00,A,4807.038,N,01131.000,E,022.4,084.4,320394,003.1,W",   # no such day
                 "GPRMC,123519.00,A,4807.038,N,01131.000,E,022.4,084.4,231394,003.1,W",   # no such month
                 "GPGLL,4807.038,N,01131.000,E,996199.00,A,A"):
        p.feed(_with_ck(body))
        assert _state(p) == before, body
    assert p.malformed == 6 and p.good == 1
    p.feed(_with_ck("GPRMC,123519.00,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"))
    assert p.rmc_valid and p.new == NEW_RMC and abs(p.lat_deg - (48 + 7.038 / 60)) < 1e-12


def test_sentences_the_driver_does_not_use_are_skipped_not_malformed():
    p = NmeaParser()
    long_gsa = "GNGSA,A,3," + ",".join("%02d" % k for k in range(1, 13)) + ",1.55,0.85,1.30,1" + ",00" * 10   # > 24 fields
    pubx = "PUBX,00,081350.00,4717.113210,N,00833.915187,E,546.589,G3,2.1,2.0,0.007,77.52,0.007,,0.92,1.19,0.77,9,0,0" + ",X" * 20
    for body in (long_gsa, pubx, "PGLOR,1,FIX,1.0,1.0", "PMTK001,604,3", "GPGSV,3,1,11,03,03,111,00,04,15,270,00"):
        p.feed(_with_ck(body))
    assert long_gsa.count(",") >= 24 and len(pubx) > 96          # too many fields; too long
    assert p.skipped == 5 and p.malformed == 0 and p.bad_checksum == 0
    too_long = "GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,," + "0" * 40
    p.feed(_with_ck(too_long))
    assert p.malformed == 1 and p.quality == 0          # a sentence it uses, too long: malformed, no fix


def _driver():
    from mcu_twin.drivers.neo6 import Neo6Driver

    class Port:
        def write(self, b):
            pass

        def set_baud(self, b):
            pass
    return Neo6Driver(Port())


def test_ubx_framing_never_costs_an_intact_nmea_sentence():
    gll = _with_ck("GNGLL,4404.14012,N,12118.85993,W,001037.00,A,A")
    gga = _with_ck("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,")
    rmc = _with_ck("GPRMC,101500.20,A,5005.21999,N,01425.26010,E,27.204,130.50,200515,,,A")
    d = _driver()
    d.on_burst(b"\xb5" + gll, len(gll) + 1)                      # a stray sync byte before the '$'
    d.nmea.finish()                                              # the main loop's parse
    assert d.nmea.new & NEW_GLL and abs(d.nmea.lat_deg - (44 + 4.14012 / 60)) < 1e-12
    d = _driver()
    trunc = bytes.fromhex("b5620a04a000") + bytes(8)             # a truncated header claiming 160 bytes
    data = trunc + gga + rmc
    d.on_burst(data, len(data))
    d.nmea.finish()                                              # the main loop's parse
    assert d.nmea.good == 2 and d.nmea.new & NEW_GGA and d.nmea.rmc_valid and d.ubx.bad >= 1
    d = _driver()                                                # a frame failing its checksum inside
    from mcu_twin.drivers import ubx as ubx_proto
    bad = bytearray(ubx_proto.ack(6, 1, True))
    bad[-1] ^= 0xFF
    data = bytes(bad[:-1]) + gga                                 # ... and cut: its CK_B is the '$'
    d.on_burst(data, len(data))
    d.nmea.finish()                                              # the main loop's parse
    assert d.nmea.good == 1 and d.nmea.new & NEW_GGA
    d = _driver()                                                # an intact ACK still counts
    ack = ubx_proto.ack(6, 8, True)
    data = gga + ack + rmc
    d.on_burst(data, len(data))
    d.nmea.finish()                                              # the main loop's parse
    assert d.ubx.acked == (6 << 8) | 8 and d.nmea.good == 2


@settings(max_examples=200, deadline=None)
@given(junk=st.binary(max_size=120), cut=st.integers(0, 60))
def test_junk_with_ubx_sync_bytes_never_costs_the_next_sentence(junk, cut):
    gga = _with_ck("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,")
    d = _driver()
    data = junk.replace(b"$", b"#") + b"\xb5\x62" + gga[:cut] + b"\r\n" + gga
    d.on_burst(data, len(data))
    d.nmea.finish()                                              # the main loop's parse
    assert d.nmea.new & NEW_GGA and abs(d.nmea.lat_deg - (50 + 5.21999 / 60)) < 1e-12


def test_the_receive_callback_only_frames_and_the_parse_comes_in_slices():
    """A burst (GGA, GSV, RMC, VTG) in the driver's receive callback parses nothing (issue 17: the
    whole parse there was ~414 k instructions on a board); ``work`` then takes the queued
    sentences in order, a slice a call -- GGA 5, RMC 5, VTG 1 -- to the values ``feed`` gives."""
    gga = _with_ck("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,")
    gsv = _with_ck("GPGSV,3,1,11,03,03,111,00,04,15,270,00")
    rmc = _with_ck("GPRMC,101500.20,A,5005.21999,N,01425.26010,E,27.204,130.50,200515,,,A")
    vtg = _with_ck("GPVTG,130.50,T,,M,27.204,N,50.382,K,A")
    d = _driver()
    data = gga + gsv + rmc + vtg
    d.on_burst(data, len(data))
    nm = d.nmea
    assert nm.new == 0 and nm.good == 0 and nm.pending() == 3 and nm.skipped == 1
    calls = []
    while nm.pending():
        before, k = nm.pending(), 0
        while nm.pending() == before:
            assert nm.work()
            k += 1
        calls.append(k)
    assert calls == [5, 5, 1] and not nm.work()
    ref = NmeaParser()
    ref.feed(data)
    assert nm.new == ref.new == NEW_GGA | NEW_RMC | NEW_VTG and nm.good == ref.good == 3
    assert list(nm.v) == list(ref.v) and (nm.quality, nm.num_sats, nm.course_ok) == (ref.quality, ref.num_sats, ref.course_ok)


def test_a_sentence_framed_while_another_is_parsed_is_kept_and_a_full_queue_drops_and_counts():
    """The framer writes into a free slot while ``work`` reads another; with every slot waiting a
    checked sentence is dropped (``dropped``), never written over one waiting."""
    gga = _with_ck("GPGGA,101500.20,5005.21999,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,,")
    gga2 = _with_ck("GPGGA,101500.40,5005.22999,N,01425.27010,E,1,09,0.90,255.3,M,45.0,M,,")
    d = _driver()
    nm = d.nmea
    d.on_burst(gga, len(gga))
    nm.work()
    nm.work()                                  # half way through the first
    d.on_burst(gga2, len(gga2))
    nm.finish()
    assert nm.good == 2 and abs(nm.lat_deg - (50 + 5.22999 / 60)) < 1e-12 and nm.dropped == 0
    d = _driver()
    nm = d.nmea
    burst = gga * 4 + gga2                     # four wait, the fifth finds no slot
    d.on_burst(burst, len(burst))
    assert nm.pending() == 4 and nm.dropped == 1
    nm.finish()
    assert nm.good == 4 and abs(nm.lat_deg - (50 + 5.21999 / 60)) < 1e-12


def test_every_epoch_s_fix_comes_through_the_queue_for_hours():
    """Epoch after epoch (GGA, RMC, VTG a burst, parsed by the main loop before the next): every
    fix is parsed once, in order -- also across the queue counters' wrap (a slot index that
    jumped there once wrote an epoch over the one waiting: one fix in 256 lost, found by counting
    the JSD's fixes on a 400 s drive)."""
    d = _driver()
    nm = d.nmea
    got = []
    for k in range(700):
        ss = "%05.2f" % (k % 60 + 0.2)
        data = (_with_ck("GPGGA,1015%s,5005.%05d,N,01425.26010,E,1,09,0.90,254.3,M,45.0,M,," % (ss, k))
                + _with_ck("GPRMC,1015%s,A,5005.%05d,N,01425.26010,E,27.204,130.50,200515,,,A" % (ss, k))
                + _with_ck("GPVTG,130.50,T,,M,27.204,N,50.382,K,A"))
        d.on_burst(data, len(data))
        while nm.work():
            if nm.new & NEW_GGA:
                got.append(round((nm.lat_deg - 50) * 60 - 5, 5))
                nm.new = 0
    assert nm.good == 2100 and nm.dropped == 0 and got == [round(k * 1e-5, 5) for k in range(700)]
