"""Contract: mavwire's fast frames are pymavlink's frames, byte for byte, and it refuses what it cannot vouch for."""
from __future__ import annotations

import numpy as np
import pytest
from fastcrc.crc16 import mcrf4xx
from pymavlink.dialects.v20 import common as M

import mavwire

TYPES = [M.MAVLink_hil_sensor_message, M.MAVLink_hil_gps_message, M.MAVLink_hil_state_quaternion_message,
         M.MAVLink_hil_actuator_controls_message, M.MAVLink_battery_status_message, M.MAVLink_heartbeat_message,
         M.MAVLink_command_long_message]
INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535), "int16_t": (-32768, 32767),
              "uint32_t": (0, 2**32 - 1), "int32_t": (-2**31, 2**31 - 1), "uint64_t": (0, 2**62)}


def _random_fields(cls, rng: np.random.Generator, zero_tail: bool = False) -> list:
    """Random values in declared order; floats exactly representable in float32 so the round trip is exact."""
    vals = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)]

        def one():
            if ftype in ("float", "double"):
                return float(np.float32(rng.normal() * 100.0))
            lo, hi = INT_RANGES[ftype]
            return int(rng.integers(lo, hi, endpoint=True))
        vals.append([one() for _ in range(n)] if n else one())
    if zero_tail:  # zeros at the end of the wire payload: MAVLink 2 cuts them off
        vals = [[0] * len(v) if isinstance(v, list) else 0 for v in vals]
    return vals


@pytest.mark.parametrize("cls", TYPES, ids=lambda c: c.msgname)
@pytest.mark.parametrize("zero_tail", [False, True])
def test_writer_frames_equal_pymavlink_frames(cls, zero_tail, rng):
    # GIVEN random field values and a pymavlink sender with the same ids and sequence
    spec = mavwire.Spec(cls)
    writer, mav = mavwire.Writer(7, 200), M.MAVLink(None, srcSystem=7, srcComponent=200)
    for seq in (0, 1, 254, 255, 0):
        vals = _random_fields(cls, rng, zero_tail)
        writer.seq = mav.seq = seq
        # WHEN both frame them
        ours, theirs = writer.pack(spec, *vals), cls(*vals).pack(mav)
        # THEN the bytes are identical (header, truncated payload, CRC with CRC_EXTRA) and the sequence advances
        assert ours == theirs
        assert writer.seq == (seq + 1) % 256


@pytest.mark.parametrize("cls", TYPES, ids=lambda c: c.msgname)
def test_reader_decodes_pymavlink_frames_to_the_same_values(cls, rng):
    # GIVEN a frame packed by pymavlink
    vals = _random_fields(cls, rng)
    data = cls(*vals).pack(M.MAVLink(None, srcSystem=3, srcComponent=9))
    ref = M.MAVLink(None).parse_buffer(data)[0]
    # WHEN mavwire reads it
    out = mavwire.Reader(mavwire.specs(*TYPES)).parse(data)
    # THEN it sees one message with the same id, source and every field (arrays as sequences)
    assert out is not None and len(out) == 1
    m = out[0]
    assert (m.get_msgId(), m.get_type(), m.get_srcSystem(), m.get_srcComponent()) == (
        ref.get_msgId(), ref.get_type(), 3, 9)
    for name in cls.fieldnames:
        a, b = getattr(m, name), getattr(ref, name)
        assert (list(a) if isinstance(a, tuple) else a) == b, name


@pytest.mark.parametrize("cls", TYPES, ids=lambda c: c.msgname)
def test_through_gives_the_values_a_receiver_decodes_from_the_frame(cls, rng):
    # GIVEN field values that are not float32 numbers (the wire rounds them), and a zero tail (the wire cuts it)
    spec = mavwire.Spec(cls)
    reader = mavwire.Reader([spec])
    for zero_tail in (False, True):
        vals = _random_fields(cls, rng, zero_tail)
        vals = [[x + 1e-9 * (k + 1) if isinstance(x, float) else x for k, x in enumerate(v)] if isinstance(v, list)
                else (v + 1e-9 if isinstance(v, float) else v) for v in vals]
        # WHEN the values go through without a frame, and through a real frame
        direct = spec.through(vals, 7, 200)
        framed = reader.parse(mavwire.Writer(7, 200).pack(spec, *vals))
        # THEN the views are equal field by field, bit for bit (repr tells -0.0 from 0.0), sources included
        assert framed is not None and len(framed) == 1
        assert repr(tuple(direct)) == repr(tuple(framed[0]))
        assert direct.get_msgId() == cls.id and direct.get_srcComponent() == 200


def test_several_frames_in_one_datagram_are_all_decoded_in_order():
    mav = M.MAVLink(None, srcSystem=1, srcComponent=200)
    gps = M.MAVLink_hil_gps_message(5, 3, 1, 2, 3, 100, 100, 0, 0, 0, 0, 65535, 10).pack(mav)
    sensor = M.MAVLink_hil_sensor_message(7, *([0.5] * 13), 0x3F).pack(mav)
    out = mavwire.Reader(mavwire.specs(*TYPES)).parse(gps + sensor)
    assert [m.get_type() for m in out] == ["HIL_GPS", "HIL_SENSOR"]
    assert out[1].time_usec == 7 and out[1].fields_updated == 0x3F


