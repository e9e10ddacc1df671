#!/usr/bin/env python3
"""Flying with sticks through MAVSDK's ManualControl, as a joystick app flies a PX4 multicopter: take off, switch to
Position mode with centred sticks (it holds), push full forward stick for 3 s, centre (it brakes and holds),
switch to Altitude mode with centred sticks (it keeps its height and drifts with the wind), then either land or
(``rc_loss``) stop the sticks and let the manual-control-loss failsafe (NAV_RCL_ACT) take over.

    python -m ground.manual_tour [--url udpin://127.0.0.1:14540]

Sticks stream at 20 Hz from the start, as PX4 needs before a manual mode is accepted. The returned report gives
each phase's start and end (seconds after the takeoff command, wall clock) and the heading of the forward push.
"""
from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, wait_for
from ground.console import Console, add_common_options, link_watch, run_main
from trirotor_sitl.options import Parser, help_text

STICK_HZ = 20.0
CENTRE = (0.0, 0.0, 0.5, 0.0)  # x pitch (+ forward), y roll (+ right), z throttle 0..1 (0.5 holds), r yaw


@dataclass
class ManualReport:
    phases: dict[str, tuple[float, float]] = field(default_factory=dict)  # name → (start, end) [s]
    heading_deg: float = 0.0  # heading during the forward push
    failsafe_s: float = float("nan")  # [s] from the last stick message to the failsafe's mode change (rc_loss)
    failsafe_mode: str = ""  # the flight mode the failsafe chose
    landed: bool = False


async def manual_tour(url: str = "udpin://127.0.0.1:14540", alt: float = 5.0, timeout_s: float = 40.0,
                      rc_loss: bool = False, console: Console | None = None) -> ManualReport:
    mavsdk, system = await connect(url, timeout_s=timeout_s, console=console)
    rep = ManualReport()
    sticks = list(CENTRE)
    try:
        async with link_watch(system.is_connected_state, "the manual tour"):
            tel, action, mc = TelemetryAsync(system), ActionAsync(system), ManualControlAsync(system)
            await wait_for(tel.subscribe_health_all_ok(), bool, timeout_s, "health all ok")

            async def stream() -> None:
                while True:
                    await mc.set_manual_control_input(*sticks)
                    await asyncio.sleep(1.0 / STICK_HZ)

            streamer = asyncio.ensure_future(stream())
            await action.set_takeoff_altitude(alt)
            await action.arm()
            t0 = time.monotonic()
            await action.takeoff()
            await wait_for(tel.subscribe_position(), lambda p: abs(p.relative_altitude_m - alt) < 0.1, timeout_s,
                           f"{alt} m")

            async def phase(name: str, seconds: float, stick: tuple[float, float, float, float] = CENTRE) -> None:
                sticks[:] = stick
                start = time.monotonic() - t0
                await asyncio.sleep(seconds)
                rep.phases[name] = (start, time.monotonic() - t0)

            await mc.start_position_control()
            await phase("pos_hold", 6.0)
            rep.heading_deg = (await tel.heading()).heading_deg
            await phase("forward", 3.0, (1.0, 0.0, 0.5, 0.0))
            await phase("brake_hold", 10.0)
            await mc.start_altitude_control()
            await phase("alt_hold", 8.0)
            if rc_loss:
                streamer.cancel()
                t_last = time.monotonic()  # (the streamer's last message went out at most one period before)
                fm = await wait_for(tel.subscribe_flight_mode(), lambda m: m.name != "ALTCTL", timeout_s,
                                    "a failsafe mode change")
                rep.failsafe_s, rep.failsafe_mode = time.monotonic() - t_last, fm.name
            else:
                await action.land()
                streamer.cancel()
            await wait_for(tel.subscribe_armed(), lambda a: not a, 90.0, "disarmed")
            rep.landed = True
            return rep
    finally:
        mavsdk.destroy()


def main(argv: list[str] | None = None) -> int:
    description, _ = help_text(__doc__)
    ap = Parser(prog="python -m ground.manual_tour", description=description)
    add_common_options(ap, timeout_s=40.0)
    ap.add_argument("--alt", type=float, default=5.0, metavar="M", help="Altitude of the tour in m (default: 5).")
    a = ap.parse_args(argv)

    async def body(console: Console) -> int:
        rep = await manual_tour(a.url, a.alt, a.timeout, console=console)
        for name, (s, e) in rep.phases.items():
            print(f"{name:10s} {s:6.1f} .. {e:6.1f} s")
        print("landed and disarmed" if rep.landed else "did not land")
        return 0 if rep.landed else 1
    return run_main(ap.prog, body, a.verbose)

if __name__ == "__main__":
    raise SystemExit(main())
