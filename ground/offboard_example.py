#!/usr/bin/env python3
"""Offboard control with MAVSDK, as with a PX4 vehicle: take off, stream position setpoints, fly 1 m north and back,
hand back to HOLD, land. PX4's rule applies: setpoints must stream before offboard starts, and the vehicle falls
back to HOLD if they stop for COM_OF_LOSS_T.

    python -m ground.offboard_example [--url udpin://127.0.0.1:14540] [--north 1.0]
"""
from __future__ import annotations

import asyncio
import math

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, wait_for
from ground.console import Console, add_common_options, link_watch, run_main
from trirotor_sitl.options import Parser, help_text


async def goto(tel: TelemetryAsync, off: OffboardAsync, n: float, e: float, d: float, tol: float = 0.15,
               timeout_s: float = 20.0) -> float:
    """Command a local NED position [m]; return the distance [m] still left once within tol (or at the timeout)."""
    await off.set_position_ned(PositionNedYaw(n, e, d, 0.0))
    pv = await wait_for(tel.subscribe_position_velocity_ned(),
                        lambda p: math.dist((p.position.north_m, p.position.east_m, p.position.down_m),
                                            (n, e, d)) < tol,
                        timeout_s, f"position ({n}, {e}, {d})")
    return math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), (n, e, d))


async def run(url: str, north: float, wait_s: float = 20.0, console: Console | None = None) -> dict:
    mavsdk, system = await connect(url, timeout_s=wait_s, console=console)
    try:
        async with link_watch(system.is_connected_state, "the offboard flight"):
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
    description, _ = help_text(__doc__)
    ap = Parser(prog="python -m ground.offboard_example", description=description)
    add_common_options(ap, timeout_s=20.0)
    ap.add_argument("--north", type=float, default=1.0, metavar="M",
                    help="How far north to fly in offboard position control, in m (default: 1).")
    a = ap.parse_args(argv)

    async def body(console: Console) -> int:
        r = await run(a.url, a.north, wait_s=a.timeout, console=console)
        print(f"offboard: reached {a.north} m north (within {r['there']:.2f} m), came back (within {r['back']:.2f} m), "
              "landed and disarmed")
        return 0
    return run_main(ap.prog, body, a.verbose)

if __name__ == "__main__":
    raise SystemExit(main())
