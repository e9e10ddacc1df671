"""Stick override (PX4's COM_RC_OVERRIDE, default on for the automatic modes), the whole stack in one process,
judged on truth (GIVEN / WHEN / THEN): a pilot who moves the sticks during a Goto takes over in Position mode and
the vehicle stops going where the automatic mode was taking it. Before, a stick deflection in an automatic mode
did nothing."""
from __future__ import annotations

import math

import pytest

from autopilot.core.topics import ManualInput, Mode
from tests.integration.test_goto_inprocess import ALT_M, ne, reposition
from trirotor_sitl.inprocess import InProcessSitl


def fly_with_sticks(s: InProcessSitl, seconds: float, pitch: float = 0.0) -> None:
    """Step for ``seconds`` with the sticks sent at 20 Hz (MAVSDK's manual-control rate), throttle centred."""
    for k in range(round(seconds / 0.004)):
        if k % 12 == 0:
            s.vehicle.manual_input(ManualInput(s.time_us, pitch, 0.0, 0.5, 0.0, 0, (245, 190)))
        s.step()


@pytest.mark.slow
@pytest.mark.parametrize("bits,taken_over", [(1, True), (0, False)], ids=["default", "COM_RC_OVERRIDE=0"])
def test_moving_the_sticks_in_a_goto_hands_the_vehicle_to_the_pilot(bits, taken_over):
    # GIVEN a vehicle hovering at 10 m with centred sticks streaming, then flying a Goto 60 m east
    s = InProcessSitl(seed=5, params={"COM_RC_OVERRIDE": bits})
    v = s.vehicle
    assert s.run_until(lambda s: v.time_us > 0 and not v.prearm_failures(), 30.0)
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(ALT_M).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD, 40.0)
    fly_with_sticks(s, 2.0)
    assert reposition(s, 0.0, 60.0).result == 0
    fly_with_sticks(s, 4.0)
    assert s.vehicle.snapshot().mode is Mode.GOTO
    # WHEN the pilot pulls the pitch stick fully back for 1 s (brake, fly backwards), then lets go for 8 s
    fly_with_sticks(s, 1.0, pitch=-1.0)
    mode_after = s.vehicle.snapshot().mode
    fly_with_sticks(s, 8.0)
    east = ne(s)[1]
    # THEN (default) the vehicle is in Position mode at once and holds well short of the Goto target; with the
    # override off it stays in Goto and gets there
    if taken_over:
        assert mode_after is Mode.POSCTL and s.vehicle.snapshot().mode is Mode.POSCTL
        assert any("pilot took over using sticks" in e.text for e in s.events)
        assert east < 40.0, east
    else:
        assert mode_after is Mode.GOTO and s.vehicle.snapshot().mode is Mode.GOTO
        assert math.isclose(east, 60.0, abs_tol=2.0), east
