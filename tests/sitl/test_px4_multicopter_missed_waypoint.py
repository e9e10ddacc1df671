"""PX4's ``test/mavsdk_tests/test_multicopter_missed_waypoint.cpp`` (2026) ported with its steps and criteria: a
mission flown north at 10 m/s (MPC_XY_CRUISE) whose home altitude is lowered by 5 m (DO_SET_HOME) while the
vehicle is 6–12 m short of waypoint 2, so that the waypoint, 20 m above home, moves 5 m down under the vehicle.
The vehicle passes it out of its vertical acceptance (NAV_MC_ALT_RAD 0.8 m): "missed"; it must come back to within
2 m and 0.8 m of it, accept it (the mission goes on past item 2), never fly away from it (10 m further out over
10 s), finish the mission and disarm.

Flown over MAVLink at a speed factor: PX4's loop deadlines (steady_clock: 180 s, then 60 s) are measured here on the
vehicle's clock, which holds the vehicle to at least PX4's pace. PX4's MavlinkPassthrough subscriptions
(GLOBAL_POSITION_INT at 50 Hz, HOME_POSITION, MISSION_CURRENT) read a pymavlink link on the ground-station port;
then the simulator's truth must show the same return.
"""
from __future__ import annotations

import asyncio
import math
import threading

import numpy as np
import pytest
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from pymavlink.dialects.v20 import common as m

from ground.common import offset_to_lat_lon
from tests.sitl.px4_tester import Px4Tester, run_case
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0
GPS_ERR_M = 0.5  # [m] the run's GPS error budget between estimate and truth
CASES = ["Multicopter recovers after missing a waypoint during a home-altitude change"]


def _ne(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """[m] north/east of (lat, lon) from (lat0, lon0) (PX4's CoordinateTransformation.local_from_global)."""
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(lat0))
    den = math.sqrt(1.0 - e2 * s * s)
    return (math.radians(lat - lat0) * a * (1.0 - e2) / den ** 3,
            math.radians(lon - lon0) * a / den * math.cos(math.radians(lat0)))


