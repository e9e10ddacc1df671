"""Requests the control cycle makes itself — a scripted flight's arm, takeoff and land, a mission's DO_SET_HOME —
are told to people like a ground station's (GIVEN / WHEN / THEN): their events and the arming / mode change reach
the cycle's StepResult (STATUSTEXT, the flight log, an immediate HEARTBEAT) instead of vanishing inside the cycle."""
from __future__ import annotations

import math

from autopilot.commander.script import FlightScript
from autopilot.core.geo import FlatEarth
from autopilot.core.topics import MissionItem
from autopilot.navigation.plan import make_plan
from trirotor_sitl.inprocess import InProcessSitl

NAN = math.nan


def _texts(s: InProcessSitl) -> list[str]:
    return [e.text for e in s.events]


def test_a_scripted_takeoff_and_landing_say_what_they_did_and_announce_the_state_changes():
    # GIVEN a scripted flight: arm and take off to 1 m once the checks pass, land 2 s after the takeoff
    s = InProcessSitl(seed=5, script=FlightScript(takeoff_alt_m=1.0, land_after_s=2.0))
    heartbeats = 0
    # WHEN it flies until it has landed and disarmed
    while s.time_us < 40e6 and not (s.time_us > 5e6 and not s.vehicle.snapshot().armed and
                                    "auto-disarmed after landing" in _texts(s)):
        r = s.step()
        heartbeats += bool(r is not None and r.heartbeat_due)
    texts = _texts(s)
    # THEN the arming, the takeoff and the landing are told in the order they happened, as a GCS's would be
    armed = texts.index("armed in hold")
    takeoff = next(i for i, t in enumerate(texts) if t.startswith("mode hold -> takeoff"))
    land = next(i for i, t in enumerate(texts) if t.startswith("mode ") and t.endswith("-> land"))
    assert armed < takeoff < land < texts.index("auto-disarmed after landing"), texts
    # AND each cycle that changed the state (armed and taking off, holding, landing, disarmed) asked for an
    # immediate heartbeat (the scripted ones were lost before: 2)
    assert heartbeats >= 4, heartbeats


def _ready(seed: int):
    """A vehicle ready to arm, and a maker of mission items at home: (sitl, vehicle, item)."""
    s = InProcessSitl(seed=seed)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    home = v.snapshot().home
    lat, lon = FlatEarth(home[0], home[1]).to_geodetic(0.0, 0.0)

    def item(seq, cmd, p1=NAN, alt=0.0, frame=6, x=None, y=None):
        return MissionItem(seq, frame, cmd, int(seq == 0), 1, p1, NAN, NAN, NAN,
                           round(lat * 1e7) if x is None else x, round(lon * 1e7) if y is None else y, alt, 0)
    return s, v, item


def test_a_missions_do_set_home_says_where_home_now_is():
    # GIVEN a mission: take off to 3 m, DO_SET_HOME at the current position, land
    s, v, item = _ready(3)
    plan = [item(0, 22, alt=3.0), item(1, 179, 1.0, frame=2), item(2, 21)]
    assert v.requests.commit_plan(make_plan(0, plan)) == (0, "") and v.requests.mission_start(0).result == 0
    # WHEN it flies the DO_SET_HOME item
    assert s.run_until(lambda s: "mission: home set" in _texts(s), 60.0), _texts(s)
    # THEN the vehicle also says where home now is (the event of the request itself, not only the mission's)
    assert any(t.startswith("home set to ") for t in _texts(s)), _texts(s)


def test_a_missions_arm_item_is_a_no_op_when_armed_and_its_disarm_in_the_air_is_refused_with_the_reason():
    # GIVEN a mission: take off to 3 m, COMPONENT_ARM_DISARM arm (global frame, x/y unset, as PX4's test sends it),
    # then COMPONENT_ARM_DISARM disarm without force, then land
    s, v, item = _ready(3)
    unset = 2 ** 31 - 1
    plan = [item(0, 22, alt=3.0), item(1, 400, 1.0, alt=NAN, frame=3, x=unset, y=unset),
            item(2, 400, 0.0, frame=2, x=0, y=0), item(3, 21)]
    assert v.requests.commit_plan(make_plan(0, plan)) == (0, "") and v.requests.mission_start(0).result == 0
    # WHEN it flies the two items
    assert s.run_until(lambda s: any(t.startswith("mission item 2:") for t in _texts(s)), 60.0), _texts(s)
    # THEN the arm item changed nothing (it was armed) and the unforced disarm in the air was refused, by name
    refusal = next(t for t in _texts(s) if t.startswith("mission item 2:"))
    assert "disarm refused: vehicle is in the air" in refusal, refusal
    assert v.snapshot().armed and not any(t.startswith("mission item 1:") for t in _texts(s))
    # AND the mission went on and landed
    assert s.run_until(lambda s: "landed" in _texts(s), 60.0), _texts(s)
