"""The scripted flight (GIVEN / WHEN / THEN): arm and take off once the checks pass, land after the hold time;
the pre-arm checks are asked only while the script still waits to take off."""
from __future__ import annotations

import pytest

from autopilot.commander.script import FlightScript, ScriptRequest
from autopilot.core.topics import Mode


def test_takeoff_waits_for_the_checks_then_lands_after_the_hold_time():
    s = FlightScript(2.0, land_after_s=5.0)
    # GIVEN checks that fail: nothing is asked
    assert s.next_request(0, lambda: False, Mode.HOLD) is None
    # WHEN they pass: arm and take off, accepted at t = 1 s
    assert s.next_request(1_000_000, lambda: True, Mode.HOLD) is ScriptRequest.ARM_AND_TAKEOFF
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 1_000_000, True)
    # THEN land comes only after 5 s in HOLD, and only once
    assert s.next_request(5_900_000, lambda: True, Mode.HOLD) is None
    assert s.next_request(6_100_000, lambda: True, Mode.TAKEOFF) is None
    assert s.next_request(6_100_000, lambda: True, Mode.HOLD) is ScriptRequest.LAND
    s.done(ScriptRequest.LAND, 6_100_000, True)
    assert s.next_request(7_000_000, lambda: True, Mode.HOLD) is None


def test_the_checks_are_not_evaluated_once_the_takeoff_was_accepted():
    s = FlightScript(1.0)
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 0, True)

    def checks() -> bool:
        raise AssertionError("pre-arm checks evaluated after takeoff")

    for t in range(0, 10_000_000, 4_000):
        assert s.next_request(t, checks, Mode.HOLD) is None


def test_a_refused_takeoff_is_asked_again():
    s = FlightScript(1.0)
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 0, False)
    assert s.next_request(4_000, lambda: True, Mode.HOLD) is ScriptRequest.ARM_AND_TAKEOFF


@pytest.mark.parametrize("alt, land", [(0.0, 0.0), (-1.0, 0.0), (1.0, -1.0), (float("nan"), 0.0)])
def test_bad_script_arguments_are_refused(alt, land):
    with pytest.raises(ValueError):
        FlightScript(alt, land)
