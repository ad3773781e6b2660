"""The $$/## serial protocol (SPEC 6.1): worked examples, layouts, damage of every kind."""
import struct

from hypothesis import given, settings, strategies as st

from mcu_twin.link import serial_frames as sf


def _decode(stream):
    got = []
    d = sf.Decoder(on_text=lambda f: got.append(("T", tuple(f))),
                   on_data=lambda b, x: got.append(("D", bytes(b[:x]))))
    d.feed(stream)
    d.flush()
    return got, d


def test_spec_worked_examples():
    m = sf.text_message(sf.ID_GET_INFO, "GET info about UNIT!")
    assert m == b"$$;25;001;GET info about UNIT!;" + bytes([111]) + b";\r\n"
    info = sf.info_message()
    x = int(info.split(b";")[1])
    content = info[info.index(b";", 3) + 1:info.index(b";", 3) + 1 + x]
    assert x == 257 and sf.checksum(content, 0, x) == 85 and info[-4] == 85       # SPEC: X 257, ch 85
    assert content.startswith(b"002;TG-INS_v1.00;19;4;5;5;") and content.endswith(b"YAW[deg];")
    enc = sf.DataEncoder(sf.Layout(sf.THESIS_FIELDS))
    assert bytes(enc.encode([123] + [0.0] * 18))[:6] == b"##;81;"                 # SPEC: X 81


def test_layout_from_info_and_round_trip_including_float64():
    fields = list(sf.THESIS_FIELDS)
    fields[10] = ("LAT[deg]", 10)
    fields[11] = ("LON[deg]", 10)
    fields.append(("POS_STD_N[m]", 5))
    got, _ = _decode(sf.info_message(fields))
    lay = sf.Layout.from_info(list(got[0][1]))
    assert lay.names[10] == "LAT[deg]" and lay.types[10] == 10
    assert lay.size == 8 + 9 * 4 + 2 * 8 + 7 * 4 + 4                  # u64, 9 f32, 2 f64, 7 f32, f32
    enc = sf.DataEncoder(lay)
    vals = [987654321] + [0.5] * 9 + [50.0870123456789, 14.4210987654321] + [1.25] * 8
    msgs, d = _decode(bytes(enc.encode(vals)) + bytes(enc.encode(vals)))
    assert d.data == 2 and d.bad == 0
    out = lay.unpack(msgs[0][1])
    assert out[0] == 987654321 and out[10] == 50.0870123456789 and out[11] == 14.4210987654321


def test_binary_content_may_hold_any_delimiter():
    lay = sf.Layout([("a", 8), ("b", 8)])
    enc = sf.DataEncoder(lay)
    nasty = struct.unpack("<ii", b"$$;#\r\n##")                  # values whose bytes are delimiters
    msgs, d = _decode(bytes(enc.encode(nasty)) + sf.status_message(sf.STATUS_EKF))
    assert lay.unpack(msgs[0][1]) == nasty and msgs[1] == ("T", (b"004", b"EKF start")) and d.bad == 0


def test_a_false_start_claiming_a_long_body_does_not_swallow_real_messages():
    real = sf.status_message(sf.STATUS_INIT)
    msgs, d = _decode(b"##;500;" + real + real + b"junk" + real)
    assert msgs.count(("T", (b"004", b"Start init 60 second"))) == 3
    # live: without flush, the third copy is out once the false claim's 500 bytes have passed
    live = []
    dec = sf.Decoder(on_text=lambda f: live.append(f))
    dec.feed(b"##;500;" + real * 3 + bytes(500))
    assert len(live) == 3


_text = st.builds(lambda i, t: sf.text_message(i, t), st.integers(1, 999),
                  st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126, blacklist_characters=";"),
                          max_size=40))
_lay = sf.Layout(sf.THESIS_FIELDS)
_data = st.builds(lambda t, v: bytes(sf.DataEncoder(_lay).encode([t] + v)), st.integers(0, 2**63 - 1),
                  st.lists(st.floats(width=32, allow_nan=False), min_size=18, max_size=18))
