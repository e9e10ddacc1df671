#!/usr/bin/env python3
"""A square mission with MAVSDK, exactly as with a PX4 vehicle: upload 4 waypoints around home (and RTL after the
last), download it back, arm, start, print the progress, wait for the landing; optionally plot the flown track
(from the SITL's truth log) against the plan.

    python -m ground.mission_example [--url udpin://127.0.0.1:14540] [--side 40] [--alt 10] [--speed 5]
                                     [--truth logs/latest/truth.csv --plot out/mission.png]
"""
from __future__ import annotations

import asyncio
import time

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, offset_to_lat_lon, wait_for
from ground.console import Console, add_common_options, link_watch, run_main
from trirotor_sitl.options import Parser, help_text

CORNERS = ((1, 0), (1, 1), (0, 1), (0, 0))  # the square, in units of its side, north/east of home


def square_plan(home_lat: float, home_lon: float, side_m: float, alt_m: float, speed_m_s: float) -> MissionPlan:
    items = []
    for n, e in CORNERS:
        lat, lon = offset_to_lat_lon(home_lat, home_lon, n * side_m, e * side_m)
        items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=alt_m, speed_m_s=speed_m_s,
                                 is_fly_through=False))
    return MissionPlan(items)


def same_plan(a: MissionPlan, b: MissionPlan) -> bool:
    """The items that came back are the items that went up (positions to 1e-7°, i.e. the degE7 wire unit)."""
    if len(a.mission_items) != len(b.mission_items):
        return False
    for x, y in zip(a.mission_items, b.mission_items):
        if abs(x.latitude_deg - y.latitude_deg) > 1.5e-7 or abs(x.longitude_deg - y.longitude_deg) > 1.5e-7:
            return False
        if abs(x.relative_altitude_m - y.relative_altitude_m) > 1e-3 or x.is_fly_through != y.is_fly_through:
            return False
    return True


async def fly(url: str, side_m: float = 40.0, alt_m: float = 10.0, speed_m_s: float = 5.0,
              timeout_s: float = 600.0, quiet: bool = False, wait_s: float = 60.0,
              console: Console | None = None) -> dict:
    """Fly the square; return what happened (downloaded plan identical, progress seen, landed, times)."""
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    mavsdk, system = await connect(url, timeout_s=wait_s, console=console)
    try:
        async with link_watch(system.is_connected_state, "the mission"):
            tel, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
            await wait_for(tel.subscribe_health_all_ok(), bool, 60.0, "health all ok (GPS fix, estimator converged)")
            home = await wait_for(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 30.0, "home")
            plan = square_plan(home.latitude_deg, home.longitude_deg, side_m, alt_m, speed_m_s)
            await mission.set_return_to_launch_after_mission(True)
            await mission.upload_mission(plan)
            back = await mission.download_mission()
            identical = same_plan(plan, back)
            say(f"mission: {len(plan.mission_items)} waypoints uploaded, downloaded back "
                f"{'identical' if identical else 'DIFFERENT'}")
            await action.arm()
            t0 = time.monotonic()
            await mission.start_mission()
            progress = []

            async def watch() -> None:
                async for p in mission.subscribe_mission_progress():
                    if not progress or progress[-1] != (p.current, p.total):
                        progress.append((p.current, p.total))
                        say(f"mission progress: item {p.current} of {p.total}")

            watcher = asyncio.ensure_future(watch())
            await wait_for(tel.subscribe_in_air(), bool, 60.0, "in the air")
            await wait_for(tel.subscribe_armed(), lambda a: not a, timeout_s, "landed and disarmed after the mission")
            watcher.cancel()
            finished = await mission.is_mission_finished()
            say(f"mission finished: {finished}; landed and disarmed {time.monotonic() - t0:.1f} s after the start")
            return {"identical": identical, "progress": progress, "finished": finished, "home": (home.latitude_deg,
                    home.longitude_deg, home.absolute_altitude_m), "wall_s": time.monotonic() - t0}
    finally:
        mavsdk.destroy()


def plot(truth_csv: str, side_m: float, out: str) -> None:
    """The flown track (truth) against the planned square, north up."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from trirotor_sitl.logs import read_csv
    truth, _ = read_csv(truth_csv)
    fig, ax = plt.subplots(figsize=(6, 6))
    plan = [(0, 0)] + [(n * side_m, e * side_m) for n, e in CORNERS]
    ax.plot([p[1] for p in plan], [p[0] for p in plan], "k--", label="plan")
    ax.plot(truth["pos_e"], truth["pos_n"], label="flown (truth)")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal")
    ax.grid(True)
    ax.legend()
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    description, _ = help_text(__doc__)
    ap = Parser(prog="python -m ground.mission_example", description=description)
    add_common_options(ap)
    ap.add_argument("--side", type=float, default=40.0, metavar="M", help="Side of the square in m (default: 40).")
    ap.add_argument("--alt", type=float, default=10.0, metavar="M", help="Altitude above home in m (default: 10).")
    ap.add_argument("--speed", type=float, default=5.0, metavar="M/S", help="Speed on the legs in m/s (default: 5).")
    ap.add_argument("--truth", default="", metavar="FILE", help="The SITL's truth log, for the plot (default: none).")
    ap.add_argument("--plot", default="", metavar="FILE.png",
                    help="Write the track plot here; needs --truth (default: no plot).")
    a = ap.parse_args(argv)
    if a.plot and not a.truth:
        ap.error("--plot needs --truth FILE (the track is drawn from the simulator's truth)")

    async def body(console: Console) -> int:
        r = await fly(a.url, a.side, a.alt, a.speed, wait_s=a.timeout, console=console)
        if a.plot:
            plot(a.truth, a.side, a.plot)
            print(f"plot: {a.plot}")
        return 0 if r["identical"] and r["finished"] else 1
    return run_main(ap.prog, body, a.verbose)

if __name__ == "__main__":
    raise SystemExit(main())
