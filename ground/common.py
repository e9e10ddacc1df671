"""Small reusable MAVSDK helpers for ground scripts: connect with a timeout, wait on a stream with a timeout."""
from __future__ import annotations

import asyncio
import math
from typing import AsyncIterator, Awaitable, Callable, TypeVar

from mavsdk import LogLevel, log_subscribe
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

T = TypeVar("T")


class GroundTimeout(TimeoutError):
    """A wait that did not finish in time; the message says what was awaited."""


def quiet_mavsdk(min_level: LogLevel = LogLevel.WARN) -> None:
    """Drop MAVSDK's own console messages below min_level (its DEBUG/INFO lines drown a script's output)."""
    log_subscribe(lambda level, message, file, line: level < min_level)


async def connect(url: str = "udpin://127.0.0.1:14540", timeout_s: float = 10.0,
                  quiet: bool = True) -> tuple[Mavsdk, object]:
    """Open a MAVSDK ground-station instance on ``url`` and return (mavsdk, first autopilot system)."""
    if quiet:
        quiet_mavsdk()
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await mavsdk.add_any_connection(url)
    system = await mavsdk.first_autopilot(timeout_s=timeout_s)
    if system is None:
        mavsdk.destroy()
        raise GroundTimeout(f"no autopilot on {url} within {timeout_s:.0f} s")
    return mavsdk, system


async def wait_for(stream: AsyncIterator[T], predicate: Callable[[T], bool], timeout_s: float, what: str) -> T:
    """The first item of ``stream`` for which ``predicate`` holds, or GroundTimeout after timeout_s."""
    async def first() -> T:
        async for item in stream:
            if predicate(item):
                return item
        raise GroundTimeout(f"stream ended while waiting for {what}")

    try:
        return await asyncio.wait_for(first(), timeout_s)
    except asyncio.TimeoutError:
        raise GroundTimeout(f"timed out after {timeout_s:.0f} s waiting for {what}") from None


async def with_timeout(aw: Awaitable[T], timeout_s: float, what: str) -> T:
    try:
        return await asyncio.wait_for(aw, timeout_s)
    except asyncio.TimeoutError:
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