_msg = st.one_of(_text, _data)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_msg, st.sampled_from(["intact", "flip", "truncate", "junk_before"]),
                          st.binary(max_size=30), st.integers(0, 10**6)), min_size=1, max_size=8))
def test_every_intact_message_after_damage_is_recovered(items):
    stream, intact = b"", []
    for msg, damage, junk, r in items:
        if damage == "intact":
            stream += msg
            intact.append(msg)
        elif damage == "flip":
            b = bytearray(msg)
            b[r % len(b)] ^= 1 << (r % 8)
            stream += bytes(b)
        elif damage == "truncate":
            stream += msg[:r % len(msg)]
        else:
            stream += junk + msg
            intact.append(msg)
    got, d = _decode(stream)
    # re-encode what was decoded and check that every intact message is there, in order
    decoded = [sf.frame(b"$", b";".join(v) + b";") if kind == "T" else sf.frame(b"#", v) for kind, v in got]
    it = iter(decoded)
    assert all(any(m == x for x in it) for m in intact), (len(intact), len(decoded))


def _decode_with(feed_name, pieces):
    got = []
    d = sf.Decoder(on_text=lambda f: got.append(("T", tuple(f))), on_data=lambda b, x: got.append(("D", bytes(b[:x]))))
    for p in pieces:
        getattr(d, feed_name)(p)
    d.flush()
    return got, (d.text, d.data, d.bad)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_msg, st.sampled_from(["intact", "flip", "truncate", "junk_before"]),
                          st.binary(max_size=30), st.integers(0, 10**6)), min_size=1, max_size=6),
       st.lists(st.integers(1, 200), max_size=20))
def test_feeding_in_any_pieces_equals_feeding_byte_by_byte(items, cuts):
    """Damaged streams cut anywhere (inside bodies too): the same messages and counters as the
    byte-at-a-time state machine."""
    stream = b""
    for msg, damage, junk, r in items:
        b = bytearray(msg)
        if damage == "flip":
            b[r % len(b)] ^= 1 << (r % 8)
        elif damage == "truncate":
            b = b[:r % len(b)]
        elif damage == "junk_before":
            b = junk + b
        stream += bytes(b)
    pieces, i = [], 0
    for c in cuts:
        pieces.append(stream[i:i + c])
        i += c
    pieces.append(stream[i:])
    assert _decode_with("feed", pieces) == _decode_with("feed_bytewise", [stream])


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=600))
def test_random_bytes_never_crash(junk):
    _decode(junk)
    assert _decode(junk + sf.status_message(sf.STATUS_LOST))[0][-1] == ("T", (b"004", b"Sensor data lost - reset unit"))


def test_decoder_in_micropython(micropython):
    stream = b"##;99;" + sf.info_message() + b"\x00$$" + sf.status_message(sf.STATUS_WAITING)
    out = micropython.exec(
        "from mcu_twin.link import serial_frames as sf\ngot = []\n"
        "d = sf.Decoder(on_text=lambda f: got.append(f))\nd.feed(%r)\nd.flush()\n"
        "print(d.text, d.bad, got[-1][1].decode(), sf.Layout.from_info(got[0]).size)" % stream)
    assert out.split()[:2] == ["2", str(_decode(stream)[1].bad)] and "Waiting" in out and out.split()[-1] == "80"


# ---------------------------------------------------------------- issue 11: hostile bytes, CRC-16
import binascii                                                    # noqa: E402
import random                                                      # noqa: E402

from tools.recorder import Recorder                                # noqa: E402


def test_crc16_is_ccitt_false_and_equals_binascii():
    assert sf.crc16(b"123456789", 0, 9) == 0x29B1                  # the CRC catalogue's check value
    rng = random.Random(5)
    for n in (0, 1, 7, 143, 300):
        b = bytes(rng.randrange(256) for _ in range(n))
        assert sf.crc16(b, 0, n) == binascii.crc_hqx(b, 0xFFFF)


