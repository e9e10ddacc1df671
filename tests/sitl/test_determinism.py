"""Determinism by contract (GIVEN / WHEN / THEN): a scripted flight in lockstep gives byte-identical truth and
flight logs for the same seed at any speed factor and either CPU placement (docs/architecture.md §8)."""
from __future__ import annotations

import pytest

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

FLIGHT = ("--auto-takeoff", "1.0", "--auto-land-after", "3", "--duration", "15", "--disturbance", "torque",
          "--wind", "1,0.5,0", "--gust", "0.5")


def _fly(trirotor_sitl, speed: float, placement: str) -> tuple[bytes, bytes]:
    run = trirotor_sitl(*FLIGHT, "--cpu-placement", placement, speed=speed, seed=7)
    assert run.proc.wait(timeout=120) == 0, run.output_tail()
    return (run.log_dir / "truth.csv").read_bytes(), (run.log_dir / "flight.csv").read_bytes()


def test_a_scripted_flight_is_byte_identical_at_any_speed_and_placement(trirotor_sitl):
    # GIVEN seed 7 with wind, gusts and the paper's disturbance; WHEN the same scripted flight (auto-takeoff to
    # 1 m, land after 3 s, 15 s simulated) runs as fast as possible on one core, and at 1x split over two cores
    fast = _fly(trirotor_sitl, 0.0, "same")
    real = _fly(trirotor_sitl, 1.0, "split")
    # THEN both logs are byte-identical, and they record a flight (not two empty files)
    assert len(fast[0]) > 10_000 and len(fast[1]) > 10_000
    assert b"takeoff" in fast[1] and b"landed" in fast[1]
    assert fast[0] == real[0], "truth.csv differs between speed factors / placements"
    assert fast[1] == real[1], "flight.csv differs between speed factors / placements"
    # AND another seed gives another flight (the comparison can fail)
    other = trirotor_sitl(*FLIGHT, speed=0.0, seed=8)
    assert other.proc.wait(timeout=120) == 0
    assert (other.log_dir / "truth.csv").read_bytes() != fast[0]
