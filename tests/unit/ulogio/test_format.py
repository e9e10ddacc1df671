"""ULog building blocks (ulogio.format): framing, typed keys, topic layouts, packing (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math
import struct

import pytest
from pyulog import ULog

from tests.unit.ulogio.ulog_walk import walk
from ulogio import format as fmt
from ulogio.format import FormatError, Topic


def test_the_file_header_is_magic_version_1_and_the_start_time():
    # WHEN the header of a log that starts at 123456 µs is built
    h = fmt.file_header(123456)
    # THEN it is the 16 bytes ULog readers expect
    assert h == b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", 123456) and len(h) == 16


def test_every_message_is_size_type_payload_and_flag_bits_are_40_zero_bytes():
    # WHEN the flag bits, a sync and a dropout are built
    b, s, o = fmt.flag_bits(), fmt.sync(), fmt.dropout(70_000)
    # THEN each is uint16 payload size, uint8 type, payload
    assert b == struct.pack("<HB", 40, ord("B")) + bytes(40)
    assert s == struct.pack("<HB", 8, ord("S")) + bytes.fromhex("2F73132025 0CBB12".replace(" ", ""))
    # AND a dropout longer than 65.535 s is clamped to what uint16 can say
    assert o == struct.pack("<HBH", 2, ord("O"), 0xFFFF)


def test_a_payload_longer_than_65535_bytes_is_refused():
    with pytest.raises(FormatError):
        fmt.message(ord("I"), bytes(70_000))


@pytest.mark.parametrize("key,value,typed_key,raw", [
    ("sys_name", "trirotor-sitl", "char[13] sys_name", b"trirotor-sitl"),
    ("char[N] ver_hw", "SITL", "char[4] ver_hw", b"SITL"),  # N follows the value
    ("uint32_t ver_sw_release", 0x01020300, "uint32_t ver_sw_release", struct.pack("<I", 0x01020300)),
    ("int32_t time_ref_utc", -3600, "int32_t time_ref_utc", struct.pack("<i", -3600)),
    ("count", 7, "int32_t count", struct.pack("<i", 7)),
    ("gain", 0.5, "float gain", struct.pack("<f", 0.5)),
])
def test_info_keys_carry_their_type(key, value, typed_key, raw):
    # WHEN an info entry is built from a typed key or a bare name
    m = fmt.info(key, value)
    # THEN the key is "<type> <name>" with its length byte, followed by the raw value
    k = typed_key.encode()
    assert m == struct.pack("<HB", 1 + len(k) + len(raw), ord("I")) + bytes((len(k),)) + k + raw


def test_parameters_are_int32_or_float_only():
    # GIVEN an int, a bool and a float value
    # THEN they become int32_t, int32_t and float entries
    assert b"int32_t MAV_SYS_ID" in fmt.parameter("MAV_SYS_ID", 3)
    assert b"int32_t CBRK" in fmt.parameter("CBRK", True)
    assert b"float ATT_ZETA" in fmt.parameter("ATT_ZETA", 1.0)
    # AND a value int32_t cannot hold, or one of another type, is refused
    with pytest.raises(FormatError):
        fmt.parameter("BIG", 2 ** 31)
    with pytest.raises(FormatError):
        fmt.parameter("TEXT", "3")  # type: ignore[arg-type]


def test_a_logged_string_has_an_ascii_level_digit_and_its_timestamp():
    # WHEN a warning (4) is logged at 5 s
    m = fmt.logged_string(4, 5_000_000, "battery low")
    # THEN the payload is '4', uint64 timestamp, text
    assert m[2] == ord("L") and m[3:4] == b"4" and struct.unpack("<Q", m[4:12])[0] == 5_000_000
    assert m[12:] == b"battery low"
    # AND text too long for one message is cut on a character boundary, not refused
    long = fmt.logged_string(6, 0, "é" * 40_000)
    assert len(long) - 3 <= fmt.MAX_PAYLOAD
    assert long[12:].decode("utf-8") == "é" * ((fmt.MAX_PAYLOAD - 9) // 2)


def test_a_topic_layout_has_no_padding_and_its_format_message_lists_the_fields():
    # GIVEN a topic mixing 8-, 1- and 4-byte fields
    t = Topic("demo", [("uint64_t", "timestamp"), ("uint8_t", "flag"), ("float[4]", "q"), "char[5] tag"])
    # THEN its record is the plain sum of the field sizes
    assert t.size == 8 + 1 + 16 + 5
    # AND its F message is "name:type field;…"
    assert t.format_message()[3:] == b"demo:uint64_t timestamp;uint8_t flag;float[4] q;char[5] tag;"


@pytest.mark.parametrize("fields", [
    [("float", "x")],  # no timestamp
    [("uint32_t", "timestamp")],  # timestamp of the wrong type
    [("uint64_t", "timestamp"), ("float", "x"), ("float", "x")],  # duplicate
    [("uint64_t", "timestamp"), ("float32", "x")],  # unknown type
    [("uint64_t", "timestamp"), ("float[0]", "x")],  # empty array
    [("uint64_t", "timestamp"), ("float", "bad name")],
])
def test_bad_topic_declarations_are_refused(fields):
    with pytest.raises(FormatError):
        Topic("demo", fields)


def test_a_record_packs_and_unpacks_every_type():
    # GIVEN a topic with every ULog base type, an array and a string
    t = Topic("all", ["uint64_t timestamp", "int8_t a", "uint8_t b", "int16_t c", "uint16_t d", "int32_t e",
                      "uint32_t f", "int64_t g", "uint64_t h", "float i", "double j", "bool k", "float[3] v",
                      "char[4] s"])
    vals = (-128, 255, -32768, 65535, -2 ** 31, 2 ** 32 - 1, -2 ** 63, 2 ** 64 - 1, 0.25, math.pi, True,
            (1.0, -2.0, 0.5), "ab")
    # WHEN it is packed
    rec = t.pack(42, vals)
    # THEN it unpacks to the same values (arrays flat, strings NUL-padded)
    assert t.unpack(rec) == (42, *vals[:11], 1.0, -2.0, 0.5, b"ab\x00\x00")
    # AND the D message is the record behind size, type and msg_id
    assert t.data_message(7, 42, vals) == struct.pack("<HBH", t.size + 2, ord("D"), 7) + rec


def test_a_mapping_fills_missing_fields_with_their_defaults():
    # GIVEN a topic and a mapping that names only some of its fields
    t = Topic("m", ["uint64_t timestamp", "float x", "int32_t n", "bool ok", "float[2] v", "char[3] s"])
    # WHEN it is packed
    ts, x, n, ok, v0, v1, s = t.unpack(t.pack(1, {"x": 1.5}))
    # THEN the others are NaN, 0, False and ""
    assert (ts, x, n, ok, s) == (1, 1.5, 0, False, b"\x00\x00\x00") and math.isnan(v0) and math.isnan(v1)
    # AND an unknown field is an error, not silently dropped
    with pytest.raises(FormatError):
        t.pack(1, {"y": 1.0})


@pytest.mark.parametrize("values", [(1.0, 2, True, (1.0,), "s"), (1.0, 2, True),
                                    ("x", 2, True, (1.0, 2.0), "s")])
def test_values_that_do_not_fit_the_layout_are_refused(values):
    t = Topic("m", ["uint64_t timestamp", "float x", "int32_t n", "bool ok", "float[2] v", "char[3] s"])
    with pytest.raises(FormatError):
        t.pack(1, values)


def test_a_file_built_from_the_blocks_alone_reads_back_in_pyulog(tmp_path):
    # GIVEN a file assembled by hand from the building blocks
    t = Topic("probe", ["uint64_t timestamp", "float[2] xy", "int16_t n"])
    parts = [fmt.file_header(1000), fmt.flag_bits(), fmt.info("sys_name", "x"), fmt.parameter("P_A", 2),
             t.format_message(), fmt.subscription(0, "probe"), t.data_message(0, 2000, ((0.5, -1.0), -3)),
             fmt.logged_string(6, 2500, "hi"), fmt.sync(), t.data_message(0, 3000, ((1.5, 2.0), 4)),
             fmt.parameter("P_A", 5), fmt.dropout(12)]
    path = tmp_path / "hand.ulg"
    path.write_bytes(b"".join(parts))
    # WHEN pyulog reads it
    u = ULog(str(path))
    d = u.get_dataset("probe").data
    # THEN every value, the info, the parameters, the message and the dropout are there
    assert list(d["timestamp"]) == [2000, 3000] and list(d["xy[0]"]) == [0.5, 1.5] and list(d["n"]) == [-3, 4]
    assert u.msg_info_dict["sys_name"] == "x" and u.initial_parameters == {"P_A": 2}
    assert u.changed_parameters == [(3000, "P_A", 5)]
    assert [(m.log_level_str(), m.timestamp, m.message) for m in u.logged_messages] == [("INFO", 2500, "hi")]
    assert [o.duration for o in u.dropouts] == [12] and not u.file_corruption
    # AND the test walker sees the same messages in order
    assert [m.type for m in walk(path.read_bytes())] == list("BIPFADLSDPO")
