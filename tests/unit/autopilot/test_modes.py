"""Flight modes on MAVLink: PX4 custom modes, base_mode flags, DO_SET_MODE decoding, standard modes and MAVProxy's
mode names (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import Mode
from autopilot.core.types import Result
from autopilot.mavlink import modes
from autopilot.mavlink.modes import custom_mode, mode_from_custom, split_custom_mode


def wire(msg):
    buf = msg.pack(m.MAVLink(None, srcSystem=1, srcComponent=1))
    return m.MAVLink(None).parse_buffer(buf)[0]


@pytest.mark.parametrize("mode,word", [
    (Mode.STABILIZED, 0x00070000), (Mode.ALTCTL, 0x00020000), (Mode.POSCTL, 0x00030000), (Mode.ORBIT, 0x01030000),
    (Mode.TAKEOFF, 0x02040000), (Mode.HOLD, 0x03040000), (Mode.MISSION, 0x04040000), (Mode.RTL, 0x05040000),
    (Mode.LAND, 0x06040000), (Mode.FOLLOW, 0x08040000), (Mode.OFFBOARD, 0x00060000),
    (Mode.TERMINATION, 0x00010000),
])
def test_custom_mode_is_px4s_encoding(mode, word):
    assert custom_mode(mode) == word


def test_every_mode_has_an_encoding():
    assert set(modes.MODES) == set(Mode)


@pytest.mark.parametrize("main,sub,mode", [
    (1, 0, Mode.STABILIZED), (7, 0, Mode.STABILIZED), (2, 0, Mode.ALTCTL), (3, 0, Mode.POSCTL),
    (3, 1, Mode.POSCTL),  # ORBIT is never selected by DO_SET_MODE: PX4 falls to POSCTL
    (3, 2, None),  # POSITION_SLOW: not on this vehicle
    (4, 0, Mode.MISSION), (4, 1, None), (4, 2, Mode.TAKEOFF), (4, 3, Mode.HOLD), (4, 4, Mode.MISSION),
    (4, 5, Mode.RTL), (4, 6, Mode.LAND), (4, 7, None), (4, 8, Mode.FOLLOW), (4, 9, None), (4, 42, None),
    (5, 0, None), (6, 0, Mode.OFFBOARD), (8, 0, None), (10, 0, None), (0, 0, None),
])
def test_do_set_mode_follows_px4s_rules(main, sub, mode):
    assert mode_from_custom(main, sub) is mode


@pytest.mark.parametrize("mode", [md for md in Mode if modes.is_user_selectable(md)])
def test_every_selectable_mode_round_trips_through_do_set_mode(mode):
    assert mode_from_custom(*split_custom_mode(custom_mode(mode))) is mode


def test_orbit_and_termination_are_not_selectable_by_mode_commands():
    assert not modes.is_user_selectable(Mode.ORBIT) and not modes.is_user_selectable(Mode.TERMINATION)
    assert Mode.ORBIT not in {mode_from_custom(mn, s) for mn in range(12) for s in range(12)}
    assert Mode.TERMINATION not in {mode_from_custom(mn, s) for mn in range(12) for s in range(12)}


@pytest.mark.parametrize("mode,flags", [
    (Mode.STABILIZED, 64 | 16), (Mode.ALTCTL, 64 | 16), (Mode.POSCTL, 64 | 16 | 8), (Mode.ORBIT, 64 | 16 | 8),
    (Mode.TAKEOFF, 4 | 8 | 16), (Mode.HOLD, 28), (Mode.MISSION, 28), (Mode.RTL, 28), (Mode.LAND, 28),
    (Mode.FOLLOW, 28), (Mode.OFFBOARD, 28), (Mode.TERMINATION, 64),
])
def test_base_mode_carries_px4s_flags(mode, flags):
    assert modes.base_mode(mode, armed=False) == 1 | flags
    assert modes.base_mode(mode, armed=True) == 1 | flags | 128


# ---------------------------------------------------------------------------------------------- MAVProxy
def test_mavproxy_names_are_exactly_pymavlinks_px4_map():
    assert set(modes.MAVPROXY_NAMES) == set(mavutil.px4_map)


@pytest.mark.parametrize("name", sorted(mavutil.px4_map))
def test_a_mavproxy_mode_command_selects_the_mode_we_say(name):
    # GIVEN MAVProxy's "mode NAME" (DO_SET_MODE with px4_map's base mode, main, sub)
    base, main, sub = mavutil.px4_map[name]
    # THEN the custom-mode flag is set and the decoded mode is the one listed
    assert base & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert mode_from_custom(main, sub) is modes.MAVPROXY_NAMES[name]


@pytest.mark.parametrize("mode", [md for md in Mode if md is not Mode.GOTO])
def test_mavproxy_names_every_mode_from_the_heartbeat(mode):
    hb = m.MAVLink_heartbeat_message(m.MAV_TYPE_TRICOPTER, m.MAV_AUTOPILOT_PX4, modes.base_mode(mode, True),
                                     custom_mode(mode), m.MAV_STATE_ACTIVE, 3)
    assert mavutil.mode_string_v10(wire(hb)) == modes.mavproxy_name(mode) != "UNKNOWN"


def test_goto_is_px4s_auto_sub_mode_21_which_pymavlink_does_not_name_yet():
    # GIVEN PX4's multicopter Goto mode (2026): AUTO (4) sub-mode 21, newer than pymavlink 2.4's PX4 names
    hb = m.MAVLink_heartbeat_message(m.MAV_TYPE_TRICOPTER, m.MAV_AUTOPILOT_PX4, modes.base_mode(Mode.GOTO, True),
                                     custom_mode(Mode.GOTO), m.MAV_STATE_ACTIVE, 3)
    # THEN the heartbeat carries 4/21 with the auto flags, MAVProxy shows what it shows for PX4's Goto, and
    # DO_SET_MODE 4/21 decodes to it (to be denied with the way in: it needs a target)
    assert modes.split_custom_mode(custom_mode(Mode.GOTO)) == (4, 21)
    assert modes.base_mode(Mode.GOTO, False) == 1 | 4 | 8 | 16
    assert mavutil.mode_string_v10(wire(hb)) == modes.mavproxy_name(Mode.GOTO) == "UNKNOWN"
    assert mode_from_custom(4, 21) is Mode.GOTO and not modes.is_user_selectable(Mode.GOTO)
    assert modes.custom_mode(Mode.GOTO, px4=False) == modes.ACM_GUIDED


@pytest.mark.parametrize("mode", [md for md in Mode if modes.is_user_selectable(md)])
def test_mavproxy_can_set_every_selectable_mode_by_the_name_it_shows(mode):
    name = modes.mavproxy_name(mode)
    assert modes.MAVPROXY_NAMES[name] is mode


# ---------------------------------------------------------------------------------------------- standard modes
@pytest.mark.parametrize("mode,std", [
    (Mode.POSCTL, 1), (Mode.ORBIT, 2), (Mode.ALTCTL, 4), (Mode.RTL, 5), (Mode.MISSION, 6), (Mode.LAND, 7),
    (Mode.TAKEOFF, 8), (Mode.STABILIZED, 0), (Mode.HOLD, 0), (Mode.OFFBOARD, 0), (Mode.FOLLOW, 0),
    (Mode.TERMINATION, 0), (Mode.GOTO, 0),
])
def test_standard_mode_mapping_is_px4s(mode, std):
    assert modes.standard_mode(mode) == std


@pytest.mark.parametrize("param1,mode", [(1.0, Mode.POSCTL), (4.0, Mode.ALTCTL), (5.0, Mode.RTL),
                                         (6.0, Mode.MISSION), (7.0, Mode.LAND), (8.0, Mode.TAKEOFF)])
def test_do_set_standard_mode_selects_the_mode(param1, mode):
    r = modes.decode_set_standard_mode(param1)
    assert r.mode is mode and r.result == Result.ACCEPTED and r.reason == ""


@pytest.mark.parametrize("param1", [0.0, 3.0, 9.0, 1.5, math.nan, -1.0])
def test_do_set_standard_mode_unsupported_fails_as_px4(param1):
    r = modes.decode_set_standard_mode(param1)
    assert r.mode is None and r.result == Result.FAILED and "not supported" in r.reason


def test_do_set_standard_mode_orbit_is_denied_with_the_way_in():
    r = modes.decode_set_standard_mode(2.0)
    assert r.mode is None and r.result == Result.DENIED and "DO_ORBIT" in r.reason


def test_available_modes_lists_every_mode_once_and_packs():
    # WHEN all modes are requested (REQUEST_MESSAGE 435, param2 0)
    msgs = [wire(x) for x in modes.available_modes(0)]
    # THEN one message per mode, 1-based, each naming its count, custom mode and properties
    assert [x.mode_index for x in msgs] == list(range(1, len(modes.AVAILABLE) + 1))
    assert all(x.get_msgId() == m.MAVLINK_MSG_ID_AVAILABLE_MODES and x.number_modes == 13 for x in msgs)
    assert sorted(x.custom_mode for x in msgs) == sorted(custom_mode(md) for md in modes.AVAILABLE)
    assert len({x.custom_mode for x in msgs}) == 13 and set(modes.AVAILABLE) == set(Mode)
    by_mode = {md: x for md, x in zip(modes.AVAILABLE, msgs)}
    # standard modes carry no name; the others PX4's names
    assert by_mode[Mode.POSCTL].standard_mode == 1 and by_mode[Mode.POSCTL].mode_name == ""
    assert {md: by_mode[md].mode_name for md in (Mode.STABILIZED, Mode.OFFBOARD, Mode.HOLD, Mode.FOLLOW,
                                                  Mode.TERMINATION)} == {
        Mode.STABILIZED: "Stabilized", Mode.OFFBOARD: "Offboard", Mode.HOLD: "Hold", Mode.FOLLOW: "Follow Target",
        Mode.TERMINATION: "Termination"}
    assert by_mode[Mode.ORBIT].properties & modes.PROPERTY_NOT_USER_SELECTABLE
    assert by_mode[Mode.TERMINATION].properties & modes.PROPERTY_NOT_USER_SELECTABLE
    assert by_mode[Mode.GOTO].properties & modes.PROPERTY_NOT_USER_SELECTABLE and by_mode[Mode.GOTO].mode_name == "Goto"
    assert by_mode[Mode.MISSION].properties == modes.PROPERTY_AUTO_MODE
    assert by_mode[Mode.POSCTL].properties == 0 and by_mode[Mode.STABILIZED].properties == 0


def test_available_modes_by_index_and_out_of_range():
    everything = modes.available_modes(0)
    assert modes.available_modes(3)[0].to_dict() == everything[2].to_dict()
    assert modes.available_modes(14) == () and modes.available_modes(-1) == ()


def test_current_mode_packs_with_the_intended_mode():
    # GIVEN a failsafe flying RTL while the user asked for POSCTL
    msg = wire(modes.current_mode(Mode.RTL, intended=Mode.POSCTL))
    assert msg.get_msgId() == m.MAVLINK_MSG_ID_CURRENT_MODE
    assert (msg.standard_mode, msg.custom_mode, msg.intended_custom_mode) == (5, 0x05040000, 0x00030000)
    # and without a failsafe the intention is the mode itself
    plain = modes.current_mode(Mode.OFFBOARD)
    assert (plain.standard_mode, plain.custom_mode, plain.intended_custom_mode) == (0, 0x60000, 0x60000)


# ---------------------------------------------------------------------------------------------- GENERIC identity
ACM_NAMES = {Mode.STABILIZED: "STABILIZE", Mode.ALTCTL: "ALT_HOLD", Mode.MISSION: "AUTO", Mode.OFFBOARD: "GUIDED",
             Mode.TAKEOFF: "GUIDED", Mode.HOLD: "LOITER", Mode.RTL: "RTL", Mode.ORBIT: "CIRCLE", Mode.LAND: "LAND",
             Mode.POSCTL: "POSHOLD", Mode.FOLLOW: "FOLLOW", Mode.TERMINATION: "Mode(255)", Mode.GOTO: "GUIDED"}


@pytest.mark.parametrize("mode", list(Mode))
def test_a_generic_heartbeat_is_named_by_ardupilots_tricopter_map(mode):
    # GIVEN the GENERIC identity's HEARTBEAT for a mode
    hb = m.MAVLink_heartbeat_message(m.MAV_TYPE_TRICOPTER, m.MAV_AUTOPILOT_GENERIC, modes.base_mode(mode, True),
                                     custom_mode(mode, px4=False), m.MAV_STATE_ACTIVE, 3)
    # THEN pymavlink (MAVProxy, DroneKit) names it with ArduCopter's name for the nearest mode
    assert mavutil.mode_string_v10(wire(hb)) == ACM_NAMES[mode]


@pytest.mark.parametrize("name,number", sorted(mavutil.mode_mapping_byname(m.MAV_TYPE_TRICOPTER).items()))
def test_every_ardupilot_mode_name_selects_the_mode_of_that_name_or_nothing(name, number):
    # GIVEN MAVProxy's "mode NAME" for a GENERIC tricopter: DO_SET_MODE(CUSTOM_MODE_ENABLED, number)
    got = modes.mode_from_set_mode(float(number), 0.0, px4=False)
    # THEN it is the mode shown under that name (GUIDED: OFFBOARD, which a caller without a stream makes HOLD)
    want = {v: k for k, v in ACM_NAMES.items() if k not in (Mode.TAKEOFF, Mode.TERMINATION, Mode.GOTO)}.get(name)
    assert got is want


def test_generic_decoding_refuses_non_integers_and_nan():
    assert modes.mode_from_set_mode(math.nan, 0.0, px4=False) is None
    assert modes.mode_from_set_mode(5.5, 0.0, px4=False) is None
    assert modes.mode_from_set_mode(3.0, math.nan) is None


def test_set_mode_words_decode_per_identity():
    assert modes.mode_from_custom_word(custom_mode(Mode.RTL)) is Mode.RTL
    assert modes.mode_from_custom_word(custom_mode(Mode.RTL, px4=False), px4=False) is Mode.RTL
    assert modes.mode_from_custom_word(0x05040000, px4=False) is None  # a PX4 word means nothing to GENERIC


def test_generic_available_modes_carry_the_ardupilot_numbers():
    msgs = modes.available_modes(0, px4=False)
    by_number = {x.custom_mode for x in msgs if not x.properties & modes.PROPERTY_NOT_USER_SELECTABLE}
    assert by_number == {0, 2, 3, 4, 5, 6, 9, 16, 23}  # TAKEOFF shares GUIDED's 4 and is not selectable by it
