#!/usr/bin/env python3
"""Every offboard form MAVSDK has, flown in one sortie as a companion computer would fly a PX4 multicopter: start
offboard on the ground with a position setpoint 5 m up (PX4 lifts off), then position, velocity NED (north, east,
up), body velocity with a yaw rate, position + velocity feed-forward, attitude with a collective thrust, and a
global position; then HOLD and land.

    python -m ground.offboard_tour [--url udpin://127.0.0.1:14540]

The returned report gives each phase's commanded values and its start and end (seconds after ``offboard.start()``
returned, wall clock), so a test can check the flight against the simulator's truth.
"""
from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass, field

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import (
    Attitude,
    OffboardAsync,
    PositionGlobalYaw,
    PositionNedYaw,
    VelocityBodyYawspeed,
    VelocityNedYaw,
)
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, offset_to_lat_lon, wait_for
from ground.console import Console, add_common_options, link_watch, run_main
from trirotor_sitl.options import Parser, help_text

CLIMB_M = 5.0  # [m] the first setpoint: 5 m above the origin, sent while still on the ground
SPEED_MPS = 2.0  # [m/s] the velocity phases
YAW_RATE_DPS = 60.0  # [deg/s] the body-velocity phase
ROLL_DEG = 30.0  # [deg] the attitude phase
HOVER_THRUST = 0.5  # MPC_THR_HOVER: offboard thrust 0.5 hovers


@dataclass
class Phase:
    name: str
    start_s: float
    end_s: float
    command: dict


@dataclass
class TourReport:
    phases: list[Phase] = field(default_factory=list)
    home: tuple[float, float, float] = (math.nan, math.nan, math.nan)  # lat, lon [deg], AMSL [m]
    landed: bool = False

    def phase(self, name: str) -> Phase:
        return next(p for p in self.phases if p.name == name)


async def tour(url: str = "udpin://127.0.0.1:14540", timeout_s: float = 30.0,
               console: Console | None = None) -> TourReport:
    mavsdk, system = await connect(url, timeout_s=timeout_s, console=console)
    rep = TourReport()
    try:
        async with link_watch(system.is_connected_state, "the offboard tour"):
            tel, action, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
            await wait_for(tel.subscribe_health_all_ok(), bool, timeout_s, "health all ok")
            home = await tel.home()
            rep.home = (home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
            await action.arm()
            await off.set_position_ned(PositionNedYaw(0.0, 0.0, -CLIMB_M, 0.0))  # streams before start, as PX4 needs
            await off.start()
            t0 = time.monotonic()

            async def hold(name: str, seconds: float, command: dict) -> None:
                start = time.monotonic() - t0
                await asyncio.sleep(seconds)
                rep.phases.append(Phase(name, start, time.monotonic() - t0, command))

            await hold("climb", 10.0, {"pos_ned": (0.0, 0.0, -CLIMB_M)})
            await off.set_position_ned(PositionNedYaw(4.0, -3.0, -6.0, 90.0))
            await hold("position", 8.0, {"pos_ned": (4.0, -3.0, -6.0), "yaw_deg": 90.0})
            for name, v in (("vel_north", (SPEED_MPS, 0.0, 0.0)), ("vel_east", (0.0, SPEED_MPS, 0.0)),
                            ("vel_up", (0.0, 0.0, -SPEED_MPS))):
                await off.set_velocity_ned(VelocityNedYaw(*v, 90.0))
                await hold(name, 4.0, {"vel_ned": v})
            await off.set_velocity_body(VelocityBodyYawspeed(SPEED_MPS, 0.0, 0.0, YAW_RATE_DPS))
            await hold("vel_body", 6.0, {"forward_mps": SPEED_MPS, "yaw_rate_dps": YAW_RATE_DPS})

            pv = await tel.position_velocity_ned()  # a straight line north at 1 m/s, position and velocity together
            n0, e0, d0 = pv.position.north_m, pv.position.east_m, -8.0
            start = time.monotonic() - t0
            for k in range(51):
                await off.set_position_velocity_ned(PositionNedYaw(n0 + 0.1 * k, e0, d0, 0.0),
                                                    VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
                await asyncio.sleep(0.1)
            rep.phases.append(Phase("pos_vel", start, time.monotonic() - t0, {"line_start_ned": (n0, e0, d0),
                                                                               "vel_ned": (1.0, 0.0, 0.0)}))
            await off.set_position_ned(PositionNedYaw(n0 + 5.0, e0, d0, 0.0))
            await hold("brake", 4.0, {"pos_ned": (n0 + 5.0, e0, d0)})

            yaw = (await tel.attitude_euler()).yaw_deg
            thrust = HOVER_THRUST / math.cos(math.radians(ROLL_DEG))  # keeps the height while banked
            for name, roll in (("roll_right", ROLL_DEG), ("roll_left", -ROLL_DEG)):
                await off.set_attitude(Attitude(roll, 0.0, yaw, thrust))
                await hold(name, 2.0, {"roll_deg": roll, "yaw_deg": yaw, "thrust": thrust})

            lat, lon = offset_to_lat_lon(rep.home[0], rep.home[1], 10.0, 0.0)
            rel_home = PositionGlobalYaw.AltitudeType.REL_HOME
            await off.set_position_global(PositionGlobalYaw(lat, lon, 6.0, 0.0, rel_home))
            await hold("global", 16.0, {"lat_deg": lat, "lon_deg": lon, "alt_rel_m": 6.0, "ned": (10.0, 0.0, -6.0)})

            await off.stop()  # back to HOLD
            await action.land()
            await wait_for(tel.subscribe_armed(), lambda a: not a, 60.0, "disarmed")
            rep.landed = True
            return rep
    finally:
        mavsdk.destroy()


def main(argv: list[str] | None = None) -> int:
    description, _ = help_text(__doc__)
    ap = Parser(prog="python -m ground.offboard_tour", description=description)
    add_common_options(ap, timeout_s=30.0)
    a = ap.parse_args(argv)

    async def body(console: Console) -> int:
        rep = await tour(a.url, a.timeout, console=console)
        for p in rep.phases:
            print(f"{p.name:11s} {p.start_s:6.1f} .. {p.end_s:6.1f} s  {p.command}")
        print("landed and disarmed" if rep.landed else "did not land")
        return 0 if rep.landed else 1
    return run_main(ap.prog, body, a.verbose)

if __name__ == "__main__":
    raise SystemExit(main())
