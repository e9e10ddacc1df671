#!/usr/bin/env python3
"""Arm, take off to 1 m, hover, land: a MAVSDK ground script that flies this SITL exactly as it would a real
vehicle. Prints a summary of the hover error and writes a plot.

    python -m ground.takeoff_hover_land [--url udpin://127.0.0.1:14540] [--alt 1.0] [--hover 10] [--plot FILE]
"""
from __future__ import annotations

import argparse
import asyncio
import json
import math
import time
from dataclasses import asdict, dataclass, field

from mavsdk.asyncio.plugins.action import ActionAsync, ActionError, ActionResult
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync

from ground.common import connect, wait_for, with_timeout


@dataclass
class FlightSummary:
    url: str
    autopilot_type: str = ""
    discovered_s: float = math.nan  # [s] from script start to discovery
    healthy_s: float = math.nan  # [s] from discovery to health_all_ok
    takeoff_reached_s: float = math.nan  # [s] from the takeoff command to |h − alt| < 0.05 m
    hover_mean_err_m: float = math.nan  # mean of (h − alt) over the hover, from telemetry
    hover_max_err_m: float = math.nan  # max |h − alt| over the hover, from telemetry
    landed_disarmed_s: float = math.nan  # [s] from the land command to landed and disarmed
    actions: dict = field(default_factory=dict)  # action → "SUCCESS" or the error
    attempts: dict = field(default_factory=dict)  # action → attempts it took (> 1 only on a lossy link)
    samples: list = field(default_factory=list)  # (t [s] since takeoff command, relative altitude [m])
    hover_window: tuple = (math.nan, math.nan)  # [s] since the takeoff command
    takeoff_wall_s: float = math.nan  # [s] wall clock (time.time) of the takeoff command, for log alignment


async def _act(summary: FlightSummary, name: str, call, done=None, tries: int = 3,
               retry_on: tuple = (ActionResult.TIMEOUT,)) -> None:
    """Run an Action call; on a result in ``retry_on`` (TIMEOUT: every ACK lost on a lossy link) try again, up to
    ``tries`` times.

    A retry is safe because the vehicle answers a repeat of a command it already executed without executing it
    again; ``done`` (an async predicate) says whether the first attempt took effect although its ACK was lost
    (e.g. a takeoff that is already under way), in which case the call counts as done.
    """
    for attempt in range(1, tries + 1):
        try:
            await with_timeout(call(), 10.0, name)
            summary.actions[name] = "SUCCESS"
            summary.attempts[name] = attempt
            return
        except ActionError as e:
            if e.result not in retry_on or attempt == tries:
                summary.actions[name] = str(e)
                raise
            if done is not None and await done():
                summary.actions[name] = "SUCCESS"
                summary.attempts[name] = attempt
                return


async def _landing(tel: TelemetryAsync) -> bool:
    """The land command took: PX4's LAND mode, or (any identity) EXTENDED_SYS_STATE says landing or landed."""
    return (await tel.flight_mode()) == FlightMode.LAND or \
        (await tel.landed_state()) in (LandedState.LANDING, LandedState.ON_GROUND)


async def fly(url: str = "udpin://127.0.0.1:14540", alt: float = 1.0, hover_s: float = 10.0,
              timeout_s: float = 60.0) -> FlightSummary:
    s = FlightSummary(url=url)
    t0 = time.monotonic()
    mavsdk, system = await connect(url, timeout_s=timeout_s)
    try:
        s.discovered_s = time.monotonic() - t0
        ap_type = await system.autopilot_type()
        s.autopilot_type = getattr(ap_type, "name", str(ap_type))
        tel, action = TelemetryAsync(system), ActionAsync(system)
        t1 = time.monotonic()
        await wait_for(tel.subscribe_health_all_ok(), bool, timeout_s, "health all ok")
        s.healthy_s = time.monotonic() - t1

        samples: list[tuple[float, float]] = s.samples
        t_cmd = [math.nan]

        async def record() -> None:
            async for p in tel.subscribe_position():
                if math.isfinite(t_cmd[0]):
                    samples.append((time.monotonic() - t_cmd[0], p.relative_altitude_m))

        rec = asyncio.ensure_future(record())
        # a parameter set (MIS_TAKEOFF_ALT) whose every PARAM_VALUE was lost comes back as PARAMETER_ERROR, not
        # TIMEOUT; setting the same value again is harmless, and a real refusal fails every try alike
        await _act(s, "set_takeoff_altitude", lambda: action.set_takeoff_altitude(alt),
                   retry_on=(ActionResult.TIMEOUT, ActionResult.PARAMETER_ERROR))
        await _act(s, "arm", action.arm)
        t_cmd[0] = time.monotonic()
        s.takeoff_wall_s = time.time()
        await _act(s, "takeoff", action.takeoff, done=tel.in_air)
        await wait_for(tel.subscribe_position(), lambda p: abs(p.relative_altitude_m - alt) < 0.05, timeout_s,
                       f"altitude within 0.05 m of {alt} m")
        s.takeoff_reached_s = time.monotonic() - t_cmd[0]
        h0 = time.monotonic() - t_cmd[0]
        await asyncio.sleep(hover_s)
        h1 = time.monotonic() - t_cmd[0]
        s.hover_window = (h0, h1)
        hover = [h - alt for t, h in samples if h0 <= t <= h1]
        if hover:
            s.hover_mean_err_m = sum(hover) / len(hover)
            s.hover_max_err_m = max(abs(e) for e in hover)
        t_land = time.monotonic()
        await _act(s, "land", action.land,
                   done=lambda: _landing(tel))
        await wait_for(tel.subscribe_landed_state(), lambda ls: ls == LandedState.ON_GROUND, timeout_s, "landed")
        await wait_for(tel.subscribe_armed(), lambda a: not a, timeout_s, "disarmed")
        s.landed_disarmed_s = time.monotonic() - t_land
        rec.cancel()
    finally:
        mavsdk.destroy()
    return s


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
    ax.set_xlabel("time since takeoff command [s]")
    ax.set_ylabel("altitude [m]")
    ax.set_title(f"MAVSDK takeoff, hover, land ({summary.autopilot_type})")
    ax.legend(loc="lower center", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="udpin://127.0.0.1:14540")
    ap.add_argument("--alt", type=float, default=1.0)
    ap.add_argument("--hover", type=float, default=10.0)
    ap.add_argument("--plot", default="takeoff_hover_land.png")
    ap.add_argument("--json", default="", help="also write the summary as JSON here")
    a = ap.parse_args(argv)
    s = asyncio.run(fly(a.url, a.alt, a.hover))
    print(f"autopilot            {s.autopilot_type}")
    print(f"discovered after     {s.discovered_s:.2f} s; healthy {s.healthy_s:.2f} s later")
    print(f"takeoff to {a.alt} m     within 0.05 m after {s.takeoff_reached_s:.2f} s")
    print(f"hover {a.hover:.0f} s          mean error {100 * s.hover_mean_err_m:+.1f} cm, "
          f"max |error| {100 * s.hover_max_err_m:.1f} cm (telemetry)")
    print(f"land                 landed and disarmed {s.landed_disarmed_s:.2f} s after the command")
    print(f"actions              {', '.join(f'{k}: {v}' for k, v in s.actions.items())}")
    if a.plot:
        plot(s, a.alt, a.plot)
        print(f"plot                 {a.plot}")
    if a.json:
        d = asdict(s)
        with open(a.json, "w") as f:
            json.dump(d, f)
    ok = all(v == "SUCCESS" for v in s.actions.values())
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
