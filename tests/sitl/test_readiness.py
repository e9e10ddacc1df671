"""Ready means ready: the first lines of almost every MAVSDK example wait for ``telemetry.health()`` to report a
global position and home, then call ``action.arm()``. On PX4 that always arms (EKF2 publishes a global position
only once its attitude is aligned); here it must too, from every fresh start (issue 22: 10 of 17 fresh starts
were refused "attitude estimate not converged" before the height and position estimates waited for the
attitude's first convergence)."""
from __future__ import annotations

import asyncio
import time

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import VehicleMessages, connect, wait_for

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
FRESH_STARTS = 20


async def _wait_then_arm(url: str) -> tuple[float, str]:
    """The MAVSDK examples' pattern; (wall seconds until ready, "ok" or the refusal with the vehicle's reason)."""
    mavsdk, system = await connect(url, timeout_s=30.0)
    try:
        tel, action = TelemetryAsync(system), ActionAsync(system)
        said = VehicleMessages(tel)
        said.start()
        t0 = time.monotonic()
        await wait_for(tel.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok, 60.0,
                       "global position and home")
        t_ready = time.monotonic()
        try:
            await action.arm()
        except ActionError as e:
            return t_ready - t0, f"{e.result}: {await said.since(t_ready)}"
        return t_ready - t0, "ok"
    finally:
        mavsdk.destroy()


async def _pair(urls: list[str]) -> list[tuple[float, str]]:
    """The pattern against each vehicle of one launch at once (each its own MAVSDK, its own fresh start)."""
    return list(await asyncio.gather(*(_wait_then_arm(u) for u in urls)))


def test_wait_for_position_and_home_then_arm_succeeds_from_every_fresh_start(trirotor_sitl):
    # GIVEN 20 fresh SITL starts, each with its own noise seed, in real time: the race is between the vehicle's
    # clock and MAVSDK's wall-clock health updates, so a speed factor would hide it (measured before the fix:
    # 6 of 6 starts refused at speed 1, 1 of 20 at speed 2). They start two at a time (``--count 2``: two
    # vehicles, each its own simulator, autopilot and seed, started at the same instant), which only adds load
    outcomes = []
    for seed in range(0, FRESH_STARTS, 2):
        sitl = trirotor_sitl(seed=seed, speed=1.0, count=2)
        try:
            # WHEN a script waits for a global position and home, then arms at once
            outcomes += asyncio.run(_pair([v.api_url for v in sitl.vehicles]))
        finally:
            sitl.stop()
    # THEN every start armed at the first try
    assert len(outcomes) == FRESH_STARTS
    refused = [(i, r) for i, (_, r) in enumerate(outcomes) if r != "ok"]
    assert not refused, refused
