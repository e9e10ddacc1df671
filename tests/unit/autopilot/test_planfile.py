"""Plan persistence: plans survive a restart bit for bit, bad files are reported and never stop the vehicle
(GIVEN / WHEN / THEN)."""
from __future__ import annotations

import json
import math
import struct

import pytest

from autopilot.storage import planfile
from autopilot.core.topics import Plan
from autopilot.mavlink.mission_protocol import MissionProtocol
from autopilot.navigation import plan as pl
from autopilot.storage.planfile import PlanFile
from tests.unit.autopilot.test_mission_protocol import VEHICLE, FakeVehicle, Gcs, bits, same
from tests.unit.autopilot.test_plan import item, mavsdk_geofence, mavsdk_mission, mavsdk_rally

NAN = math.nan


def odd_nan() -> float:
    """A NaN whose float32 bit pattern is not the default one."""
    return struct.unpack("<f", struct.pack("<I", 0x7FC00123))[0]


def test_plans_survive_a_restart_bit_for_bit(tmp_path):
    # GIVEN the three MAVSDK plans (NaNs included, one with a payload) saved
    mission = mavsdk_mission()
    mission[1] = mission[1]._replace(param4=odd_nan())
    plans = [pl.make_plan(0, mission), pl.make_plan(1, mavsdk_geofence()), pl.make_plan(2, mavsdk_rally())]
    f = PlanFile(tmp_path / "plans")
    for p in plans:
        f.save(p)
    assert f.writes == 3
    # WHEN a new autopilot loads them THEN they are the same, to the float32 bit, with the same ids
    loaded, problems = PlanFile(tmp_path / "plans").load()
    assert problems == []
    for p in plans:
        assert same(loaded[p.mission_type].items, p.items) and loaded[p.mission_type].opaque_id == p.opaque_id
    assert struct.pack("<f", loaded[0].items[1].param4) == struct.pack("<I", 0x7FC00123)
    # AND the files are plain JSON (no bare NaN), and no temp file is left behind
    for t in (0, 1, 2):
        doc = json.loads(f.path(t).read_text(), parse_constant=lambda c: pytest.fail(f"bare {c}"))
        assert doc["mission_type"] == t and len(doc["items"]) == len(plans[t].items)
    assert sorted(p.name for p in (tmp_path / "plans").iterdir()) == ["fence.json", "mission.json", "rally.json"]


def test_no_files_is_empty_plans_without_complaint(tmp_path):
    plans, problems = PlanFile(tmp_path / "nowhere").load()
    assert problems == [] and plans == {0: Plan(0), 1: Plan(1), 2: Plan(2)}


def test_an_empty_plan_is_saved_as_empty(tmp_path):
    f = PlanFile(tmp_path)
    f.save(pl.make_plan(0, mavsdk_mission()))
    f.save(Plan(0))
    assert f.load() == ({0: Plan(0), 1: Plan(1), 2: Plan(2)}, [])


def _valid_doc() -> dict:
    return {"format": 1, "mission_type": 0, "opaque_id": 0,
            "items": [planfile._encode_item(it) for it in mavsdk_mission()[:2]]}


@pytest.mark.parametrize("content,needle", [
    ("{not json", "unreadable"),
    ("[]", "not a mission plan file"),
    (json.dumps({**_valid_doc(), "mission_type": 1}), "not a mission plan file"),
    (json.dumps({**_valid_doc(), "items": [{"seq": 0}]}), "exactly the fields"),
    (json.dumps({**_valid_doc(), "items": [{**_valid_doc()["items"][0], "param1": "x"}]}), "not a number"),
    (json.dumps({**_valid_doc(), "items": [{**_valid_doc()["items"][0], "x": 1.5}]}), "not an integer"),
])
def test_a_bad_file_is_reported_and_loads_as_an_empty_plan(tmp_path, content, needle):
    # GIVEN a broken mission file next to a good fence file
    f = PlanFile(tmp_path)
    f.save(pl.make_plan(1, mavsdk_geofence()))
    f.path(0).write_text(content)
    # WHEN loaded THEN the mission is empty with a problem naming the file, and the fence is intact
    plans, problems = f.load()
    assert plans[0] == Plan(0) and len(plans[1].items) == len(mavsdk_geofence())
    assert len(problems) == 1 and needle in problems[0] and "mission.json" in problems[0]


def test_a_failed_write_leaves_the_old_file(tmp_path, monkeypatch):
    # GIVEN a saved mission
    f = PlanFile(tmp_path)
    old = pl.make_plan(0, mavsdk_mission())
    f.save(old)

    def crash(fd):
        raise OSError("disk full")
    # WHEN the next write fails before the rename
    monkeypatch.setattr(planfile.os, "fsync", crash)
    with pytest.raises(OSError):
        f.save(pl.make_plan(0, mavsdk_mission()[:3]))
    # THEN the file still holds the old plan, and the temp file is gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.json"]
    plan, problem = f.load_one(0)
    assert problem == "" and plan.opaque_id == old.opaque_id


def test_an_uploaded_plan_downloads_the_same_after_a_restart(tmp_path):
    # GIVEN a vehicle whose commits are saved, and a ground station that uploads a mission with a NaN yaw
    f = PlanFile(tmp_path)
    vehicle = FakeVehicle()

    def commit(plan: Plan) -> tuple[int, str]:
        code, reason = vehicle.commit(plan)
        if code == pl.ACCEPTED:
            f.save(plan)
        return code, reason
    proto = MissionProtocol(*VEHICLE, vehicle.get_plan, commit, vehicle.set_current)
    items = mavsdk_mission() + [item(16, 6, (0.5, 1.0, 0.0, NAN), seq=16)]
    sent = [bits(Gcs(proto).item(it)) for it in items]
    (ack,) = Gcs(proto).upload(items)
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", pl.ACCEPTED)
    # WHEN the autopilot restarts with the saved plans THEN the download is the upload, bit for bit
    restarted = FakeVehicle()
    restarted.plans, problems = PlanFile(tmp_path).load()
    assert problems == []
    proto2 = MissionProtocol(*VEHICLE, restarted.get_plan, restarted.commit, restarted.set_current)
    assert [bits(g) for g in Gcs(proto2).download(0)] == sent


def test_a_stored_plan_the_vehicle_cannot_fly_is_loaded_as_stored(tmp_path):
    # GIVEN a mission file whose items are well-formed but not a plan the vehicle takes (out of sequence)
    f = PlanFile(tmp_path)
    f.path(0).write_text(json.dumps({**_valid_doc(), "items": _valid_doc()["items"][::-1]}))
    # WHEN loaded THEN it comes back as stored, without a problem: the vehicle's one validation judges it at commit
    # (tests/unit/autopilot/test_plans.py)
    plans, problems = f.load()
    assert problems == [] and [it.seq for it in plans[0].items] == [1, 0]
