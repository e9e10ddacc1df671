"""PX4's ``test/mavsdk_tests/test_multicopter_follow_me.py`` (with its tester, autopilot_tester_follow_me.py),
ported case for case with PX4's steps, criteria and limits, flown over MAVLink with MAVSDK's FollowMe and
ManualControl at a speed factor (PX4's tester keeps vehicle time); afterwards judged on the simulator's truth too.

PX4's target simulator: a target starting where the vehicle is, walking north at 2 m/s in one step per report
(1 Hz), with 1 m (position) and 0.1 m/s (velocity) of deterministic noise. One deviation, stated: PX4's RC
adjustment loop counts its 50 Hz iterations as time; here its phases (3 s of stick, 2 s centred) are measured on
the vehicle's clock, so an iteration that takes longer than 20 ms does not lengthen the stick input.
"""
from __future__ import annotations

import asyncio
import math
import random

import numpy as np
import pytest
from mavsdk.asyncio.plugins.follow_me import Config, TargetLocation

from ground.common import offset_to_lat_lon
from tests.sitl.px4_tester import Px4Tester, run_case
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0
TAKEOFF_ALTITUDE_M = 10.0
GPS_ERR_M = 0.5  # [m] the run's GPS error budget between estimate and truth
NAN = math.nan


def follow_me_config(follow_height_m=8.0, follow_distance_m=8.0, follow_angle_deg=180.0,
                     max_tangential_vel_m_s=8.0) -> Config:
    """PX4's follow_me_config: every field set, MAVSDK's C++ defaults."""
    return Config(follow_height_m=follow_height_m, follow_distance_m=follow_distance_m, responsiveness=0.1,
                  altitude_mode=Config.FollowAltitudeMode.CONSTANT, max_tangential_vel_m_s=max_tangential_vel_m_s,
                  follow_angle_deg=follow_angle_deg)


def target_location(lat=NAN, lon=NAN, alt=NAN, vel=(NAN, NAN, NAN)) -> TargetLocation:
    return TargetLocation(latitude_deg=lat, longitude_deg=lon, absolute_altitude_m=alt, velocity_x_m_s=vel[0],
                          velocity_y_m_s=vel[1], velocity_z_m_s=vel[2])


class TargetSimulator:
    """PX4's FollowTargetSimulator: north at 2 m/s, noise seeded by the update count."""

    def __init__(self, start_ned, home) -> None:
        self.pos = list(start_ned)
        self.vel = [0.0, 0.0, 0.0]
        self.home = home
        self.count = 0

    def update(self, dt_s: float) -> None:
        self.vel = [2.0, 0.0, 0.0]
        for i in range(3):
            self.pos[i] += self.vel[i] * dt_s
        self.count += 1

    def _noise(self, std: float):
        r = random.Random(self.count)
        return r.gauss(0.0, std), r.gauss(0.0, std), r.gauss(0.0, std)

    def global_position(self, noise: bool):
        n, e, d = self.pos
        if noise:
            dn, de, dd = self._noise(1.0)
            n, e, d = n + dn, e + de, d + dd
        lat, lon = offset_to_lat_lon(self.home.latitude_deg, self.home.longitude_deg, n, e)
        return lat, lon, d + self.home.absolute_altitude_m  # as PX4's: the down offset added to the home altitude

    def velocity_noisy(self):
        dn, de, dd = self._noise(0.1)
        return self.vel[0] + dn, self.vel[1] + de, self.vel[2] + dd


async def _position_ned(t: Px4Tester):
    p = (await t.tel.position_velocity_ned()).position
    return p.north_m, p.east_m, p.down_m


async def _take_off(t: Px4Tester) -> None:
    await t.connect()
    await t.wait_until_ready()
    await t.store_home()
    await t.arm()
    await t.set_takeoff_altitude(TAKEOFF_ALTITUDE_M)
    await t.takeoff()
    await t.wait_until_hovering()


async def _start_follow_me(t: Px4Tester) -> None:
    await t.follow_me.start()

    async def active() -> bool:
        return bool(await t.follow_me.is_active())
    await t.poll(active, 5.0, "follow-me active")


