"""The emergency geofence (GF_ACTION) as PX4 (2026) has it, the whole stack in one process, judged on truth
(GIVEN / WHEN / THEN): it acts once the vehicle is *outside* (PX4 removed its pre-emptive GF_PREDICT; stopping
before the fence is the contingency geofence's job), a Go-to target outside is acknowledged and ignored, a mission
leg across an exclusion is refused, and arming outside is denied. Before, the vehicle predicted the breach and
stopped 1 m inside, clipped Go-to targets at the fence and flew missions across exclusions up to them. The
SITL port of PX4's cases: tests/sitl/test_px4_multicopter_emergency_geofence.py."""
from __future__ import annotations

import math

from autopilot.core.topics import ManualInput, Mode, Plan
from autopilot.core.types import Result
from autopilot.mavlink import streams_nav
from tests.integration.test_goto_inprocess import ALT_M, ne, reposition
from tests.integration.test_navigation_inprocess import WAYPOINT, at, item
from trirotor_sitl.inprocess import InProcessSitl

FENCE_M = 30.0  # [m] the inclusion square's half side, home in its middle
# [m] PX4's limit on how far past the fence a 5 m/s pilot may get before the braking Hold stops it
OVERSHOOT_M = 20.0
INC_POLY, EXC_POLY = 5001, 5002


def fence_items(s: InProcessSitl, polygons: list[tuple[int, list[tuple[float, float]]]]) -> Plan:
    out = []
    for cmd, verts in polygons:
        for n, e in verts:
            lat, lon = at(s, n, e)
            out.append(item(len(out), cmd, p1=float(len(verts)), lat=lat, lon=lon, frame=5, mtype=1))
    return Plan(1, tuple(out))


def rect(n0: float, n1: float, e0: float, e1: float) -> list[tuple[float, float]]:
    return [(n0, e0), (n1, e0), (n1, e1), (n0, e1)]


def hovering_in_a_fence(polygons, **params) -> InProcessSitl:
    """GIVEN a vehicle hovering at 10 m over home with the fence uploaded (GF_ACTION as given, Hold by default)."""
    s = InProcessSitl(seed=5, params=params)
    v = s.vehicle
    assert s.run_until(lambda s: v.time_us > 0 and not v.prearm_failures(), 30.0)
    assert v.requests.commit_plan(fence_items(s, polygons)) == (0, "")
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(ALT_M).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD, 40.0)
    s.run(2.0)
    return s


def sticks_until(s: InProcessSitl, done, seconds: float, pitch: float = 0.0) -> bool:
    """Step until done(s) or ``seconds`` are up, the sticks sent at 20 Hz (throttle centred, pitch as given: 0.5 is
    half forward, north), as PX4's tester keeps manual control alive; whether done(s) came true."""
    v = s.vehicle
    for k in range(round(seconds / 0.004)):
        if done(s):
            return True
        if k % 12 == 0:
            v.manual_input(ManualInput(s.time_us, pitch, 0.0, 0.5, 0.0, 0, (245, 190)))
        s.step()
    return done(s)


def fly_north_until(s: InProcessSitl, done, seconds: float) -> bool:
    """Position mode, half pitch stick forward (north), until done(s) or the time is up; then sticks centred."""
    s.vehicle.manual_input(ManualInput(s.time_us, 0.0, 0.0, 0.5, 0.0, 0, (245, 190)))
    assert s.vehicle.requests.set_mode(Mode.POSCTL).result == Result.ACCEPTED
    return sticks_until(s, done, seconds, pitch=0.5)


def test_a_pilot_flying_out_is_held_past_the_fence_not_before_it():
    s = hovering_in_a_fence([(INC_POLY, rect(-FENCE_M, FENCE_M, -FENCE_M, FENCE_M))])
    v = s.vehicle
    # WHEN the pilot flies north in Position mode until a failsafe takes over
    assert fly_north_until(s, lambda s: v.snapshot().mode is not Mode.POSCTL, 60.0)
    n_at_action = ne(s)[0]
    # THEN the action was Hold, taken once the vehicle was out (truth within the GPS error of the fence or past it)
    assert v.snapshot().mode is Mode.HOLD
    assert n_at_action > FENCE_M - 1.0, n_at_action
    assert any("emergency geofence breach (outside inclusion polygon 0)" in e.text for e in s.events)
    # AND it brakes and holds outside, within PX4's overshoot
    sticks_until(s, lambda s: False, 10.0)
    n_held = ne(s)[0]
    assert FENCE_M < n_held < FENCE_M + OVERSHOOT_M, n_held
    # AND the Hold centre it reports (POSITION_TARGET_GLOBAL_INT) is where it holds, outside the fence
    msg = streams_nav.position_target_global_int(v.snapshot())
    lat, lon = at(s, n_held, ne(s)[1])
    assert msg is not None and abs(msg.lat_int - lat * 1e7) < 1.5 / 0.0111 and abs(msg.lon_int - lon * 1e7) < 250
    # AND a Go-to home from out there is flown (the way back in), and the vehicle holds there
    assert reposition(s, 0.0, 0.0).result == Result.ACCEPTED
    assert sticks_until(s, lambda s: math.hypot(*ne(s)) < 2.0, 40.0), ne(s)
    assert v.snapshot().mode is Mode.GOTO


