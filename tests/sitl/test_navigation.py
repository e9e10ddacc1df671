"""Missions, goto, orbit, pause/resume and the geofence through MAVSDK and a pymavlink ground station, with both
real processes in lockstep at a speed factor, judged against the simulator's truth (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import asyncio
import json
import math

import numpy as np
import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.geofence import FenceType, GeofenceAsync, GeofenceData, Point, Polygon
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from pymavlink.dialects.v20 import common as m

from ground.common import connect, offset_to_lat_lon, wait_for
from ground.mission_example import CORNERS, fly as fly_square
from ground.mission_example import square_plan
from tests.sitl.gcs_client import PymavlinkGcs
from trirotor_sitl.logs import read_csv
from trirotor_sitl.track import closest_approach, leg_stats

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 6.0  # lockstep speed factor of these flights


def _track(log_dir, name="truth.csv"):
    cols, events = read_csv(log_dir / name)
    pre = "pos_" if "pos_n" in cols else ""
    ne = np.stack([cols[pre + "n"], cols[pre + "e"]], axis=1)
    vel = np.stack([cols["vel_n"], cols["vel_e"]], axis=1)
    return cols, ne, vel, events


def test_a_square_mission_uploaded_with_mavsdk_is_flown_and_ends_with_rtl(sitl_factory):
    # GIVEN the SITL (default wind 0.5, 0.3 m/s with 0.2 m/s gusts, sensor noise on)
    sitl = sitl_factory(speed=SPEED)
    # WHEN MAVSDK uploads a 4-waypoint square of 40 m sides at 10 m with RTL after it and flies it
    r = asyncio.run(fly_square(sitl.api_url, side_m=40.0, alt_m=10.0, speed_m_s=5.0, quiet=True))
    sitl.stop()
    # THEN the plan came back identical, the progress went through every item and the mission finished
    assert r["identical"] and r["finished"], r
    assert [c for c, _ in r["progress"]][-1] == 4 and {1, 2, 3} <= {c for c, _ in r["progress"]}, r["progress"]
    truth, ne, vel, _ = _track(sitl.log_dir)
    flight, est_ne, _, events = _track(sitl.log_dir, "flight.csv")
    corners = [(n * 40.0, e * 40.0) for n, e in CORNERS]
    # AND every waypoint was reached within its acceptance radius (MAVSDK: 1 m), in the vehicle's own frame
    assert all(closest_approach(est_ne, c) <= 1.0 for c in corners), [closest_approach(est_ne, c) for c in corners]
    # AND the true track stayed within 1 m of the straight legs (the startup GPS error included)
    legs = [(corners[i], corners[i + 1]) for i in range(3)]
    stats = leg_stats(ne, vel, legs, end_margin_m=3.0)
    assert all(s.samples > 50 and s.cross_track_max_m <= 1.0 for s in stats), stats
    # AND it landed within 0.5 m of home (truth) and disarmed
    landed = truth["armed"] == 0
    last = np.flatnonzero(truth["armed"] == 1)[-1]
    assert math.hypot(*ne[last]) <= 0.5, ne[last]
    assert landed[-1] and any("auto-disarmed after landing" in t for _, t in events)


QGC_PLAN = {
    "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
    "geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2},
    "mission": {"cruiseSpeed": 5, "firmwareType": 12, "hoverSpeed": 5, "vehicleType": 2, "version": 2,
                "plannedHomePosition": [47.397742, 8.545594, 488], "items": []},
}


def _qgc_plan(home, side_m: float, alt_m: float) -> str:
    items = [{"autoContinue": True, "command": 22, "doJumpId": 1, "frame": 3, "type": "SimpleItem",
              "params": [0, 0, 0, None, home[0], home[1], alt_m], "AMSLAltAboveTerrain": None, "Altitude": alt_m,
              "AltitudeMode": 1}]
    for k, (n, e) in enumerate(CORNERS):
        lat, lon = offset_to_lat_lon(home[0], home[1], n * side_m, e * side_m)
        items.append({"autoContinue": True, "command": 16, "doJumpId": k + 2, "frame": 3, "type": "SimpleItem",
                      "params": [0, 0, 0, None, lat, lon, alt_m], "AMSLAltAboveTerrain": None, "Altitude": alt_m,
                      "AltitudeMode": 1})
    items.append({"autoContinue": True, "command": 20, "doJumpId": 6, "frame": 2, "type": "SimpleItem",
                  "params": [0, 0, 0, 0, 0, 0, 0]})
    plan = json.loads(json.dumps(QGC_PLAN))
    plan["mission"]["items"] = items
    plan["mission"]["plannedHomePosition"] = [home[0], home[1], home[2]]
    return json.dumps(plan)


async def _uploads(sitl) -> dict:
    out = {}
    mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
    try:
        tel, raw = TelemetryAsync(system), MissionRawAsync(system)
        home = await wait_for(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 60.0, "home")
        hp = (home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
        # a raw MISSION_ITEM_INT upload by a pymavlink ground station
        gcs = PymavlinkGcs(sitl.gcs_port)
        try:
            gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0)
            items = [m.MAVLink_mission_item_int_message(1, 1, 0, 6, 22, 1, 1, 0, 0, 0, math.nan,
                                                        round(hp[0] * 1e7), round(hp[1] * 1e7), 10.0, 0)]
            for n, e in CORNERS:
                lat, lon = offset_to_lat_lon(hp[0], hp[1], n * 40.0, e * 40.0)
                items.append(m.MAVLink_mission_item_int_message(1, 1, 0, 6, 16, 0, 1, 0.5, 1.0, 0, math.nan,
                                                                round(lat * 1e7), round(lon * 1e7), 10.0, 0))
            items.append(m.MAVLink_mission_item_int_message(1, 1, 0, 2, 20, 0, 1, 0, 0, 0, 0, 0, 0, 0.0, 0))
            ack = gcs.upload_plan(items)
            out["raw_ack"] = ack.type if ack is not None else None
            down = gcs.download_plan()
            out["raw_identical"] = down is not None and [
                (d.command, d.frame, d.x, d.y, d.z, d.param1, d.param2) for d in down] == [
                (i.command, i.frame, i.x, i.y, i.z, i.param1, i.param2) for i in items]
        finally:
            gcs.close()
        # MAVSDK's mission_raw download sees the same plan
        got = await raw.download_mission()
        out["mavsdk_raw_count"] = len(got)
        # a QGroundControl .plan through MAVSDK's importer
        imported = await raw.import_qgroundcontrol_mission_from_string(_qgc_plan(hp, 40.0, 10.0))
        await raw.upload_mission(imported.mission_items)
        back = await raw.download_mission()
        out["qgc_identical"] = [(b.command, b.x, b.y, round(b.z, 3)) for b in back] == [
            (i.command, i.x, i.y, round(i.z, 3)) for i in imported.mission_items]
        out["qgc_count"] = len(back)
    finally:
        mavsdk.destroy()
    return out


def test_the_same_plan_uploads_as_raw_items_and_as_a_qgroundcontrol_plan(sitl_factory):
    sitl = sitl_factory(speed=SPEED)
    # WHEN a pymavlink GCS uploads raw MISSION_ITEM_INT and MAVSDK imports a QGC .plan of the same square
    r = asyncio.run(_uploads(sitl))
    # THEN both are accepted and come back item for item
    assert r["raw_ack"] == m.MAV_MISSION_ACCEPTED and r["raw_identical"] and r["mavsdk_raw_count"] == 6, r
    assert r["qgc_identical"] and r["qgc_count"] == 6, r


async def _hold_10m(sitl) -> dict:
    mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
    try:
        tel, action = TelemetryAsync(system), ActionAsync(system)
        await wait_for(tel.subscribe_health_all_ok(), bool, 60.0, "health all ok")
        await action.set_takeoff_altitude(10.0)
        await action.arm()
        await action.takeoff()
        await wait_for(tel.subscribe_flight_mode(), lambda f: f == FlightMode.HOLD, 60.0, "HOLD after the takeoff")
        await asyncio.sleep(2.0 / SPEED)
        samples = []
        t_end = asyncio.get_running_loop().time() + 60.0 / SPEED
        async for pv in tel.subscribe_position_velocity_ned():
            samples.append((pv.position.north_m, pv.position.east_m, pv.position.down_m))
            if asyncio.get_running_loop().time() > t_end:
                break
        await action.land()
        await wait_for(tel.subscribe_armed(), lambda a: not a, 120.0, "disarmed")
        return {"samples": samples}
    finally:
        mavsdk.destroy()


def test_takeoff_to_10_m_and_hold_for_60_s_within_a_quarter_metre(sitl_factory):
    # GIVEN the default wind and sensor noise; WHEN MAVSDK takes off to 10 m and the vehicle holds for 60 s
    sitl = sitl_factory(speed=SPEED)
    r = asyncio.run(_hold_10m(sitl))
    sitl.stop()
    s = np.array(r["samples"])
    # THEN (PX4's own SITL criterion, on the vehicle's position telemetry) it stays within 0.25 m of where it
    # holds, horizontally and vertically
    centre = s.mean(axis=0)
    assert len(s) > 20
    assert np.hypot(s[:, 0] - centre[0], s[:, 1] - centre[1]).max() <= 0.25
    assert np.abs(s[:, 2] + 10.0).max() <= 0.25
    # AND the true position (GPS error included: its bias wanders ~0.2 m a minute) stays within 0.5 m
    truth, ne, _, _ = _track(sitl.log_dir)
    _, _, _, events = _track(sitl.log_dir, "flight.csv")
    t0 = next(t for t, text in events if "takeoff complete" in text) + 2_000_000
    w = (truth["time_us"] > t0) & (truth["time_us"] < t0 + 60_000_000)
    tn = ne[w]
    assert np.hypot(tn[:, 0] - tn[:, 0].mean(), tn[:, 1] - tn[:, 1].mean()).max() <= 0.5
    assert np.abs(-truth["pos_d"][w] - 10.0).max() <= 0.25


async def _goto_and_orbit(sitl) -> dict:
    out = {}
    mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
    try:
        tel, action = TelemetryAsync(system), ActionAsync(system)
        await wait_for(tel.subscribe_health_all_ok(), bool, 60.0, "health all ok")
        home = await wait_for(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 30.0, "home")
        await action.set_takeoff_altitude(20.0)
        await action.arm()
        await action.takeoff()
        await wait_for(tel.subscribe_flight_mode(), lambda f: f == FlightMode.HOLD, 60.0, "HOLD after the takeoff")
        lat, lon = offset_to_lat_lon(home.latitude_deg, home.longitude_deg, 190.0, 0.0)
        await action.goto_location(lat, lon, home.absolute_altitude_m + 20.0, float("nan"))
        await wait_for(tel.subscribe_position_velocity_ned(), lambda p: abs(p.position.north_m - 190.0) < 1.0
                       and math.hypot(p.velocity.north_m_s, p.velocity.east_m_s) < 0.3, 120.0, "at the goto target")
        await asyncio.sleep(12.0 / SPEED)
        out["goto_done"] = True
        # an orbit of 10 m at 2 m/s about a centre 10 m east of the goto target
        clat, clon = offset_to_lat_lon(home.latitude_deg, home.longitude_deg, 190.0, 10.0)
        await action.do_orbit(10.0, 2.0, 0, clat, clon, home.absolute_altitude_m + 20.0)
        await asyncio.sleep(60.0 / SPEED)  # joining the circle and more than a full turn (31 s a turn)
        await action.return_to_launch()
        await wait_for(tel.subscribe_armed(), lambda a: not a, 240.0, "landed and disarmed after the RTL")
    finally:
        mavsdk.destroy()
    return out


def test_goto_190_m_then_an_orbit_of_10_m_then_return(sitl_factory):
    sitl = sitl_factory(speed=SPEED)
    r = asyncio.run(_goto_and_orbit(sitl))
    sitl.stop()
    assert r["goto_done"]
    truth, ne, _, _ = _track(sitl.log_dir)
    _, _, _, events = _track(sitl.log_dir, "flight.csv")
    t = truth["time_us"]
    t_orbit = next(tt for tt, text in events if "-> orbit" in text)
    # THEN the goto arrived within 1 m of its target and held within 0.5 m for the 10 s before the orbit (truth)
    hold = (t > t_orbit - 10_000_000) & (t < t_orbit)
    d = np.hypot(ne[hold, 0] - 190.0, ne[hold, 1])
    assert d.max() <= 1.0 and np.hypot(ne[hold, 0] - ne[hold, 0].mean(), ne[hold, 1] - ne[hold, 1].mean()).max() <= 0.5
    # AND one full circle of the orbit (after joining it) has a radius error RMS of at most 0.5 m
    ang = np.unwrap(np.arctan2(ne[:, 1] - 10.0, ne[:, 0] - 190.0))
    on = (t > t_orbit + 12_000_000) & (np.abs(np.hypot(ne[:, 0] - 190.0, ne[:, 1] - 10.0) - 10.0) < 3.0)
    idx = np.flatnonzero(on)
    assert len(idx) and abs(ang[idx[-1]] - ang[idx[0]]) >= 2 * math.pi, "less than one full circle was flown"
    turn = idx[np.abs(ang[idx] - ang[idx[0]]) <= 2 * math.pi]
    err = np.hypot(ne[turn, 0] - 190.0, ne[turn, 1] - 10.0) - 10.0
    assert np.sqrt((err ** 2).mean()) <= 0.5, float(np.sqrt((err ** 2).mean()))
    # AND the return brought it home
    last = np.flatnonzero(truth["armed"] == 1)[-1]
    assert math.hypot(*ne[last]) <= 1.0, ne[last]


async def _pause_resume(sitl) -> dict:
    out = {}
    mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
    try:
        tel, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        await wait_for(tel.subscribe_health_all_ok(), bool, 60.0, "health all ok")
        home = await wait_for(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 30.0, "home")
        await mission.set_return_to_launch_after_mission(False)
        await mission.upload_mission(square_plan(home.latitude_deg, home.longitude_deg, 40.0, 8.0, 5.0))
        await action.arm()
        await mission.start_mission()
        # on the second leg (north-east corner to east), pause mid-way
        await wait_for(mission.subscribe_mission_progress(), lambda p: p.current == 1, 120.0, "the second leg")
        await wait_for(tel.subscribe_position_velocity_ned(), lambda p: p.position.east_m > 15.0, 60.0, "mid-leg")
        await mission.pause_mission()
        await asyncio.sleep(10.0 / SPEED)
        out["paused_mode"] = await tel.flight_mode()
        samples = []
        t_end = asyncio.get_running_loop().time() + 8.0 / SPEED
        async for pv in tel.subscribe_position_velocity_ned():
            samples.append((pv.position.north_m, pv.position.east_m))
            if asyncio.get_running_loop().time() > t_end:
                break
        out["paused"] = samples
        await mission.start_mission()
        await wait_for(mission.subscribe_mission_progress(), lambda p: p.current >= 2, 60.0, "the next item")
        out["resumed"] = True
        await wait_for(mission.subscribe_mission_progress(), lambda p: p.current == p.total, 120.0, "the end")
        await action.land()
        await wait_for(tel.subscribe_armed(), lambda a: not a, 120.0, "disarmed")
    finally:
        mavsdk.destroy()
    return out


def test_pause_mid_mission_holds_and_resume_continues_to_the_next_item(sitl_factory):
    sitl = sitl_factory(speed=SPEED)
    r = asyncio.run(_pause_resume(sitl))
    assert r["paused_mode"] == FlightMode.HOLD
    p = np.array(r["paused"])
    # THEN while paused it holds within 0.5 m (telemetry; it had braked first) and resuming reaches the next item
    assert len(p) > 5 and np.hypot(p[:, 0] - p[:, 0].mean(), p[:, 1] - p[:, 1].mean()).max() <= 0.5
    assert r["resumed"]


async def _fence(sitl) -> dict:
    out = {}
    mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
    try:
        tel, action, fence, param = (TelemetryAsync(system), ActionAsync(system), GeofenceAsync(system),
                                     ParamAsync(system))
        await wait_for(tel.subscribe_health_all_ok(), bool, 60.0, "health all ok")
        home = await wait_for(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 30.0, "home")
        pts = [Point(*offset_to_lat_lon(home.latitude_deg, home.longitude_deg, n, e))
               for n, e in ((20, -20), (20, 20), (-20, 20), (-20, -20))]
        await fence.upload_geofence(GeofenceData([Polygon(pts, FenceType.INCLUSION)], []))
        await param.set_param_int("GF_ACTION", 3)  # return
        # a pymavlink GCS starts replacing the fence with a bigger one and goes silent: the old one stays
        gcs = PymavlinkGcs(sitl.gcs_port)
        try:
            gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0)
            big = []
            for n, e in ((500, -500), (500, 500), (-500, 500), (-500, -500)):
                lat, lon = offset_to_lat_lon(home.latitude_deg, home.longitude_deg, n, e)
                big.append(m.MAVLink_mission_item_int_message(1, 1, 0, 5, 5001, 0, 0, 4, 0, 0, 0, round(lat * 1e7),
                                                              round(lon * 1e7), 0.0, 1))
            out["cut_ack"] = gcs.upload_plan(big, mission_type=1, stop_after=2, timeout_s=7.0)
            kept = gcs.download_plan(mission_type=1)
            out["kept"] = [(k.x, k.y) for k in kept] if kept else None
        finally:
            gcs.close()
        out["fence_points"] = [(round(p.latitude_deg * 1e7), round(p.longitude_deg * 1e7)) for p in pts]
        await action.set_takeoff_altitude(5.0)
        await action.arm()
        await action.takeoff()
        await wait_for(tel.subscribe_flight_mode(), lambda f: f == FlightMode.HOLD, 60.0, "HOLD after the takeoff")
        lat, lon = offset_to_lat_lon(home.latitude_deg, home.longitude_deg, 40.0, 0.0)  # 20 m beyond the fence
        await action.goto_location(lat, lon, home.absolute_altitude_m + 5.0, float("nan"))  # PX4: ACCEPTED
        await asyncio.sleep(5.0 / SPEED)  # ... and ignored
        await action.return_to_launch()
        await wait_for(tel.subscribe_armed(), lambda a: not a, 180.0, "back home, landed and disarmed")
    finally:
        mavsdk.destroy()
    return out


def test_a_goto_outside_an_inclusion_fence_is_ignored_and_a_cut_upload_keeps_the_old_fence(sitl_factory):
    sitl = sitl_factory(speed=SPEED)
    r = asyncio.run(_fence(sitl))
    sitl.stop()
    # THEN the cut-off upload got no ACCEPTED and the old fence came back on download
    assert r["cut_ack"] is None or r["cut_ack"].type != m.MAV_MISSION_ACCEPTED
    assert r["kept"] == r["fence_points"], r
    # AND the Go-to beyond the fence was ignored with PX4's message (the vehicle stayed within 2 m of home, truth),
    # and it returned and landed at home
    truth, ne, _, _ = _track(sitl.log_dir)
    _, _, _, events = _track(sitl.log_dir, "flight.csv")
    assert np.hypot(ne[:, 0], ne[:, 1]).max() < 2.0, np.hypot(ne[:, 0], ne[:, 1]).max()
    last = np.flatnonzero(truth["armed"] == 1)[-1]
    assert math.hypot(*ne[last]) <= 1.0
    texts = [t for _, t in events]
    assert any(t.startswith("Reposition is outside geofence") for t in texts), texts


async def _download_and_import(sitl, plan_path: str) -> tuple[list, list]:
    mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
    try:
        raw = MissionRawAsync(system)
        down = await raw.download_mission()
        imported = await raw.import_qgroundcontrol_mission(plan_path)
    finally:
        mavsdk.destroy()

    def key(i):
        return (i.seq, i.frame, i.command, i.autocontinue, *(None if p != p else round(p, 4) for p in
                (i.param1, i.param2, i.param3, i.param4)), i.x, i.y, round(i.z, 3), i.mission_type)
    return [key(i) for i in down], [key(i) for i in imported.mission_items]


def test_a_plan_file_loaded_at_start_is_what_mavsdk_imports_from_it(sitl_factory):
    from pathlib import Path
    plan = str(Path(__file__).resolve().parents[2] / "examples" / "plans" / "square_20m.plan")
    # GIVEN the SITL started with --mission examples/plans/square_20m.plan (no ground station uploaded anything)
    sitl = sitl_factory("--mission", plan, speed=SPEED)
    # WHEN MAVSDK downloads the vehicle's mission and imports the same file with its own QGC importer
    down, imported = asyncio.run(_download_and_import(sitl, plan))
    sitl.stop()
    # THEN the two are the same items, field for field (NaN where QGC wrote null)
    assert len(down) == 6 and down == imported, (down, imported)


def _fence_items(home: tuple[float, float], circle_radius: float) -> list:
    """MAVSDK's geofence example as MISSION_ITEM_INT: a square around home, then its "no circle" placeholder
    (inclusion, radius ``circle_radius``, at latitude/longitude 0, 0), as MAVSDK's assemble_items encodes them."""
    out = []
    for n, e in ((-11, -11), (11, -11), (11, 11), (-11, 11)):
        lat, lon = offset_to_lat_lon(home[0], home[1], n, e)
        out.append(m.MAVLink_mission_item_int_message(1, 1, 0, 5, 5001, int(not out), 0, 4.0, 0, 0, 0,
                                                      round(lat * 1e7), round(lon * 1e7), 0.0, 1))
    out.append(m.MAVLink_mission_item_int_message(1, 1, 0, 5, 5003, 0, 0, circle_radius, 0, 0, 0, 0, 0, 0.0, 1))
    return out