async def _case(t: Px4Tester) -> dict:
    await t.connect()
    await t.wait_until_ready()
    for name, value in (("NAV_ACC_RAD", 2.0), ("NAV_MC_ALT_RAD", 0.8), ("MPC_XY_VEL_MAX", 12.0),
                        ("MPC_XY_CRUISE", 10.0), ("MPC_Z_V_AUTO_DN", 1.0)):
        await t.param.set_param_float(name, value)
        assert abs(await t.param.get_param_float(name) - value) < 0.01, name
    await t.store_home()
    p = t._pass()
    lock = threading.Lock()
    state = {"home": None, "seq": -1, "positions": []}

    def on_message(x) -> None:
        with lock:
            k = x.get_type()
            if k == "HOME_POSITION":
                state["home"] = x
            elif k == "MISSION_CURRENT":
                state["seq"] = x.seq
            elif k == "GLOBAL_POSITION_INT":
                state["positions"].append((x, state["home"], state["seq"]))
    p.on_message = on_message
    # PX4: set_rate_position(50): GLOBAL_POSITION_INT at 50 Hz (here on the passthrough's link)
    assert await asyncio.to_thread(p.command_int, m.MAV_CMD_SET_MESSAGE_INTERVAL,
                                   (m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 20000.0, 0.0, 0.0), 0, 0, 0.0) == 0
    assert await asyncio.to_thread(p.command_int, m.MAV_CMD_REQUEST_MESSAGE,
                                   (m.MAVLINK_MSG_ID_HOME_POSITION, 0.0, 0.0, 0.0), 0, 0, 0.0) == 0

    home = t.home
    items = []
    for seq, cmd, north, alt in ((0, m.MAV_CMD_NAV_TAKEOFF, 0.0, 20.0), (1, m.MAV_CMD_NAV_WAYPOINT, 60.0, 20.0),
                                 (2, m.MAV_CMD_NAV_WAYPOINT, 100.0, 20.0), (3, m.MAV_CMD_NAV_WAYPOINT, 140.0, 20.0),
                                 (4, m.MAV_CMD_NAV_LAND, 140.0, 5.0)):
        lat, lon = offset_to_lat_lon(home.latitude_deg, home.longitude_deg, north, 0.0)
        items.append(RawItem(seq=seq, frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT, command=cmd, current=int(seq == 0),
                             autocontinue=1, param1=0.0, param2=2.0 if cmd == m.MAV_CMD_NAV_WAYPOINT else 0.0,
                             param3=0.0, param4=0.0, x=round(lat * 1e7), y=round(lon * 1e7), z=alt, mission_type=0))
    wp2 = (items[2].x * 1e-7, items[2].y * 1e-7)
    await t.mission_raw.upload_mission(items)
    await t.sleep_for(1.0)
    await t.arm()
    await t.mission_raw.start_mission()

    sent = accepted = missed = returned = accepted_after_return = diverged = False
    target_home_alt_m = math.nan
    max_dist = 0.0
    outward_since, outward_start = -1.0, 0.0
    times: dict[str, float] = {}
    trace: list = []  # (along, altitude error, seq, home altitude error) after the home change, for a failure
    deadline = t.now_s() + 180.0
    while t.now_s() < deadline and not accepted_after_return and not diverged:
        with lock:
            samples, state["positions"] = state["positions"], []
        for pos, hp, seq in samples:
            along, cross = _ne(wp2[0], wp2[1], pos.lat * 1e-7, pos.lon * 1e-7)
            if (not sent and hp is not None and seq == 2 and -12.0 <= along <= -6.0 and abs(cross) < 1.0
                    and pos.vx > 500 and abs(pos.alt / 1000.0 - (hp.altitude / 1000.0 + 20.0)) < 0.8):
                target_home_alt_m = hp.altitude / 1000.0 - 5.0
                sent = True
                times["home_change_s"] = t.now_s()
                r = await asyncio.to_thread(p.command_int, m.MAV_CMD_DO_SET_HOME, (0.0, 0.0, 0.0, 0.0),
                                            hp.latitude, hp.longitude, target_home_alt_m)
                accepted = r == m.MAV_RESULT_ACCEPTED
                await asyncio.to_thread(p.command_int, m.MAV_CMD_REQUEST_MESSAGE,
                                        (m.MAVLINK_MSG_ID_HOME_POSITION, 0.0, 0.0, 0.0), 0, 0, 0.0)
            if sent and len(trace) < 400 and hp is not None:
                trace.append((round(along, 1), round(pos.alt / 1000.0 - (target_home_alt_m + 20.0), 2), seq,
                              round(hp.altitude / 1000.0 - target_home_alt_m, 2)))
            if not sent or not accepted or hp is None or abs(hp.altitude / 1000.0 - target_home_alt_m) >= 0.15:
                continue
            alt_err = pos.alt / 1000.0 - (target_home_alt_m + 20.0)
            c = p.custom_mode
            pending = seq == 2 and (c >> 16) & 0xFF == 4 and (c >> 24) & 0xFF == 4  # AUTO.MISSION
            dist = math.hypot(along, cross)
            if pending and along > 2.1 and abs(alt_err) > 0.8:
                missed = True
            if missed:
                max_dist = max(max_dist, dist)
                if max_dist > 2.1 and dist <= 2.0 and abs(alt_err) <= 0.8 and not returned:
                    returned = True
                    times["returned_s"] = t.now_s()
                if returned and seq > 2:
                    accepted_after_return = True
                radial = (along * pos.vx / 100.0 + cross * pos.vy / 100.0) / dist if dist > 0.01 else 0.0
                if pending and dist > 2.1 and radial > 0.3 and abs(alt_err) <= 0.8:
                    ts = pos.time_boot_ms / 1000.0
                    if outward_since < 0.0:
                        outward_since, outward_start = ts, dist
                    if ts - outward_since >= 10.0 and dist - outward_start >= 10.0:
                        diverged = True
                else:
                    outward_since = -1.0
        await asyncio.sleep(0.01)
    flags = dict(sent=sent, accepted=accepted, missed=missed, returned=returned,
                 accepted_after_return=accepted_after_return, diverged=diverged)
    assert sent and accepted and missed and not diverged and returned and accepted_after_return, (flags, trace[::10])

    async def finished() -> bool:
        return (await t.mission_raw.is_mission_finished())
    await t.poll(finished, 60.0, "mission finished")
    await t.wait_until_disarmed(60.0)
    return {"max_dist_m": max_dist, "wp2": wp2, "home": (home.latitude_deg, home.longitude_deg), **times}


async def _run(sitl) -> dict:
    return await run_case(sitl, _case)


@pytest.mark.parametrize("case", CASES)
def test_px4_multicopter_missed_waypoint(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN its REQUIREs hold
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl))
    sitl.stop()
    # AND (truth) after the miss the true vehicle came back within 2 m (plus the GPS error) of waypoint 2
    cols, _ = read_csv(sitl.log_dir / "truth.csv")
    n2, e2 = _ne(out["home"][0], out["home"][1], *out["wp2"])
    w = cols["time_us"] >= out["home_change_s"] * 1e6
    d = np.hypot(cols["pos_n"][w] - cols["pos_n"][0] - n2, cols["pos_e"][w] - cols["pos_e"][0] - e2)
    assert d.min() <= 2.0 + GPS_ERR_M, d.min()
    record_property("figure", f"missed waypoint 2 by up to {out['max_dist_m']:.1f} m, came back within 2 m "
                              f"{out['returned_s'] - out['home_change_s']:.1f} s after the home change; truth "
                              f"{d.min():.2f} m; mission finished")