async def _straight_line(t: Px4Tester, stream_velocity: bool) -> dict:
    tolerance_m, follow_height_m = 11.0, 10.0
    target = TargetSimulator(await _position_ned(t), t.home)
    config = follow_me_config(follow_height_m=follow_height_m, follow_distance_m=8.0, follow_angle_deg=0.0,
                              max_tangential_vel_m_s=15.0)
    await t.sleep_for(1.0)
    await _start_follow_me(t)
    changes = {5: 180.0, 20: 0.0, 35: 45.0, 55: -45.0}
    check_from = min(changes) + 10
    checks = []  # (vehicle time [s], follow angle [deg], target north, east [m])
    worst = 0.0
    for i in range(75):
        target_pos = tuple(target.pos)
        drone = await _position_ned(t)
        if i in changes:
            config.follow_angle_deg = changes[i]
            await t.follow_me.set_config(config)
            check_from = i + 10
        if i > min(changes):
            target.update(1.0)
        if i >= check_from:
            alt = (await t.tel.position()).relative_altitude_m
            t.check(abs(alt - follow_height_m) <= 1.5, f"relative altitude {alt:.1f} m, expected {follow_height_m}")
            dist = math.dist(target_pos, drone)
            t.check(abs(dist - config.follow_distance_m) <= tolerance_m, f"distance to target {dist:.1f} m")
            a = math.radians(config.follow_angle_deg)
            en = drone[0] - target_pos[0] - config.follow_distance_m * math.cos(a)
            ee = drone[1] - target_pos[1] - config.follow_distance_m * math.sin(a)
            t.check(abs(en) < tolerance_m and abs(ee) < tolerance_m,
                    f"follow angle {config.follow_angle_deg}: offset error ({en:.1f}, {ee:.1f}) m")
            worst = max(worst, math.hypot(en, ee))
            checks.append((t.now_s(), config.follow_angle_deg, target_pos[0], target_pos[1]))
        lat, lon, alt = target.global_position(noise=True)
        vel = target.velocity_noisy() if stream_velocity else (NAN, NAN, NAN)
        await t.follow_me.set_target_location(target_location(lat, lon, alt, vel))
        await t.sleep_for(1.0)
    await t.follow_me.stop()
    return {"worst_m": worst, "checks": checks, "dist_m": config.follow_distance_m}


async def _velocity_only(t: Px4Tester) -> dict:
    await t.follow_me.set_config(follow_me_config(follow_angle_deg=180.0))
    await t.sleep_for(1.0)
    await _start_follow_me(t)
    start = await _position_ned(t)
    for _ in range(15):
        await t.follow_me.set_target_location(target_location(vel=(2.0, 1.0, 0.5)))
        await t.sleep_for(1.0)
    moved = math.dist(start, await _position_ned(t))
    assert moved < 4.0, f"moved {moved:.1f} m with velocity only, expected < 4 m"
    return {"moved_m": moved}


async def _rc_adjustment(t: Px4Tester) -> dict:
    rate_hz, follow_height_m, follow_angle_deg, follow_distance_m, vmax = 50, 10.0, 0.0, 10.0, 8.0
    dist_speed, height_speed, angle_speed = 2.0, 1.5, 1.5  # FlightTaskAutoFollowTarget.hpp's adjustment speeds
    target = TargetSimulator(await _position_ned(t), t.home)
    await t.follow_me.set_config(follow_me_config(follow_height_m, follow_distance_m, follow_angle_deg, vmax))
    stationary = target_location(*target.global_position(noise=False))
    target_pos = await _position_ned(t)
    await _start_follow_me(t)
    out: dict = {}
    phase = 0  # 0 settle, 1 throttle up, 2 centre, 3 pitch, 4 centre, 5 roll, 6 centre, 7 rest
    edges = [5.0, 8.0, 10.0, 13.0, 15.0, 18.0, 20.0, 60.0]
    t0 = t.now_s()
    before = {}
    while True:
        el = t.now_s() - t0
        if el > edges[-1]:
            break
        await t.follow_me.set_target_location(stationary)
        d = await _position_ned(t)
        height, dist = -d[2], math.hypot(d[0] - target_pos[0], d[1] - target_pos[1])
        angle = math.atan2(d[1] - target_pos[1], d[0] - target_pos[0])
        new_phase = next(k for k, e in enumerate(edges) if el < e)
        if new_phase != phase:  # the checks at the phase edges, each against the state before its stick input
            if new_phase == 1:
                before["height"] = height
            elif new_phase == 3:
                out["height_up_m"] = height - before["height"]
                t.check(out["height_up_m"] > height_speed * 3.0 * 0.5,
                        f"follow height went up {out['height_up_m']:.1f} m, expected > {height_speed * 1.5:.2f}")
                before["dist"] = dist
            elif new_phase == 5:
                out["dist_up_m"] = dist - before["dist"]
                t.check(out["dist_up_m"] > dist_speed * 3.0 * 0.25,
                        f"follow distance went up {out['dist_up_m']:.1f} m, expected > {dist_speed * 0.75:.2f}")
                before["angle"] = angle
            elif new_phase == 7:
                out["angle_up_rad"] = math.remainder(angle - before["angle"], 2 * math.pi)
                expected = min(angle_speed, vmax / dist) * 3.0 * 0.5
                out["angle_expected_rad"] = expected
                t.check(out["angle_up_rad"] > expected,
                        f"follow angle went up {out['angle_up_rad']:.2f} rad, expected > {expected:.2f}")
            phase = new_phase
        x, y = (1.0 if phase == 3 else 0.0), (1.0 if phase == 5 else 0.0)
        z = 1.0 if phase == 1 else 0.5
        await t.manual.set_manual_control_input(x, y, z, 0.0)
        await t.sleep_for(1.0 / rate_hz)
    return out


