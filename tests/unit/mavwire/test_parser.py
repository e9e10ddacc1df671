"""FrameParser on what links deliver: garbage, cut frames, several frames per datagram, a stream cut anywhere
(GIVEN / WHEN / THEN). It must never raise: one bad chunk may not take a control loop down."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as M

import mavwire
from mavwire.parser import FrameParser

FAST = mavwire.specs(M.MAVLink_heartbeat_message, M.MAVLink_hil_actuator_controls_message)


def _frames() -> tuple[bytes, bytes]:
    mav = M.MAVLink(None, srcSystem=7, srcComponent=200)
    hb = M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(mav)
    act = M.MAVLink_hil_actuator_controls_message(123, [0.1 * k for k in range(16)], 1, 0).pack(mav)
    return hb, act


def _types(msgs: list) -> list[str]:
    return [m.get_type() for m in msgs]


@pytest.mark.parametrize("fast", [None, FAST])
def test_garbage_is_bad_data_not_an_exception(fast):
    # GIVEN a datagram parser (with and without the fast path)
    p = FrameParser(False, fast)
    # WHEN datagrams of garbage arrive, two with MAVLink magic bytes in them, one only magic bytes
    out = [_types(p.parse(d)) for d in (b"\x00garbage\xfe\xfd", bytes(range(256)), b"\xfd" * 40)]
    # THEN they yield BAD_DATA (msgId < 0) or, for what looks like the start of a long frame, nothing; no
    # message, and nothing raised
    assert out == [["BAD_DATA"], ["BAD_DATA"], []]
    assert p.exceptions == 0


@pytest.mark.parametrize("fast", [None, FAST])
def test_a_truncated_frame_yields_no_message_and_costs_only_its_datagram(fast):
    # GIVEN a datagram parser and a heartbeat frame
    p = FrameParser(False, fast)
    hb, _ = _frames()
    # WHEN a datagram holds the frame cut short, then the next datagram holds its remainder, then a whole one
    first, second, third = p.parse(hb[:-3]), p.parse(hb[-3:]), p.parse(hb)
    # THEN neither piece is a message (fresh state per datagram: halves are never joined), the whole one is
    assert [m for m in first + second if m.get_msgId() >= 0] == []
    assert _types(third) == ["HEARTBEAT"]


@pytest.mark.parametrize("fast", [None, FAST])
def test_two_frames_in_one_datagram_are_both_returned_in_order(fast):
    # GIVEN a datagram parser and a datagram holding a heartbeat then an actuator frame
    p = FrameParser(False, fast)
    hb, act = _frames()
    # WHEN it is parsed
    msgs = p.parse(hb + act)
    # THEN both come out, in order, with their source and fields
    assert _types(msgs) == ["HEARTBEAT", "HIL_ACTUATOR_CONTROLS"]
    assert msgs[1].time_usec == 123 and msgs[1].get_srcSystem() == 7 and msgs[1].get_srcComponent() == 200
    # AND with the fast path it was mavwire's decoder that read it
    assert (p.fast.fast if p.fast else 0) == (1 if fast else 0)


def test_the_fast_path_leaves_anything_unclean_to_pymavlink():
    # GIVEN a datagram parser with the fast path
    p = FrameParser(False, FAST)
    hb, act = _frames()
    # WHEN a datagram has garbage before two clean frames
    msgs = p.parse(b"junk" + hb + act)
    # THEN pymavlink parsed it: the garbage is BAD_DATA and both frames still come out
    assert _types(msgs) == ["BAD_DATA", "HEARTBEAT", "HIL_ACTUATOR_CONTROLS"]
    assert p.fast is not None and p.fast.fallback == 1 and p.fast.fast == 0


@pytest.mark.parametrize("step", [1, 3, 7, 64])
def test_a_stream_split_across_reads_is_reassembled(step):
    # GIVEN a stream parser and a byte stream of garbage and frames
    p = FrameParser(True, FAST)
    hb, act = _frames()
    stream = hb + b"\x01\x02noise" + act + hb
    # WHEN it arrives in reads of `step` bytes (frames cut anywhere)
    msgs = []
    for k in range(0, len(stream), step):
        msgs += p.parse(stream[k:k + step])
    # THEN every frame comes out once, in order (the fast path is never used on a stream)
    assert [t for t in _types(msgs) if t != "BAD_DATA"] == ["HEARTBEAT", "HIL_ACTUATOR_CONTROLS", "HEARTBEAT"]
    assert p.fast is None


def test_a_parser_that_raises_is_counted_and_the_stream_parser_replaced(monkeypatch):
    # GIVEN a stream parser whose pymavlink parser raises on the next chunk
    p = FrameParser(True)
    broken = p._stream

    def boom(data: bytes) -> list:
        raise RuntimeError("pymavlink bug")

    monkeypatch.setattr(broken, "parse_buffer", boom)
    hb, _ = _frames()
    # WHEN a chunk arrives, then a good frame
    first = p.parse(hb)
    second = p.parse(hb)
    # THEN the first is dropped and counted, not raised, and a fresh parser reads the next
    assert first == [] and p.exceptions == 1
    assert p._stream is not broken and _types(second) == ["HEARTBEAT"]


def test_a_fast_path_that_raises_falls_back_to_pymavlink():
    # GIVEN a datagram parser whose fast decoder raises
    p = FrameParser(False, FAST)
    assert p.fast is not None

    for msg_id in p.fast.specs:  # a corrupt table: decoding any frame raises (compiled or not, whose methods
        p.fast.specs[msg_id] = object()  # cannot be replaced on the instance)
    hb, _ = _frames()
    # WHEN a clean frame arrives
    msgs = p.parse(hb)
    # THEN it is still decoded (by pymavlink) and the exception counted
    assert _types(msgs) == ["HEARTBEAT"] and p.exceptions == 1