def _extended_stream(rng, n, fields=sf.EXTENDED_FIELDS):
    lay = sf.Layout(fields)
    enc = sf.DataEncoder(lay)
    rows = [[k * 10] + [rng.uniform(-100, 100) for _ in range(lay.n_values - 1)] for k in range(n)]
    return sf.info_message(fields), [bytes(enc.encode(r)) for r in rows], rows


def test_text_with_line_noise_is_not_taken_as_data_and_the_next_message_survives():
    info, msgs, _ = _extended_stream(random.Random(1), 3)
    status = sf.status_message(sf.STATUS_EKF)
    noisy = status[:3] + b"##;" + status[3:]                     # $$;##;14;004;EKF start;<ch>;\r\n
    assert b"##;14;004;EKF start;" in noisy
    rec = Recorder()
    rec.feed(info + msgs[0] + noisy + sf.status_message(sf.STATUS_LOST) + msgs[1])
    rec.close()
    assert len(rec.records) == 2 and rec.skipped == 0
    assert rec.status_messages() == [sf.STATUS_LOST]
    # without the layout's length the thesis checksum passes it as data; the recorder still never raises
    rec2 = Recorder()
    rec2.feed(noisy + sf.status_message(sf.STATUS_LOST))
    assert rec2.skipped == 1 and rec2.status_messages() == [sf.STATUS_LOST]


class _Counting(sf.Decoder):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.calls = 0

    def _advance(self, b):
        self.calls += 1
        return super()._advance(b)


def test_back_to_back_false_headers_cost_linear_work():
    """A stream of ``##;512;`` headers: every false start claims 512 bytes.  The re-scan takes bodies
    as runs, so the byte-steps per input byte stay a small constant (byte by byte it was ~64)."""
    info, msgs, _ = _extended_stream(random.Random(2), 1)
    junk = b"##;512;" * 3000
    for data_x in (0, sf.Layout(sf.EXTENDED_FIELDS).size + 1):
        got = []
        d = _Counting(on_data=lambda b, x: got.append(bytes(b[:x])))
        d.data_x = data_x
        d.feed(junk + msgs[0])
        d.flush()
        h = msgs[0].index(b";", 3) + 1
        assert len(got) == 1 and got[0] == msgs[0][h:h + len(got[0])]
        assert d.calls < 3 * len(junk), (data_x, d.calls / len(junk))


def test_the_crc_makes_accepted_corrupt_messages_rare():
    """Two to four random bit flips in each of 20000 messages: the thesis sum passes ~1 % of them as
    intact; with the CRC-16 the recorder accepts none with wrong values."""
    rng = random.Random(7)
    out = {}
    for name, fields in (("thesis", sf.THESIS_FIELDS), ("extended", sf.EXTENDED_FIELDS)):
        info, msgs, rows = _extended_stream(rng, 20000, fields)
        lay = sf.Layout(fields)
        rec = Recorder()
        rec.feed(info)
        wrong = 0
        for m, row in zip(msgs, rows):
            b = bytearray(m)
            for _ in range(rng.randint(2, 4)):
                k = rng.randrange(6, len(b) - 4)                 # the content and the sum: the framing stays
                b[k] ^= 1 << rng.randrange(8)
            n0 = len(rec.records)
            rec.feed(bytes(b))
            if len(rec.records) > n0:
                got = rec.records[-1][:lay.n_values]
                want = struct.unpack(lay.fmt_values, struct.pack(lay.fmt_values, *row))
                wrong += [g for g in got if g == g] != [w for w in want if w == w]
        out[name] = wrong
    assert out["thesis"] > 50 and out["extended"] == 0, out


def test_a_length_with_a_leading_zero_is_no_header():
    """The sender writes X without leading zeros; ``##;0144;`` is damage (the CRC covers the
    header as it was sent, so the host would otherwise pass it)."""
    info, msgs, _ = _extended_stream(random.Random(4), 2)
    bad = msgs[0].replace(b"##;", b"##;0", 1)
    rec = Recorder()
    rec.feed(info + bad + msgs[1])
    rec.close()
    assert rec.n_records == 1 and rec.records[0][0] == 10