async def _flight(t: Px4Tester, case: str) -> dict:
    await _take_off(t)
    if case == "position":
        out = await _straight_line(t, False)
    elif case == "position_and_velocity":
        out = await _straight_line(t, True)
    elif case == "velocity_streaming_only":
        out = await _velocity_only(t)
    else:
        out = await _rc_adjustment(t)
    await t.land()
    await t.wait_until_disarmed(300.0)
    if case == "velocity_streaming_only":
        out["home_m"] = t.truth_distance_from_home()
        assert out["home_m"] < 1.0, f"landed {out['home_m']:.2f} m from home (PX4: within 1 m)"
    return out


async def _run(sitl, case: str) -> dict:
    return await run_case(sitl, lambda t: _flight(t, case))


CASES = {  # PX4's test names → our case keys
    "test_follow_target_streaming[position]": "position",
    "test_follow_target_streaming[position_and_velocity]": "position_and_velocity",
    "test_follow_target_velocity_streaming_only": "velocity_streaming_only",
    "test_follow_target_rc_adjustment": "rc_adjustment",
}

FIGURES = {
    "position": lambda o: f"within {o['worst_m']:.1f} m of the follow point at every angle (estimate; truth "
                          f"{o['truth_worst_m']:.1f} m; limit 11 m per axis)",
    "velocity_streaming_only": lambda o: f"moved {o['moved_m']:.2f} m (limit 4 m); landed {o['home_m']:.2f} m from "
                                         "home (limit 1 m)",
    "rc_adjustment": lambda o: f"height +{o['height_up_m']:.1f} m (limit > 2.25), distance +{o['dist_up_m']:.1f} m "
                               f"(limit > 1.5), angle +{o['angle_up_rad']:.2f} rad (limit > "
                               f"{o['angle_expected_rad']:.2f})",
}
FIGURES["position_and_velocity"] = FIGURES["position"]


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_follow_me(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria (its checks and asserts)
    sitl = sitl_factory(speed=SPEED)
    key = CASES[case]
    out = asyncio.run(_run(sitl, key))
    sitl.stop()
    # AND on the simulator's truth: at each check the true vehicle is within PX4's 11 m per axis (plus the GPS
    # error) of the follow point of the true target
    if "checks" in out:
        cols, _ = read_csv(sitl.log_dir / "truth.csv")
        tt = cols["time_us"] * 1e-6
        worst = 0.0
        for when, angle, tn, te in out["checks"]:
            i = min(int(np.searchsorted(tt, when)), len(tt) - 1)
            a = math.radians(angle)
            en = cols["pos_n"][i] - tn - out["dist_m"] * math.cos(a)
            ee = cols["pos_e"][i] - te - out["dist_m"] * math.sin(a)
            assert abs(en) < 11.0 + GPS_ERR_M and abs(ee) < 11.0 + GPS_ERR_M, (when, angle, en, ee)
            worst = max(worst, math.hypot(en, ee))
        out["truth_worst_m"] = worst
    record_property("figure", FIGURES[key](out))
