"""Determinism by contract (GIVEN / WHEN / THEN): a scripted flight in lockstep gives byte-identical truth and
flight logs (truth.csv, flight.csv, truth.ulg) for the same seed at any speed factor and either CPU placement
(docs/architecture.md §8)."""
from __future__ import annotations

import pytest

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

FLIGHT = ("--auto-takeoff", "1.0", "--auto-land-after", "3", "--duration", "15", "--disturbance", "torque",
          "--wind", "1,0.5,0", "--gust", "0.5")


def _fly(trirotor_sitl, speed: float, placement: str) -> tuple[bytes, bytes, bytes]:
    run = trirotor_sitl(*FLIGHT, "--cpu-placement", placement, speed=speed, seed=7)
    assert run.proc.wait(timeout=120) == 0, run.output_tail()
    return tuple((run.log_dir / name).read_bytes() for name in ("truth.csv", "flight.csv", "truth.ulg"))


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
    # AND so is the truth ULog, byte for byte (its sync records follow log time, not the writer thread)
    assert len(fast[2]) > 100_000 and fast[2] == real[2], "truth.ulg differs between speed factors / placements"
    # AND another seed gives another flight (the comparison can fail)
    other = trirotor_sitl(*FLIGHT, speed=0.0, seed=8)
    assert other.proc.wait(timeout=120) == 0
    assert (other.log_dir / "truth.csv").read_bytes() != fast[0]


def test_a_mission_file_flight_is_byte_identical_at_two_speeds(trirotor_sitl, tmp_path):
    import json
    # GIVEN a QGroundControl plan: take off to 3 m, a waypoint 8 m north held 1 s, return to launch
    lat = 47.397742 + 8.0 / 6371000.0 * 57.29577951308232
    items = [{"type": "SimpleItem", "command": 22, "frame": 3, "params": [0, 0, 0, None, 47.397742, 8.545594, 3]},
             {"type": "SimpleItem", "command": 16, "frame": 3, "params": [1, 1, 0, None, lat, 8.545594, 3]},
             {"type": "SimpleItem", "command": 20, "frame": 2, "params": [0, 0, 0, 0, 0, 0, 0]}]
    plan = tmp_path / "north.plan"
    plan.write_text(json.dumps({"fileType": "Plan", "version": 1, "mission": {"version": 2, "items": items}}))
    args = ("--mission", str(plan), "--auto-mission", "--duration", "30", "--wind", "1,0.5,0", "--gust", "0.5")
    # WHEN the scripted mission flies as fast as possible on one core, and at 3x split over two cores
    logs = []
    for speed, placement in ((0.0, "same"), (3.0, "split")):
        run = trirotor_sitl(*args, "--cpu-placement", placement, speed=speed, seed=7)
        assert run.proc.wait(timeout=120) == 0, run.output_tail()
        logs.append(((run.log_dir / "truth.csv").read_bytes(), (run.log_dir / "flight.csv").read_bytes()))
    # THEN the flight happened (mission, return, landing) and both runs' logs are byte-identical
    assert b"mode mission -> rtl" in logs[0][1] and b"landed" in logs[0][1]
    assert logs[0][0] == logs[1][0], "truth.csv differs between speed factors / placements"
    assert logs[0][1] == logs[1][1], "flight.csv differs between speed factors / placements"


def test_an_offboard_script_flight_is_byte_identical_at_two_speeds(trirotor_sitl):
    from pathlib import Path
    box = Path(__file__).resolve().parents[2] / "examples" / "offboard" / "box.json"
    # GIVEN the example offboard script (positions, a velocity leg, yaw and a yaw rate, then land) after a 2 m takeoff
    args = ("--auto-takeoff", "2", "--offboard-script", str(box), "--duration", "34", "--wind", "1,0.5,0",
            "--gust", "0.5")
    # WHEN it flies as fast as possible on one core, and at 3x split over two cores
    logs = []
    for speed, placement in ((0.0, "same"), (3.0, "split")):
        run = trirotor_sitl(*args, "--cpu-placement", placement, speed=speed, seed=7)
        assert run.proc.wait(timeout=120) == 0, run.output_tail()
        logs.append(((run.log_dir / "truth.csv").read_bytes(), (run.log_dir / "flight.csv").read_bytes()))
    # THEN it flew the script (offboard, then the landing) and both runs' logs are byte-identical
    from trirotor_sitl.logs import read_csv
    cols, events = read_csv(run.log_dir / "flight.csv")
    modes = set(cols["mode"].tolist())
    assert {"offboard", "land"} <= modes, modes
    assert any("landed" in text for _, text in events)
    assert logs[0][0] == logs[1][0], "truth.csv differs between speed factors / placements"
    assert logs[0][1] == logs[1][1], "flight.csv differs between speed factors / placements"