def test_a_goto_target_outside_is_acknowledged_and_ignored_and_one_inside_is_flown():
    s = hovering_in_a_fence([(INC_POLY, rect(-FENCE_M, FENCE_M, -FENCE_M, FENCE_M))])
    v = s.vehicle
    centre = v.snapshot().target_ned
    # WHEN a Go-to 20 m beyond the fence THEN it is acknowledged, said to be outside, and nothing changes
    r = reposition(s, FENCE_M + 20.0, 0.0)
    assert r.result == Result.ACCEPTED
    assert any(e.text.startswith("Reposition is outside geofence (outside inclusion polygon 0)") for e in r.events)
    s.run(3.0)
    assert v.snapshot().mode is Mode.HOLD and v.snapshot().target_ned == centre
    assert math.hypot(*ne(s)) < 1.0
    # WHEN a Go-to 20 m north, inside THEN it is flown
    assert reposition(s, 20.0, 0.0).result == Result.ACCEPTED
    assert s.run_until(lambda s: math.hypot(ne(s)[0] - 20.0, ne(s)[1]) < 2.0, 30.0)


def test_with_gf_action_warning_the_pilot_flies_on_out():
    s = hovering_in_a_fence([(INC_POLY, rect(-FENCE_M, FENCE_M, -FENCE_M, FENCE_M))], GF_ACTION=1)
    v = s.vehicle
    # WHEN the pilot flies north until 5 m past the fence THEN that happens, still in Position mode, with a warning
    assert fly_north_until(s, lambda s: ne(s)[0] > FENCE_M + 5.0, 60.0)
    assert v.snapshot().mode is Mode.POSCTL
    assert any("emergency geofence breach" in e.text for e in s.events)


def test_a_mission_leg_across_an_exclusion_is_refused_and_arming_outside_is_denied():
    # GIVEN an inclusion square and an exclusion across the line north of home, from 10 m to 20 m
    s = InProcessSitl(seed=5)
    v = s.vehicle
    assert s.run_until(lambda s: v.time_us > 0 and not v.prearm_failures(), 30.0)
    polygons = [(INC_POLY, rect(-FENCE_M, FENCE_M, -FENCE_M, FENCE_M)), (EXC_POLY, rect(10.0, 20.0, -5.0, 5.0))]
    assert v.requests.commit_plan(fence_items(s, polygons)) == (0, "")
    # WHEN a mission from home to 25 m north (both waypoints allowed) is uploaded and Mission mode selected
    home, far = at(s, 0.0, 0.0), at(s, 25.0, 0.0)
    mission = Plan(0, (item(0, WAYPOINT, 0.0, 0.0, 0.0, lat=home[0], lon=home[1], alt=ALT_M, frame=3),
                       item(1, WAYPOINT, 0.0, 0.0, 0.0, lat=far[0], lon=far[1], alt=ALT_M, frame=3)))
    assert v.requests.commit_plan(mission) == (0, "")
    assert v.requests.set_mode(Mode.MISSION).result == Result.ACCEPTED
    # THEN arming is denied, naming the leg
    r = v.requests.arm(False)
    assert r.result != Result.ACCEPTED
    assert "mission leads outside the geofence (mission item 1: inside exclusion polygon 0)" in r.reason, r.reason
    # AND with a mission short of the exclusion it arms
    near = at(s, 5.0, 0.0)
    assert v.requests.commit_plan(Plan(0, mission.items[:1] + (
        item(1, WAYPOINT, 0.0, 0.0, 0.0, lat=near[0], lon=near[1], alt=ALT_M, frame=3),))) == (0, "")
    assert v.requests.arm(False).result == Result.ACCEPTED


def test_gf_action_land_lands_outside_and_arming_there_is_denied():
    s = hovering_in_a_fence([(INC_POLY, rect(-FENCE_M, FENCE_M, -FENCE_M, FENCE_M))], GF_ACTION=5)
    v = s.vehicle
    # WHEN the pilot flies out THEN the vehicle lands past the fence and disarms
    assert fly_north_until(s, lambda s: v.snapshot().mode is not Mode.POSCTL, 60.0)
    assert v.snapshot().mode is Mode.LAND
    assert sticks_until(s, lambda s: not v.snapshot().armed, 60.0)
    assert FENCE_M < ne(s)[0] < FENCE_M + OVERSHOOT_M, ne(s)
    # AND arming there is denied for the breach (in Hold, which needs no sticks)
    assert v.requests.set_mode(Mode.HOLD).result == Result.ACCEPTED
    r = v.requests.arm(False)
    assert r.result != Result.ACCEPTED and "emergency geofence breach (outside inclusion polygon 0)" in r.reason, r


def test_a_goto_target_in_the_contingency_margin_is_acknowledged_and_ignored():
    # GIVEN a 10 m contingency margin inside the ±30 m square
    s = hovering_in_a_fence([(INC_POLY, rect(-FENCE_M, FENCE_M, -FENCE_M, FENCE_M))], GF_CONT_H_MARGIN=10.0)
    v = s.vehicle
    centre = v.snapshot().target_ned
    # WHEN a Go-to 25 m north (inside the fence, in the margin) THEN ACCEPTED, said why, and the Hold is kept
    r = reposition(s, 25.0, 0.0)
    assert r.result == Result.ACCEPTED
    assert any(e.text.startswith("Reposition is outside contingency geofence (within GF_CONT_H_MARGIN 10 m")
               for e in r.events), r.events
    s.run(3.0)
    assert v.snapshot().mode is Mode.HOLD and v.snapshot().target_ned == centre
