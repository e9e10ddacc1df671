#!/usr/bin/env python3
"""Offboard control with MAVSDK, as with a PX4 vehicle: take off, stream position setpoints, fly 1 m north and back,
hand back to HOLD, land. PX4's rule applies: setpoints must stream before offboard starts, and the vehicle falls
back to HOLD if they stop for COM_OF_LOSS_T.

    python -m ground.offboard_example [--url udpin://127.0.0.1:14540] [--north 1.0]
"""
from __future__ import annotations

import argparse
import asyncio
import math

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, wait_for


async def goto(tel: TelemetryAsync, off: OffboardAsync, n: float, e: float, d: float, tol: float = 0.15,
               timeout_s: float = 20.0) -> float:
    """Command a local NED position [m]; return the distance [m] still left once within tol (or at the timeout)."""
    await off.set_position_ned(PositionNedYaw(n, e, d, 0.0))
    pv = await wait_for(tel.subscribe_position_velocity_ned(),
                        lambda p: math.dist((p.position.north_m, p.position.east_m, p.position.down_m), (n, e, d)) < tol,
                        timeout_s, f"position ({n}, {e}, {d})")
    return math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), (n, e, d))


async def run(url: str, north: float) -> dict:
    mavsdk, system = await connect(url, timeout_s=20.0)
    try:
        tel, action, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await wait_for(tel.subscribe_health_all_ok(), bool, 30.0, "health all ok")
        await action.set_takeoff_altitude(1.0)
        await action.arm()
        await action.takeoff()
        await wait_for(tel.subscribe_position(), lambda p: abs(p.relative_altitude_m - 1.0) < 0.05, 20.0, "1 m")
        pv = await tel.position_velocity_ned()
        start = (pv.position.north_m, pv.position.east_m, -1.0)
        await off.set_position_ned(PositionNedYaw(*start, 0.0))  # the stream must run before offboard starts
        await off.start()
        out = {"there": await goto(tel, off, start[0] + north, start[1], -1.0)}
        await asyncio.sleep(2.0)
        out["back"] = await goto(tel, off, *start)
        await off.stop()  # back to HOLD
        await action.land()
        await wait_for(tel.subscribe_armed(), lambda a: not a, 30.0, "disarmed")
        out["ok"] = True
        return out
    finally:
        mavsdk.destroy()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="udpin://127.0.0.1:14540")
    ap.add_argument("--north", type=float, default=1.0)
    a = ap.parse_args(argv)
    r = asyncio.run(run(a.url, a.north))
    print(f"offboard: reached {a.north} m north (within {r['there']:.2f} m), came back (within {r['back']:.2f} m), "
          "landed and disarmed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