def test_a_zero_radius_placeholder_circle_is_accepted_and_a_nan_radius_keeps_the_old_fence(sitl_factory):
    # GIVEN a SITL with its home set, and a pymavlink ground station
    sitl = sitl_factory(speed=SPEED)

    async def home_of() -> tuple[float, float]:
        mavsdk, system = await connect(sitl.api_url, timeout_s=60.0)
        try:
            h = await wait_for(TelemetryAsync(system).subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg,
                               60.0, "home")
            return h.latitude_deg, h.longitude_deg
        finally:
            mavsdk.destroy()

    home = asyncio.run(home_of())
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0)
        # WHEN MAVSDK's example fence (a polygon and a radius-0 circle) is uploaded
        ack = gcs.upload_plan(_fence_items(home, 0.0), mission_type=1)
        down = gcs.download_plan(mission_type=1)
        # THEN it is accepted as PX4 accepts it, and downloaded back item for item, the placeholder included
        assert ack is not None and ack.type == m.MAV_MISSION_ACCEPTED, ack
        assert down is not None and [(d.command, d.param1) for d in down] == [(5001, 4.0)] * 4 + [(5003, 0.0)]
        # WHEN the same plan comes with a NaN radius THEN it is refused (INVALID_PARAM1) and the old fence stays
        bad = gcs.upload_plan(_fence_items(home, math.nan), mission_type=1)
        assert bad is not None and bad.type == m.MAV_MISSION_INVALID_PARAM1, bad
        kept = gcs.download_plan(mission_type=1)
        assert kept is not None and [(d.x, d.y, d.param1) for d in kept] == [(d.x, d.y, d.param1) for d in down]
    finally:
        gcs.close()
