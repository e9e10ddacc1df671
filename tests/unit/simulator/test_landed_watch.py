"""The end of a scripted run (GIVEN / WHEN / THEN): armed once, then disarmed on the ground for the set time."""
from __future__ import annotations

from simulator.core import LandedWatch


def test_the_run_is_over_only_after_a_flight_and_the_set_time_disarmed_on_the_ground():
    w = LandedWatch(1.0)
    asked = []

    def ground(v: bool):
        def f() -> bool:
            asked.append(v)
            return v
        return f
    # GIVEN a vehicle that never armed: never over, and the ground is not even asked
    assert not w.over(0, False, ground(True)) and not w.over(5_000_000, False, ground(True)) and asked == []
    # WHEN it arms, flies, then disarms still in the air (a motor cut): not over
    assert not w.over(6_000_000, True, ground(False))
    assert not w.over(7_000_000, False, ground(False)) and w.disarmed_at_us is None
    # AND disarmed on the ground: over 1 s later, not before
    assert not w.over(8_000_000, False, ground(True)) and w.disarmed_at_us == 8_000_000
    assert not w.over(8_996_000, False, ground(True))
    assert w.over(9_000_000, False, ground(True))
    # AND arming again resets it
    assert not w.over(9_004_000, True, ground(True)) and w.disarmed_at_us is None