def _signed_frame() -> bytes:
    mav = M.MAVLink(None, srcSystem=1, srcComponent=200)
    mav.signing.secret_key = bytes(32)
    mav.signing.sign_outgoing = True
    return M.MAVLink_hil_sensor_message(7, *([0.5] * 13), 0x3F).pack(mav)


@pytest.mark.parametrize("case", ["garbage", "bad_crc", "truncated", "trailing_byte", "unknown_type", "signed",
                                  "mavlink1", "empty"])
def test_reader_refuses_anything_but_clean_known_frames(case):
    # GIVEN a datagram that is not only clean, unsigned MAVLink 2 frames of the reader's types
    mav = M.MAVLink(None, srcSystem=1, srcComponent=200)
    good = M.MAVLink_hil_sensor_message(7, *([0.5] * 13), 0x3F).pack(mav)
    data = {
        "garbage": b"\x01\x02\x03" * 30,
        "bad_crc": good[:-1] + bytes([good[-1] ^ 0xFF]),
        "truncated": good[:-3],
        "trailing_byte": good + b"\x00",
        "unknown_type": M.MAVLink_param_request_list_message(1, 1).pack(mav),
        "signed": _signed_frame(),
        "mavlink1": M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(M.MAVLink(None), force_mavlink1=True),
        "empty": b"",
    }[case]
    reader = mavwire.Reader(mavwire.specs(M.MAVLink_hil_sensor_message, M.MAVLink_heartbeat_message))
    # WHEN the fast reader sees it THEN it declines (the caller falls back to pymavlink's robust parser)
    assert reader.parse(data) is None
    assert (reader.fast, reader.fallback) == (0, 1)


def test_pack_message_keeps_one_sequence_with_pymavlink_messages():
    writer = mavwire.Writer(1, 200)
    spec = mavwire.Spec(M.MAVLink_hil_sensor_message)
    mav = M.MAVLink(None)
    writer.pack(spec, 7, *([0.5] * 13), 0x3F)
    hb = writer.pack_message(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), mav)
    nxt = writer.pack(spec, 8, *([0.5] * 13), 0x3F)
    seqs = [m.get_seq() for m in M.MAVLink(None).parse_buffer(hb + nxt)]
    assert seqs == [1, 2] and M.MAVLink(None).parse_buffer(hb)[0].get_srcSystem() == 1


def test_wrong_array_length_is_refused_with_the_message_name():
    spec = mavwire.Spec(M.MAVLink_hil_actuator_controls_message)
    with pytest.raises(ValueError, match="HIL_ACTUATOR_CONTROLS"):
        spec.payload((1, [0.0] * 15, 129, 1))


def test_text_messages_are_refused_when_the_spec_is_built():
    # GIVEN a message with a char array (STATUSTEXT): pymavlink decodes it to NUL-cut text, mavwire does not try
    with pytest.raises(ValueError, match="STATUSTEXT.*char"):
        mavwire.Spec(M.MAVLink_statustext_message)


def test_compat_flags_and_oversize_payloads_are_read_like_pymavlink():
    # GIVEN a HIL_SENSOR frame with a compat flag set and two unknown extension bytes appended (a newer sender)
    mav = M.MAVLink(None, srcSystem=1, srcComponent=200)
    good = bytearray(M.MAVLink_hil_sensor_message(7, *([0.5] * 13), 0x3F).pack(mav))
    n = good[1]
    full = M.MAVLink_hil_sensor_message.unpacker.size
    payload = bytes(good[10:10 + n]).ljust(full, b"\x00") + b"\x05\x06"  # untruncated, then 2 unknown bytes
    head = bytes([0xFD, len(payload), 0, 0x01]) + bytes(good[4:10])  # compat flags 0x01: ignorable
    spec = mavwire.Spec(M.MAVLink_hil_sensor_message)
    body = head + payload
    frame = body + mcrf4xx(body[1:] + spec.crc_extra).to_bytes(2, "little")
    # WHEN both parsers read it THEN they agree on every field (extra bytes past the known payload are ignored)
    ref = M.MAVLink(None).parse_buffer(frame)[0]
    ours = mavwire.Reader([spec]).parse(frame)[0]
    assert ours.time_usec == ref.time_usec == 7 and ours.fields_updated == ref.fields_updated == 0x3F


def test_message_ids_above_65535_use_the_third_id_byte():
    # GIVEN a made-up spec with a 24-bit id (no such message in the common dialect: a copy of HEARTBEAT's layout)
    class Fake(M.MAVLink_heartbeat_message):
        id = 0x12345
        msgname = "FAKE_24BIT"
    spec = mavwire.Spec(Fake)
    data = mavwire.Writer(1, 1).pack(spec, 6, 8, 0, 0, 4, 3)
    # THEN the header carries id bytes 0x45 0x23 0x01 and the reader maps it back
    assert data[7:10] == bytes([0x45, 0x23, 0x01])
    assert mavwire.Reader([spec]).parse(data)[0].get_msgId() == 0x12345
