#!/usr/bin/env python3
"""Arm, take off to 1 m, hover, land: a MAVSDK ground script that flies this SITL exactly as it would a real
vehicle, then prints a summary of the hover error (in vehicle time) and writes a plot.

Each step shows what it waits for and for how long; a failure (no autopilot, a refused command, the link lost)
ends in one line and a non-zero exit code (3: no autopilot, 4: link lost, 1: anything else).

    python -m ground.takeoff_hover_land [--url udpin://127.0.0.1:14540] [--alt 1.0] [--hover 10] [--timeout 60]
"""
from __future__ import annotations

import asyncio
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from mavsdk.asyncio.plugins.action import ActionAsync, ActionError, ActionResult
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync

from ground.common import VehicleClock, VehicleMessages, connect, wait_for, with_timeout
from ground.console import Console, Refused, add_common_options, guarded, run_main, until_lost
from trirotor_sitl.options import Parser

OUT_DIR = Path("out") / "takeoff_hover_land"


@dataclass
class FlightSummary:
    """A flight's figures. Durations after discovery are on ``clock``: "vehicle" (the vehicle's time since boot,
    the same at any speed factor) or "wall" when the vehicle streams no IMU time."""

    url: str
    autopilot_type: str = ""
    clock: str = "wall"
    discovered_s: float = math.nan  # [s, wall] from script start to discovery
    healthy_s: float = math.nan  # [s] from discovery to health_all_ok
    takeoff_reached_s: float = math.nan  # [s] from the takeoff command to |h − alt| < 0.05 m
    hover_mean_err_m: float = math.nan  # mean of (h − alt) over the hover, from telemetry
    hover_max_err_m: float = math.nan  # max |h − alt| over the hover, from telemetry
    landed_disarmed_s: float = math.nan  # [s] from the land command to landed and disarmed
    actions: dict = field(default_factory=dict)  # action → "SUCCESS" or the error
    attempts: dict = field(default_factory=dict)  # action → attempts it took (> 1 only on a lossy link)
    samples: list = field(default_factory=list)  # (t [s] since takeoff command, relative altitude [m])
    hover_window: tuple = (math.nan, math.nan)  # [s] since the takeoff command
    takeoff_time_us: int = -1  # [µs] vehicle time of the takeoff command (the logs' time base); -1 on wall
    takeoff_wall_s: float = math.nan  # [s] wall clock (time.time) of the takeoff command


async def _act(summary: FlightSummary, name: str, call, done=None, tries: int = 3,
               retry_on: tuple = (ActionResult.TIMEOUT,), said: VehicleMessages | None = None) -> None:
    """Run an Action call; on a result in ``retry_on`` (TIMEOUT: every ACK lost on a lossy link) try again, up to
    ``tries`` times. A refusal raises Refused with what the vehicle said about it (``said``), if anything.

    A retry is safe because the vehicle answers a repeat of a command it already executed without executing it
    again; ``done`` (an async predicate) says whether the first attempt took effect although its ACK was lost
    (e.g. a takeoff that is already under way), in which case the call counts as done.
    """
    for attempt in range(1, tries + 1):
        t_sent = time.monotonic()
        try:
            await with_timeout(call(), 10.0, name)
            summary.actions[name] = "SUCCESS"
            summary.attempts[name] = attempt
            return
        except ActionError as e:
            if e.result not in retry_on or attempt == tries:
                summary.actions[name] = str(e)
                result = getattr(e.result, "name", str(e.result))
                reason = "; ".join(await said.since(t_sent)) if said is not None else ""
                raise Refused(f"{name}: {result}" + (f", the vehicle said: {reason}" if reason else "")) from e
            if done is not None and await done():
                summary.actions[name] = "SUCCESS"
                summary.attempts[name] = attempt
                return


async def _landing(tel: TelemetryAsync) -> bool:
    """The land command took: PX4's LAND mode, or (any identity) EXTENDED_SYS_STATE says landing or landed."""
    return (await tel.flight_mode()) == FlightMode.LAND or \
        (await tel.landed_state()) in (LandedState.LANDING, LandedState.ON_GROUND)


