"""A GPS fix is one epoch (issue 11): the navigation unit applies it when its time, latitude,
longitude and altitude have all arrived -- never with the previous fix's altitude."""
from mcu_twin.link import can_frames as cf
from mcu_twin.link.jsd_data import JsdData


def _f64(value):
    b = bytearray(8)
    cf.pack_f64(b, value)
    return bytes(b)


def _slow(kind, value):
    b = bytearray(8)
    cf.pack_slow(b, kind, value)
    return bytes(b)


def _fix_frames(k, lossless=True, temps_first=False):
    """The CAN frames of fix k in the JSD's order: lossless lat/lon in the cycle after the fix, the
    slow items one per cycle (temperatures may come first), altitude three cycles later."""
    lat, lon, alt = 50.0 + k * 1e-5, 14.0 + k * 1e-5, 300.0 + k
    out = []
    if lossless:
        out += [(cf.ID_LAT_F64, _f64(lat)), (cf.ID_LON_F64, _f64(lon))]
    if temps_first:
        out += [(cf.ID_SLOW, _slow(cf.SLOW_TEMP_X, 40.0))]
    out += [(cf.ID_SLOW, _slow(cf.SLOW_GPS_TIME, 101500.0 + k)), (cf.ID_SLOW, _slow(cf.SLOW_LAT, lat)),
            (cf.ID_SLOW, _slow(cf.SLOW_LON, lon)), (cf.ID_SLOW, _slow(cf.SLOW_ALT, alt)),
            (cf.ID_SLOW, _slow(cf.SLOW_SPEED, 12.0))]
    return out, (lat, lon, alt)


def test_a_fix_is_applied_with_its_own_altitude():
    for lossless in (True, False):
        for temps_first in (False, True):
            d = JsdData()
            applied = []
            for k in range(5):
                frames, want = _fix_frames(k, lossless, temps_first)
                for i, (cid, data) in enumerate(frames):
                    d.now_us = (k * 200 + i * 10) * 1000
                    d.on_frame(cid, data, 8)
                    d.serve()                       # the JN's main loop, before it reads
                    if d.gps_new:
                        d.gps_new = False
                        applied.append(((d.gps_lat, d.gps_lon, d.gps_alt), want))
            assert len(applied) == 5, (lossless, temps_first)
            for got, want in applied:
                assert abs(got[0] - want[0]) < (1e-12 if lossless else 1e-5) and got[2] == want[2]


def test_a_fix_missing_a_part_is_dropped_not_mixed():
    d = JsdData()
    f0, _ = _fix_frames(0)
    f1, want = _fix_frames(1)
    for cid, data in f0[:-2] + f1:          # fix 0 loses its altitude (and speed)
        d.on_frame(cid, data, 8)
    assert not d.gps_new and d.q_n == len(f0) - 2 + len(f1)     # the callback only queued them
    d.serve()
    assert d.gps_new and d.gps_alt == want[2] and d.gps_lat == want[0] and d.fixes_dropped == 1


def test_the_receive_callback_stores_what_unpack_decodes_and_queues_the_rest():
    """The inertial, magnetometer and time frames into their storage at once (float32 arrays, the
    values ``unpack`` gives); slow and float64 frames queued for the main loop, in order; a full
    queue counts what it drops and keeps what it has."""
    import struct
    from mcu_twin.link import jsd_data
    d = JsdData()
    vals = (1.2345678, -0.000123, 9.87654321e-3, -45.6789, 0.1, 1e-7)
    for cid, a, b in ((cf.ID_ACC_XY, 0, 1), (cf.ID_ACC_Z_GYR_X, 2, 3), (cf.ID_GYR_YZ, 4, 5)):
        d.on_frame(cid, struct.pack("<ff", vals[a], vals[b]), 8)
    got = list(d.acc) + list(d.gyr)
    assert got == [struct.unpack("<f", struct.pack("<f", v))[0] for v in vals]
    for ms in (0, 123456, (1 << 30) - 1, 1 << 30, 1 << 40):      # bytes below 2**30 ms, struct beyond
        d.on_frame(cf.ID_TIME, struct.pack("<Q", ms), 8)
        assert d.jsd_ms == ms and d.new_sample
    d.on_frame(cf.ID_SLOW, _slow(cf.SLOW_SPEED, 3.5), 8)
    d.on_frame(cf.ID_SLOW, _slow(cf.SLOW_SPEED, 7.25), 8)
    assert d.gps_speed == 0.0 and d.q_n == 2
    d.serve()
    assert d.gps_speed == 7.25 and d.speed_new and d.q_n == 0       # in order: the newer last
    for k in range(jsd_data.QUEUE + 3):
        d.on_frame(cf.ID_SLOW, _slow(cf.SLOW_SPEED, float(k)), 8)
    assert d.q_n == jsd_data.QUEUE and d.frames_dropped == 3
    d.serve()
    assert d.gps_speed == float(jsd_data.QUEUE - 1)
    d.on_frame(cf.ID_SLOW, b"\x00\x10", 2)                         # short: ignored
    d.on_frame(0x123, bytes(8), 8)                                 # not ours: ignored
    assert d.q_n == 0 and d.frames_rx == 3 + 5 + 2 + jsd_data.QUEUE + 3 + 2
