"""The radio path (autopilot/commander/radio.py, autopilot/vehicle/radio_input.py): PX4's channel calibration,
switch thresholds and mode slots, the two-frame switch debounce, COM_RC_IN_MODE's source selection, the kill
switch's lockdown timer and the parameter rules refused at PARAM_SET. GIVEN / WHEN / THEN."""
from __future__ import annotations

import math

import pytest

from autopilot.commander.radio import (PARAMS, RC_SOURCE, ManualSelector, RadioMapper, RcFrame, SwitchLogic, Switches,
                                       calibrated, check_params, mode_slot, switch_on)
from autopilot.core.topics import Mode
from autopilot.vehicle.radio_input import RadioInput

DEFAULTS = {d.name: d.default for d in PARAMS} | {"COM_RC_LOSS_T": 0.5}
MAPPED = DEFAULTS | {"RC_MAP_ROLL": 1, "RC_MAP_PITCH": 2, "RC_MAP_THROTTLE": 3, "RC_MAP_YAW": 4, "RC_MAP_KILL_SW": 5,
                     "RC_MAP_ARM_SW": 6, "RC_MAP_FLTMODE": 7, "COM_FLTMODE1": 2, "COM_FLTMODE6": 5}


def frame(t_ms: int, *pulses: int) -> RcFrame:
    base = [1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000]
    base[:len(pulses)] = pulses
    return RcFrame(t_ms * 1000, tuple(base), 255)


def test_calibration_is_px4s_two_sided_scaling_with_dead_zone_and_reversal():
    # GIVEN PX4's defaults MIN 1000, TRIM 1500, MAX 2000, DZ 10 / THEN the ends, the centre and the dead zone read
    # -1, 0, +1 and 0, and a side scales linearly from the edge of the dead zone
    assert calibrated(1000, 1000, 1500, 2000, 1, 10) == -1.0 and calibrated(2000, 1000, 1500, 2000, 1, 10) == 1.0
    assert calibrated(1505, 1000, 1500, 2000, 1, 10) == 0.0 and calibrated(1500, 1000, 1500, 2000, 1, 10) == 0.0
    assert math.isclose(calibrated(1755, 1000, 1500, 2000, 1, 10), 245 / 490)
    # AND a pulse beyond the calibrated range is clamped; REV -1 negates
    assert calibrated(2150, 1000, 1500, 2000, 1, 10) == 1.0 and calibrated(850, 1000, 1500, 2000, -1, 10) == 1.0
    # AND an off-centre trim scales each side on its own
    assert calibrated(1100, 1000, 1100, 2000, 1, 0) == 0.0 and calibrated(1000, 1000, 1100, 2000, 1, 0) == -1.0


def test_switch_thresholds_and_the_six_mode_slots_are_px4s():
    # GIVEN RC_KILLSWITCH_TH 0.75 / THEN ON when 0.5 v + 0.5 > 0.75, i.e. above v = 0.5
    assert switch_on(1.0, 0.75) and not switch_on(0.4, 0.75) and switch_on(0.6, 0.75)
    # AND a negative threshold inverts the switch
    assert switch_on(-1.0, -0.75) and not switch_on(1.0, -0.75)
    # AND a six-position switch at the usual pulses (1000 ... 2000 in 200 µs steps) gives the six slots in order
    slots = [mode_slot(calibrated(p, 1000, 1500, 2000, 1, 10)) for p in (1000, 1200, 1400, 1600, 1800, 2000)]
    assert slots == [1, 2, 3, 4, 5, 6]
    # AND a two-position switch gives slots 1 and 6
    assert mode_slot(-1.0) == 1 and mode_slot(1.0) == 6


def test_sticks_are_mapped_and_the_throttle_spans_its_whole_channel():
    # GIVEN sticks on channels 1-4 / WHEN full right roll, half forward pitch, throttle at 75 %, yaw centred
    m = RadioMapper()
    m.configure(MAPPED)
    inp = m.update(frame(0, 2000, 1755, 1750, 1500))
    # THEN the ManualInput carries them, from the RC receiver's source, the throttle over 1000..2000 whatever TRIM
    assert inp is not None and inp.source == RC_SOURCE
    assert (inp.roll, inp.yaw) == (1.0, 0.0) and math.isclose(inp.pitch, 0.5) and math.isclose(inp.throttle, 0.75)
    # AND with the sticks unmapped (PX4's defaults, 0) there are no sticks, but there is a signal
    m.configure(DEFAULTS)
    assert m.update(frame(10, 2000)) is None and m.last_good_us == 10_000