async def fly(url: str = "udpin://127.0.0.1:14540", alt: float = 1.0, hover_s: float = 10.0,
              timeout_s: float = 60.0, console: Console | None = None, quiet: bool = True) -> FlightSummary:
    """Connect, wait for health, arm, take off to ``alt`` [m], hover ``hover_s`` [s, vehicle time], land; each
    wait up to timeout_s [s, wall]. ``console`` shows each step live; LinkLost if the vehicle falls silent."""
    con = console or Console.silent()
    s = FlightSummary(url=url)
    t0 = time.monotonic()
    mavsdk, system = await connect(url, timeout_s=timeout_s, console=con, quiet=quiet)
    try:
        s.discovered_s = time.monotonic() - t0
        await guarded(_flight(s, system, con, alt, hover_s, timeout_s),
                      until_lost(system.is_connected_state, "the flight"))
    finally:
        mavsdk.destroy()
    return s


async def _flight(s: FlightSummary, system, con: Console, alt: float, hover_s: float, timeout_s: float) -> None:
    ap_type = await system.autopilot_type()
    s.autopilot_type = getattr(ap_type, "name", str(ap_type))
    tel, action = TelemetryAsync(system), ActionAsync(system)
    clock = VehicleClock(tel)
    said = VehicleMessages(tel)
    said.start()
    s.clock = await clock.start()
    t_seen = clock.now_s()
    limit = f"up to {timeout_s:g} s"
    with con.step(f"waiting {limit} for the vehicle to be ready to arm (attitude, position, home)"):
        await wait_for(tel.subscribe_health_all_ok(), bool, timeout_s, "health all ok")
    s.healthy_s = clock.now_s() - t_seen

    samples: list[tuple[float, float]] = s.samples
    t_cmd = [math.nan]
    alt_now = [math.nan]

    async def record() -> None:
        async for p in tel.subscribe_position():
            alt_now[0] = p.relative_altitude_m
            if math.isfinite(t_cmd[0]):
                samples.append((clock.now_s() - t_cmd[0], p.relative_altitude_m))

    rec = asyncio.ensure_future(record())
    try:
        with con.step(f"setting the takeoff altitude to {alt:g} m and arming"):
            # a parameter set (MIS_TAKEOFF_ALT) whose every PARAM_VALUE was lost comes back as PARAMETER_ERROR,
            # not TIMEOUT; setting the same value again is harmless, and a real refusal fails every try alike
            await _act(s, "set_takeoff_altitude", lambda: action.set_takeoff_altitude(alt),
                       retry_on=(ActionResult.TIMEOUT, ActionResult.PARAMETER_ERROR))
            await _act(s, "arm", action.arm, said=said)
        t_cmd[0] = clock.now_s()
        s.takeoff_time_us, s.takeoff_wall_s = clock.now_us(), time.time()
        takeoff = f"taking off to {alt:g} m ({limit})"
        with con.step(takeoff) as step:
            await _act(s, "takeoff", action.takeoff, done=tel.in_air, said=said)
            await wait_for(tel.subscribe_position(), lambda p: _show(step, takeoff, alt_now[0]) and
                           abs(p.relative_altitude_m - alt) < 0.05, timeout_s, f"altitude within 0.05 m of {alt} m")
        s.takeoff_reached_s = clock.now_s() - t_cmd[0]
        h0 = clock.now_s() - t_cmd[0]
        hover = f"hovering {hover_s:g} s of {s.clock} time at {alt:g} m"
        with con.step(hover) as step:
            ticker = asyncio.ensure_future(_tick(step, hover, clock, t_cmd[0] + h0, alt_now))
            try:
                await clock.sleep(hover_s)
            finally:
                ticker.cancel()
        h1 = clock.now_s() - t_cmd[0]
        s.hover_window = (h0, h1)
        err = [h - alt for t, h in samples if h0 <= t <= h1]
        if err:
            s.hover_mean_err_m = sum(err) / len(err)
            s.hover_max_err_m = max(abs(e) for e in err)
        t_land = clock.now_s()
        landing = f"landing and disarming ({limit})"
        with con.step(landing) as step:
            await _act(s, "land", action.land, done=lambda: _landing(tel), said=said)
            await wait_for(tel.subscribe_landed_state(), lambda ls: _show(step, landing, alt_now[0]) and
                           ls == LandedState.ON_GROUND, timeout_s, "landed")
            await wait_for(tel.subscribe_armed(), lambda a: not a, timeout_s, "disarmed")
        s.landed_disarmed_s = clock.now_s() - t_land
    finally:
        rec.cancel()
        clock.stop()
        said.stop()


