"""Stick override of the automatic modes (autopilot/commander/stick_override.py; PX4's COM_RC_OVERRIDE and
COM_RC_STICK_OV), GIVEN / WHEN / THEN."""
from __future__ import annotations

import pytest

from autopilot.commander.stick_override import StickMovement, overrides
from autopilot.core.topics import ManualInput, Mode

OV = 0.30  # COM_RC_STICK_OV 30 %


def sticks(t_s: float, pitch=0.0, roll=0.0, throttle=0.5, yaw=0.0) -> ManualInput:
    return ManualInput(round(t_s * 1e6), pitch, roll, throttle, yaw, 0, (245, 190))


def test_a_deliberate_movement_is_seen_and_a_slow_trim_or_a_held_stick_is_not():
    m = StickMovement()
    # GIVEN centred sticks at 20 Hz for 2 s / THEN nothing moves
    assert not any(m.update(sticks(k * 0.05), OV, True) for k in range(40))
    # WHEN the pitch stick goes to 0.4 in 0.2 s / THEN that is a movement (more than 30 % within a second)
    got = [m.update(sticks(2.0 + k * 0.05, pitch=x), OV, True) for k, x in enumerate((0.1, 0.2, 0.28, 0.4), 1)]
    assert got == [False, False, False, True]
    # AND holding it there is not a movement again
    assert not any(m.update(sticks(2.25 + k * 0.05, pitch=0.4), OV, True) for k in range(40))
    # AND a trim of 0.1 every second (slow, 0.6 in all) never is: at most 0.2 within any one second
    m2 = StickMovement()
    assert not any(m2.update(sticks(k * 0.05, roll=0.1 * (k // 20)), OV, True) for k in range(120))


def test_the_throttle_counts_double_unless_ignored_and_stale_sticks_forget():
    m = StickMovement()
    m.update(sticks(0.0), OV, True)
    # GIVEN throttle 0.5 → 0.66 (16 % of its [0, 1] range, 32 % as PX4 scales it)
    assert m.update(sticks(0.1, throttle=0.66), OV, True)
    # WHEN the throttle bit says ignore it (COM_RC_OVERRIDE bit 2) THEN the same movement is nothing
    m.reset()
    m.update(sticks(0.0), OV, False)
    assert not m.update(sticks(0.1, throttle=0.66), OV, False)
    # AND sticks going stale (None) forget the history: the next sample starts afresh
    assert not m.update(None, OV, True) and not m.update(sticks(0.2, pitch=0.9), OV, True)


@pytest.mark.parametrize("mode", [Mode.MISSION, Mode.HOLD, Mode.RTL, Mode.LAND, Mode.TAKEOFF, Mode.GOTO])
def test_the_automatic_modes_are_overridden_by_default(mode):
    # GIVEN PX4's default COM_RC_OVERRIDE 1 WHEN the sticks move airborne THEN the pilot takes over
    assert overrides(mode, True, True, 1)
    # AND never on the ground, without a movement, or with the bit cleared
    assert not overrides(mode, False, True, 1) and not overrides(mode, True, False, 1)
    assert not overrides(mode, True, True, 0) and not overrides(mode, True, True, 2)


def test_offboard_only_with_its_bit_and_the_manual_and_stick_adjusted_modes_never():
    # (PX4 clears the auto flag of follow-me and orbit: there the sticks adjust the mode)
    assert not overrides(Mode.OFFBOARD, True, True, 1) and overrides(Mode.OFFBOARD, True, True, 2)
    for mode in (Mode.POSCTL, Mode.ALTCTL, Mode.STABILIZED, Mode.ORBIT, Mode.FOLLOW, Mode.TERMINATION):
        assert not overrides(mode, True, True, 7), mode
