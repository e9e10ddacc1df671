"""The simulated radio (simulator/rc.py): stick pulses, the scripted timeline, link loss and bad input, and the
RC_CHANNELS fields its receiver sends (simulator/hil.py). GIVEN / WHEN / THEN."""
from __future__ import annotations

import json

import pytest

from simulator.hil import RC_UNUSED, rc_fields
from simulator.rc import RcRadio, load_script, parse_event, stick_pulse


def test_the_transmitter_starts_centred_with_the_throttle_low_and_switches_off():
    r = RcRadio()
    assert r.frame(0) == (1500, 1500, 1000, 1500) + (1000,) * 12
    assert stick_pulse("pitch", -1.0) == 1000 and stick_pulse("throttle", 0.5) == 1500


def test_a_script_moves_sticks_and_switches_at_its_times_and_loses_and_restores_the_link():
    # GIVEN a timeline: throttle up at 1 s, channel 5 high at 2 s, link lost at 3 s and back at 4 s
    r = RcRadio([parse_event({"t": 1, "sticks": {"throttle": 0.7}}), parse_event({"t": 2, "ch": {"5": 2000}}),
                 parse_event({"t": 3, "link": False}), parse_event({"t": 4, "link": True})])
    # THEN each takes effect at its time, and with the link lost the receiver sends nothing
    assert r.frame(999_000)[2] == 1000 and r.frame(1_000_000)[2] == 1700
    assert r.frame(2_000_000)[4] == 2000
    assert r.frame(3_000_000) is None and r.frame(3_900_000) is None
    assert r.frame(4_000_000) is not None
    # AND a live transmitter that has gone quiet (the shell's judgement) is a lost link too
    assert r.frame(4_100_000, tx_alive=False) is None


@pytest.mark.parametrize("entry,why", [
    ({"sticks": {"roll": 0}}, "a time"),
    ({"t": 1, "sticks": {"elevator": 0}}, "not one of"),
    ({"t": 1, "sticks": {"throttle": 1.5}}, "must be in [0, 1]"),
    ({"t": 1, "ch": {"17": 1500}}, "channel 17 must be 1..16"),
    ({"t": 1, "ch": {"5": 3000}}, "pulse 3000 us"),
    ({"t": 1, "link": "off"}, "link must be true or false"),
    ({"t": 1, "lights": 1}, "unknown keys"),
], ids=["no time", "unknown stick", "throttle range", "channel", "pulse", "link", "unknown key"])
def test_a_bad_script_entry_is_refused_with_the_reason(entry, why):
    with pytest.raises(ValueError) as e:
        parse_event(entry)
    assert why in str(e.value)


def test_a_script_file_loads_in_time_order_and_a_broken_one_says_why(tmp_path):
    p = tmp_path / "rc.json"
    p.write_text(json.dumps([{"t": 5, "ch": {"6": 2000}}, {"t": 1, "sticks": {"yaw": 0.5}}]))
    assert [e.t_us for e in load_script(p)] == [1_000_000, 5_000_000]
    p.write_text("{not json")
    with pytest.raises(ValueError, match="RC script"):
        load_script(p)


def test_live_transmitter_frames_of_8_or_16_channels_are_taken_and_bad_ones_refused():
    r = RcRadio()
    r.set_channels([1600, 0, 1200, 0, 2000, 0, 0, 0])  # 0 leaves a channel as it is
    assert r.frame(0)[:5] == (1600, 1500, 1200, 1500, 2000)
    with pytest.raises(ValueError):
        r.set_channels([1500] * 5)
    with pytest.raises(ValueError):
        r.set_channels([1500] * 7 + [2500])


def test_rc_channels_carries_the_pulses_the_count_and_unused_channels():
    f = rc_fields((1500,) * 16, 12_345_678)
    assert f[0] == 12_345 and f[1] == 16 and f[2:18] == (1500,) * 16 and f[18:20] == (RC_UNUSED, RC_UNUSED)
    assert f[20] == 255
