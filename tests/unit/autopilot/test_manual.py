"""MANUAL_CONTROL decoding, the pilot arbiter and RC_CHANNELS (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import ManualInput
from autopilot.mavlink.manual import INT16_MAX, ManualArbiter, decode_manual_control, rc_channels

OUR_SYSID = 1


def manual(x=0, y=0, z=500, r=0, buttons=0, target=OUR_SYSID, src=(245, 190), buttons2=0):
    """A MANUAL_CONTROL as MAVSDK sends it (x·1000, …, target = the vehicle), through the wire."""
    msg = m.MAVLink_manual_control_message(target, x, y, z, r, buttons, buttons2)
    buf = msg.pack(m.MAVLink(None, srcSystem=src[0], srcComponent=src[1]))
    return m.MAVLink(None).parse_buffer(buf)[0]


def inp(t_us: int, src=(245, 190)) -> ManualInput:
    return ManualInput(t_us, 0.0, 0.0, 0.5, 0.0, 0, src)


def test_axes_map_to_pitch_roll_throttle_yaw():
    # GIVEN MAVSDK set_manual_control_input(0.5, -0.25, 0.75, 1.0)
    d = decode_manual_control(manual(500, -250, 750, 1000, buttons=5), 3_000_000, OUR_SYSID)
    # THEN x → pitch, y → roll, z → throttle 0..1, r → yaw, stamped with the arrival time and the sender
    i = d.input
    assert d.reason == "" and d.notes == ()
    assert (i.pitch, i.roll, i.throttle, i.yaw) == (0.5, -0.25, 0.75, 1.0)
    assert i.time_us == 3_000_000 and i.source == (245, 190) and i.buttons == 5


def test_buttons2_are_the_upper_sixteen_buttons():
    d = decode_manual_control(manual(buttons=1, buttons2=2), 0, OUR_SYSID)
    assert d.input.buttons == 1 | (2 << 16)


@pytest.mark.parametrize("axis,field,centre", [("x", "pitch", 0.0), ("y", "roll", 0.0), ("z", "throttle", 0.5),
                                               ("r", "yaw", 0.0)])
def test_an_invalid_axis_reads_as_centred_and_says_so(axis, field, centre):
    kw = {"x": 300, "y": 300, "z": 800, "r": 300}
    kw[axis] = INT16_MAX
    d = decode_manual_control(manual(**kw), 0, OUR_SYSID)
    assert d.reason == "" and getattr(d.input, field) == centre
    assert len(d.notes) == 1 and f"axis {axis} invalid" in d.notes[0]


@pytest.mark.parametrize("kw,needle", [({"x": 1001}, "axis x outside"), ({"y": -1001}, "axis y outside"),
                                       ({"r": 2000}, "axis r outside"), ({"z": -1}, "axis z outside 0..1000"),
                                       ({"z": 1001}, "axis z outside 0..1000")])
def test_values_out_of_range_are_refused(kw, needle):
    d = decode_manual_control(manual(**kw), 0, OUR_SYSID)
    assert d.input is None and needle in d.reason


def test_target_must_be_us_or_broadcast():
    assert decode_manual_control(manual(target=0), 0, OUR_SYSID).input is not None
    d = decode_manual_control(manual(target=7), 0, OUR_SYSID)
    assert d.input is None and "target 7" in d.reason


# ---------------------------------------------------------------------------------------------- arbiter
def test_the_first_source_takes_control_silently():
    a = ManualArbiter()
    assert a.update(inp(0)) == () and a.source == (245, 190)


def test_a_second_source_while_the_first_is_fresh_takes_over_with_one_event():
    # GIVEN sys 245 sending at 50 Hz
    a = ManualArbiter()
    for k in range(10):
        a.update(inp(k * 20_000))
    # WHEN sys 250 comp 1 starts sending 20 ms later
    ev = a.update(inp(200_000, (250, 1)))
    # THEN it wins, with one event naming it
    assert a.source == (250, 1) and len(ev) == 1
    assert ev[0].text == "manual control taken over by sys 250 comp 1" and ev[0].time_us == 200_000
    # and its following messages say nothing more
    assert a.update(inp(220_000, (250, 1))) == ()


def test_two_senders_flapping_do_not_repeat_the_announcement():
    a = ManualArbiter()
    a.update(inp(0))
    events = []
    for k in range(1, 50):
        events += a.update(inp(k * 10_000, (245, 190) if k % 2 == 0 else (250, 1)))
    # last sender wins each time; one takeover announced
    assert [e.text for e in events] == ["manual control taken over by sys 250 comp 1"]
    assert a.source == (250, 1)


def test_a_new_source_after_the_old_one_went_stale_is_not_a_takeover():
    a = ManualArbiter()
    a.update(inp(0))
    assert a.update(inp(600_000, (250, 1))) == () and a.source == (250, 1)


def test_a_source_returning_after_silence_takes_over_again_with_an_event():
    a = ManualArbiter()
    a.update(inp(0, (250, 1)))
    a.update(inp(100_000))  # 245 takes over
    for k in range(2, 60):
        a.update(inp(k * 50_000))  # 245 keeps sending for ~3 s; 250 is long silent
    ev = a.update(inp(3_010_000, (250, 1)))
    assert [e.text for e in ev] == ["manual control taken over by sys 250 comp 1"]


def test_current_input_expires_after_half_a_second():
    a = ManualArbiter()
    assert a.current(0) is None and a.age_s(0) is None
    a.update(inp(1_000_000))
    assert a.current(1_499_999) is not None and a.current(1_500_000) is None
    assert a.age_s(1_250_000) == pytest.approx(0.25) and a.latest.time_us == 1_000_000


# ---------------------------------------------------------------------------------------------- RC_CHANNELS
def test_rc_channels_are_pwm_roll_pitch_throttle_yaw_and_pack():
    # GIVEN full right roll, half forward pitch, throttle 0.25, full left yaw
    msg = rc_channels(ManualInput(0, 0.5, 1.0, 0.25, -1.0, 0, (245, 190)), time_boot_ms=1234)
    # THEN channels 1-4 are PWM in PX4's default order, the rest unused, rssi unknown
    assert (msg.chan1_raw, msg.chan2_raw, msg.chan3_raw, msg.chan4_raw) == (2000, 1750, 1250, 1000)
    assert msg.chancount == 4 and msg.rssi == 255 and msg.chan5_raw == 65535 and msg.chan18_raw == 65535
    back = m.MAVLink(None).parse_buffer(msg.pack(m.MAVLink(None, srcSystem=1, srcComponent=1)))[0]
    assert back.get_type() == "RC_CHANNELS" and back.time_boot_ms == 1234 and back.chan2_raw == 1750


def test_rc_channels_centre_is_1500_and_throttle_zero_is_1000():
    msg = rc_channels(ManualInput(0, 0.0, 0.0, 0.0, 0.0, 0, (245, 190)), 0)
    assert (msg.chan1_raw, msg.chan2_raw, msg.chan3_raw, msg.chan4_raw) == (1500, 1500, 1000, 1500)