def _show(step: Console, text: str, alt_m: float) -> bool:
    """Put the altitude on a step's line (always True: it rides along a wait's predicate)."""
    step.update(f"{text}: altitude {alt_m:.2f} m")
    return True


async def _tick(step: Console, text: str, clock: VehicleClock, start_s: float, alt_now: list[float]) -> None:
    while True:
        step.update(f"{text}: {clock.now_s() - start_s:.1f} s, altitude {alt_now[0]:.2f} m")
        await asyncio.sleep(0.25)


def plot(summary: FlightSummary, alt: float, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = [x[0] for x in summary.samples]
    h = [x[1] for x in summary.samples]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, h, label="relative altitude (GLOBAL_POSITION_INT)")
    ax.axhline(alt, color="k", ls="--", lw=0.8, label=f"target {alt} m")
    ax.axhspan(alt - 0.05, alt + 0.05, color="g", alpha=0.15, label="±0.05 m")
    ax.axvspan(*summary.hover_window, color="b", alpha=0.07, label="hover window")
    ax.set_xlabel(f"time since takeoff command [s, {summary.clock} time]")
    ax.set_ylabel("altitude [m]")
    ax.set_title(f"MAVSDK takeoff, hover, land ({summary.autopilot_type})")
    ax.legend(loc="lower center", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def print_summary(s: FlightSummary, alt: float, hover_s: float) -> None:
    t = "s" if s.clock == "vehicle" else "s (wall)"
    print(f"autopilot            {s.autopilot_type}")
    print(f"discovered after     {s.discovered_s:.2f} s (wall); healthy {s.healthy_s:.2f} {t} later")
    print(f"takeoff to {alt:g} m      within 0.05 m after {s.takeoff_reached_s:.2f} {t}")
    print(f"hover {hover_s:g} {t:<11} mean error {100 * s.hover_mean_err_m:+.1f} cm, "
          f"max |error| {100 * s.hover_max_err_m:.1f} cm (telemetry)")
    print(f"land                 landed and disarmed {s.landed_disarmed_s:.2f} {t} after the command")
    print(f"actions              {', '.join(f'{k}: {v}' for k, v in s.actions.items())}")


def build_parser() -> Parser:
    p = Parser(prog="python -m ground.takeoff_hover_land", description=" ".join(__doc__.split("\n\n")[0].split()))
    add_common_options(p)
    p.add_argument("--alt", type=float, default=1.0, metavar="M", help="Takeoff altitude in m (default: 1).")
    p.add_argument("--hover", type=float, default=10.0, metavar="S",
                   help="Hover time in s of vehicle time (default: 10).")
    p.add_argument("--plot", default=str(OUT_DIR / "takeoff_hover_land.png"), metavar="FILE",
                   help=f"Write the altitude plot here; empty for none (default: {OUT_DIR}/takeoff_hover_land.png).")
    p.add_argument("--json", default="", metavar="FILE", help="Also write the summary as JSON here (default: no).")
    return p


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)

    async def body(console: Console) -> int:
        s = await fly(a.url, a.alt, a.hover, a.timeout, console=console, quiet=not a.verbose)
        console.close()
        print_summary(s, a.alt, a.hover)
        if a.plot:
            Path(a.plot).parent.mkdir(parents=True, exist_ok=True)
            plot(s, a.alt, a.plot)
            print(f"plot                 {a.plot}")
        if a.json:
            Path(a.json).write_text(json.dumps(asdict(s)))
        return 0 if all(v == "SUCCESS" for v in s.actions.values()) else 1

    return run_main("takeoff_hover_land", body, a.verbose)


if __name__ == "__main__":
    raise SystemExit(main())