def test_a_switch_changes_only_when_two_frames_in_a_row_agree():
    m = RadioMapper()
    m.configure(MAPPED)
    m.update(frame(0, 1500, 1500, 1000, 1500, 1000))
    m.update(frame(8, 1500, 1500, 1000, 1500, 1000))
    assert m.switches.kill is False
    # WHEN one frame says kill ON / THEN nothing yet (one bad frame is not a switch)
    m.update(frame(16, 1500, 1500, 1000, 1500, 2000))
    assert m.switches.kill is False
    m.update(frame(24, 1500, 1500, 1000, 1500, 1000))
    assert m.switches.kill is False
    # WHEN two frames say so / THEN the kill switch is ON
    m.update(frame(32, 1500, 1500, 1000, 1500, 2000))
    m.update(frame(40, 1500, 1500, 1000, 1500, 2000))
    assert m.switches.kill is True


def test_a_frame_of_fewer_than_four_channels_or_a_receiver_failsafe_is_no_signal():
    m = RadioMapper()
    m.configure(MAPPED | {"RC_FAILS_THR": 950})
    assert m.update(RcFrame(0, (1500, 1500, 1000), 255)) is None and m.last_good_us is None
    # GIVEN RC_FAILS_THR 950 µs / WHEN the receiver drives the throttle to 900 µs (its failsafe) / THEN no signal
    assert m.update(frame(8, 1500, 1500, 900, 1500)) is None and m.last_good_us is None
    assert m.update(frame(16, 1500, 1500, 1000, 1500)) is not None


def test_switch_edges_give_arm_disarm_kill_and_mode_actions():
    s = SwitchLogic()
    # GIVEN the arm switch ON from the first frame / THEN no edge: it does not arm
    assert [a.kind for a in s.update(Switches(False, True, 1), MAPPED)] == ["mode"]
    assert s.update(Switches(False, False, 1), MAPPED)[0].kind == "disarm"
    # WHEN it goes OFF → ON / THEN arm; kill ON → kill, and the lockdown holds when the channel disappears
    assert [a.kind for a in s.update(Switches(True, True, 1), MAPPED)] == ["kill", "arm"]
    assert s.update(Switches(None, None, None), MAPPED) == [] and s.killed
    assert [a.kind for a in s.update(Switches(False, True, 1), MAPPED)] == ["unkill"]
    # AND slot 6 asks for COM_FLTMODE6 = 5, Return; a slot without a mode asks nothing
    acts = s.update(Switches(False, True, 6), MAPPED)
    assert [(a.kind, a.mode) for a in acts] == [("mode", Mode.RTL)]
    assert s.update(Switches(False, True, 3), MAPPED) == []
    # AND as a button (COM_ARM_SWISBTN 1) a press toggles and a release does nothing
    b = SwitchLogic()
    btn = MAPPED | {"COM_ARM_SWISBTN": 1}
    b.update(Switches(None, False, None), btn)
    assert [a.kind for a in b.update(Switches(None, True, None), btn)] == ["toggle_arm"]
    assert b.update(Switches(None, False, None), btn) == []


@pytest.mark.parametrize("mode,order,expect", [
    (0, ["mavlink", "rc"], [False, True]),
    (1, ["rc", "mavlink"], [False, True]),
    (4, ["rc", "mavlink"], [False, False]),
    (3, ["mavlink", "rc", "mavlink"], [True, False, True]),  # keep first: RC never flies
    (2, ["mavlink", "rc", "mavlink"], [True, False, True]),  # fallback only once the current one is stale
    (5, ["mavlink", "rc", "mavlink"], [True, True, False]),  # RC priority
    (6, ["rc", "mavlink", "rc"], [True, True, False]),  # MAVLink priority
], ids=["RC only", "MAVLink only", "none", "keep first", "fallback", "RC priority", "MAVLink priority"])
def test_com_rc_in_mode_selects_the_source(mode, order, expect):
    sel = ManualSelector()
    sel.mode = mode
    got = [sel.offer(kind, k * 20_000) for k, kind in enumerate(order)]
    assert got == expect


def test_with_fallback_the_other_source_flies_once_the_current_one_is_lost():
    sel = ManualSelector()
    sel.mode = 2
    assert sel.offer("mavlink", 0) and not sel.offer("rc", 100_000)
    # WHEN MAVLink has been silent for COM_RC_LOSS_T (0.5 s) / THEN RC takes over
    assert sel.offer("rc", 600_000) and sel.current == "rc"


