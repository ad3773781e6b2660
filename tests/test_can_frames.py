"""CAN frame table (SPEC 5.1): ids, byte layout by hand, round trip, python-can, MicroPython."""
import struct

import can

from mcu_twin.link import can_frames as cf


def test_ids_and_layouts_are_the_spec_table():
    assert [f[0] for f in cf.FRAMES] == list(range(0x14B, 0x154))     # thesis 0x14B-0x151 + our 0x152/0x153
    assert cf.FRAMES[4][1] == "q" and cf.FRAMES[3][1] == "slow"
    assert set(cf.SLOW_TYPES) == {1, 2, 4, 8, 16, 32, 121, 122, 123, 124}     # 32, 124: our extensions


def test_byte_layout_by_hand():
    buf = bytearray(8)
    cf.pack_ff(buf, 1.0, -0.5)
    assert bytes(buf) == bytes([0, 0, 0x80, 0x3F, 0, 0, 0, 0xBF])       # IEEE float32 LE
    cf.pack_slow(buf, cf.SLOW_TEMP_Y, 40.25)
    assert bytes(buf[:4]) == bytes([0, 122, 0, 0]) and struct.unpack("<f", bytes(buf[4:]))[0] == 40.25
    cf.pack_time(buf, 123456789012)
    assert bytes(buf) == (123456789012).to_bytes(8, "little")
    cf.pack_f64(buf, 50.087123456789)
    assert cf.unpack(cf.ID_LAT_F64, buf) == (50.087123456789, 0.0)     # lossless (hi, lo: lo 0 in double)


def test_round_trip_through_a_python_can_virtual_bus():
    tx = can.Bus(interface="virtual", channel="tgins-test", receive_own_messages=False)
    rx = can.Bus(interface="virtual", channel="tgins-test")
    try:
        buf = bytearray(8)
        cf.pack_ff(buf, 0.0123, -1.0001)
        tx.send(can.Message(arbitration_id=cf.ID_ACC_XY, data=bytes(buf), is_extended_id=False))
        cf.pack_slow(buf, cf.SLOW_LAT, 50.087123)
        tx.send(can.Message(arbitration_id=cf.ID_SLOW, data=bytes(buf), is_extended_id=False))
        m1, m2 = rx.recv(1.0), rx.recv(1.0)
    finally:
        tx.shutdown()
        rx.shutdown()
    a, b = cf.unpack(m1.arbitration_id, m1.data)
    assert abs(a - 0.0123) < 1e-8 and abs(b + 1.0001) < 1e-7
    t, v = cf.unpack(m2.arbitration_id, m2.data)
    assert t == cf.SLOW_LAT and abs(v - 50.087123) < 5e-6          # float32 latitude: ~0.4 m steps
    assert cf.unpack(0x123, bytes(8)) is None and cf.unpack(cf.ID_TIME, b"\x00") is None


def test_same_bytes_in_micropython(micropython):
    out = micropython.exec("from mcu_twin.link import can_frames as cf\nb = bytearray(8)\n"
                           "cf.pack_ff(b, 0.1, 270.5)\nprint(list(b))\ncf.pack_time(b, 987654321)\nprint(list(b))")
    l1, l2 = out.strip().split("\n")
    b = bytearray(8)
    cf.pack_ff(b, 0.1, 270.5)
    assert l1 == str(list(b))
    cf.pack_time(b, 987654321)
    assert l2 == str(list(b))
