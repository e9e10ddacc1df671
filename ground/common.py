"""Small reusable MAVSDK helpers for ground scripts: connect with a timeout, wait on a stream with a timeout,
the vehicle's own clock."""
from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import TypeVar

from mavsdk import LogLevel, log_subscribe
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

from ground.console import Console, GroundTimeout, NoAutopilot

T = TypeVar("T")
__all__ = ["GroundTimeout", "NoAutopilot", "VehicleClock", "connect", "offset_to_lat_lon", "quiet_mavsdk",
           "wait_for", "with_timeout"]


# The one log callback this process gives MAVSDK, and the level it filters at (a process-wide resource, so
# module state): MAVSDK's threads call the callback at any time, and subscribing anew frees the previous one under
# them (mavsdk.logging keeps only the latest), which crashed a process that connected 20 times (a segfault in
# c_callback during test_readiness under pytest-xdist). So it is subscribed once and only its level changes.
_quiet: list[LogLevel | None] = []


def quiet_mavsdk(min_level: LogLevel | None = LogLevel.WARN) -> None:
    """Drop MAVSDK's own console messages below min_level (its DEBUG/INFO lines drown a script's output);
    None drops them all (the script says what went wrong in its own words)."""
    if _quiet:
        _quiet[0] = min_level
        return
    _quiet.append(min_level)
    log_subscribe(lambda level, message, file, line: _quiet[0] is None or level < _quiet[0])


async def connect(url: str = "udpin://127.0.0.1:14540", timeout_s: float = 10.0, quiet: bool = True,
                  console: Console | None = None) -> tuple[Mavsdk, object]:
    """Open a MAVSDK ground-station instance on ``url`` and return (mavsdk, first autopilot system);
    NoAutopilot after timeout_s [s, wall] without one. ``console`` shows the wait."""
    if quiet:
        quiet_mavsdk(None)  # "Sending message failed" once a vehicle is gone: the script says it better
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await mavsdk.add_any_connection(url)
    wait = f"waiting up to {timeout_s:g} s (--timeout) for an autopilot on {url}"
    if console is None:
        system = await mavsdk.first_autopilot(timeout_s=timeout_s)
    else:
        with console.step(wait):
            system = await mavsdk.first_autopilot(timeout_s=timeout_s)
            if system is None:
                raise NoAutopilot(f"no autopilot on {url} within {timeout_s:g} s: is the SITL running "
                                  "(trirotor-sitl), and is this its MAVSDK URL?")
    if system is None:
        mavsdk.destroy()
        raise NoAutopilot(f"no autopilot on {url} within {timeout_s:g} s")
    return mavsdk, system


class VehicleClock:
    """The vehicle's time since boot from its IMU stream (HIGHRES_IMU ``time_usec`` via MAVSDK's
    ``Telemetry.imu``), so that a script times its hover and reports its figures in vehicle seconds at any
    speed factor; the wall clock where the vehicle streams no IMU (``source`` says which)."""

    def __init__(self, telemetry) -> None:
        self._tel = telemetry
        self._us = -1
        self._task: asyncio.Future | None = None
        self.source = "wall"

    async def start(self, wait_s: float = 3.0) -> str:
        """Follow the IMU stream; the clock's source once the first sample came (or wait_s [s] passed)."""
        first = asyncio.get_running_loop().create_future()

        async def follow() -> None:
            async for imu in self._tel.subscribe_imu():
                self._us = int(imu.timestamp_us)
                if not first.done():
                    first.set_result(None)

        self._task = asyncio.ensure_future(follow())
        try:
            await asyncio.wait_for(asyncio.shield(first), wait_s)
            self.source = "vehicle"
        except TimeoutError:
            self.source = "wall"
        return self.source

    def now_s(self) -> float:
        """[s] vehicle time since boot (or wall time since an arbitrary origin)."""
        return self._us * 1e-6 if self.source == "vehicle" else time.monotonic()

    def now_us(self) -> int:
        """[µs] vehicle time since boot, -1 on the wall clock (no vehicle time to align logs to)."""
        return self._us if self.source == "vehicle" else -1

    async def sleep(self, dt_s: float) -> None:
        """Until dt_s [s] of this clock passed."""
        end = self.now_s() + dt_s
        while self.now_s() < end:
            await asyncio.sleep(0.01)

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()


class VehicleMessages:
    """The vehicle's STATUSTEXT lines as they arrive (MAVSDK's ``Telemetry.status_text``), so that a refused
    command can say the vehicle's own reason ("Arming denied: battery low ...") instead of COMMAND_DENIED."""

    def __init__(self, telemetry) -> None:
        self._tel = telemetry
        self._texts: list[tuple[float, str]] = []
        self._task: asyncio.Future | None = None

    def start(self) -> None:
        async def follow() -> None:
            async for st in self._tel.subscribe_status_text():
                self._texts.append((time.monotonic(), st.text))
                del self._texts[:-50]

        self._task = asyncio.ensure_future(follow())

    async def since(self, t0: float, wait_s: float = 0.5) -> list[str]:
        """The lines that came after t0 [s, time.monotonic], waiting up to wait_s [s] for one (a STATUSTEXT
        may trail its COMMAND_ACK)."""
        end = time.monotonic() + wait_s
        while not any(t >= t0 for t, _ in self._texts) and time.monotonic() < end:
            await asyncio.sleep(0.02)
        return [text for t, text in self._texts if t >= t0]

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()


async def wait_for(stream: AsyncIterator[T], predicate: Callable[[T], bool], timeout_s: float, what: str) -> T:
    """The first item of ``stream`` for which ``predicate`` holds, or GroundTimeout after timeout_s."""
    async def first() -> T:
        async for item in stream:
            if predicate(item):
                return item
        raise GroundTimeout(f"stream ended while waiting for {what}")

    try:
        return await asyncio.wait_for(first(), timeout_s)
    except TimeoutError:
        raise GroundTimeout(f"timed out after {timeout_s:.0f} s waiting for {what}") from None


async def with_timeout(aw: Awaitable[T], timeout_s: float, what: str) -> T:
    try:
        return await asyncio.wait_for(aw, timeout_s)
    except TimeoutError:
        raise GroundTimeout(f"timed out after {timeout_s:.0f} s: {what}") from None


def offset_to_lat_lon(lat0_deg: float, lon0_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """WGS84 (lat, lon) [deg] of a north/east offset [m] from (lat0, lon0): a flat-earth map on the WGS84 radii
    of curvature (within a few km the error is well under a centimetre)."""
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(lat0_deg))
    den = math.sqrt(1.0 - e2 * s * s)
    r_north = a * (1.0 - e2) / den ** 3
    r_east = a / den * math.cos(math.radians(lat0_deg))
    return lat0_deg + math.degrees(north_m / r_north), lon0_deg + math.degrees(east_m / r_east)