def test_the_kill_switch_disarms_after_com_kill_disarm_and_refuses_arming_meanwhile():
    r = RadioInput()
    r.configure(MAPPED)
    on = (1500, 1500, 1000, 1500, 2000, 1000, 1000, 1000)
    for k in range(2):
        r.frame(RcFrame(k * 8000, on, 255))
    assert r.killed and "kill switch engaged" in r.prearm_failures()
    # WHEN armed with the kill switch engaged / THEN the disarm comes at COM_KILL_DISARM (5 s), not before
    assert not r.kill_disarm_due(1_000_000, True) and not r.kill_disarm_due(5_999_000, True)
    assert r.kill_disarm_due(6_000_000, True)


def test_during_rc_calibration_only_the_kill_switch_acts():
    r = RadioInput()
    r.configure(MAPPED)
    r.calibrating = True
    arm_on = (1500, 1500, 1000, 1500, 2000, 2000, 1000, 1000)
    r.frame(RcFrame(0, (1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000), 255))
    r.frame(RcFrame(8000, (1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000), 255))
    r.frame(RcFrame(16000, arm_on, 255))
    inp, acts = r.frame(RcFrame(24000, arm_on, 255))
    assert inp is None and [a.kind for a in acts] == ["kill"]
    assert "RC calibration in progress" in r.prearm_failures()


def test_a_mapped_channel_the_receiver_does_not_send_is_a_prearm_failure():
    r = RadioInput()
    r.configure(MAPPED | {"RC_MAP_ARM_SW": 12})
    r.frame(frame(0))
    assert "RC: RC_MAP_ARM_SW channel 12 missing (the receiver sends 8)" in r.prearm_failures()
    # AND RC only without any signal is a failure too; MAVLink only never asks about the radio
    r2 = RadioInput()
    r2.configure(DEFAULTS | {"COM_RC_IN_MODE": 0})
    assert "RC: no signal (COM_RC_IN_MODE 0, RC only)" in r2.prearm_failures()
    r3 = RadioInput()
    r3.configure(DEFAULTS | {"COM_RC_IN_MODE": 1})
    r3.frame(frame(0))
    assert r3.prearm_failures() == []


@pytest.mark.parametrize("change,why", [
    ({"RC_MAP_KILL_SW": 3, "RC_MAP_THROTTLE": 3}, "both on channel 3"),
    ({"RC5_MIN": 1600, "RC5_TRIM": 1700, "RC5_MAX": 1500}, "RC5_MIN 1600 us must be below RC5_MAX"),
    ({"RC2_TRIM": 2100, "RC2_MAX": 2000}, "RC2_TRIM 2100 us must lie within"),
    ({"RC_CHAN_CNT": 8, "RC_MAP_ARM_SW": 9}, "calibrated with 8 channels"),
    ({"RC1_REV": 0.5}, "RC1_REV must be -1"),
    ({"COM_FLTMODE2": 6}, "(Acro) is not a mode of this vehicle"),
    ({"COM_FLTMODE2": 9}, "is not a PX4 mode number this vehicle flies"),
], ids=["kill on throttle", "min above max", "trim outside", "missing channel", "half reversed", "acro", "nine"])
def test_radio_parameters_that_cannot_work_are_refused_with_the_reason(change, why):
    with pytest.raises(ValueError, match=None) as e:
        check_params(MAPPED | change)
    assert why in str(e.value)
    check_params(MAPPED)  # and the mapped defaults are fine


def test_the_kill_switch_stops_and_refuses_a_motor_test_on_the_bench():
    from trirotor_sitl.inprocess import InProcessSitl
    from simulator.rc import RcRadio
    # GIVEN a vehicle on the bench, disarmed, with the radio on and motor 1 under test at 30 %
    radio = RcRadio()
    s = InProcessSitl(seed=1, params=MAPPED, radio=radio)
    v = s.vehicle
    s.run(3.0)
    assert v.requests.motor_test(1, 0.3, 3.0).result == 0
    s.run(0.1)
    assert s.last.actuators.rotor_speed_cmd[0] > 0.0
    # WHEN the kill switch is flipped / THEN the motor stops within 20 ms (two frames, a cycle) and a new test is
    # refused
    radio.set_pulse(5, 2000)
    s.run(0.02)
    assert s.last.actuators.rotor_speed_cmd == (0.0, 0.0, 0.0)
    r = v.requests.motor_test(1, 0.3, 3.0)
    assert r.result != 0 and "kill switch engaged" in r.reason
