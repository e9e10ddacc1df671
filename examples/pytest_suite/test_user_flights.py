"""A user's own SITL integration tests, as they would write them against trirotor-sitl's pytest plugin (installed
with the package: no conftest needed). Run them in parallel with ``pytest -n 2 examples/pytest_suite``.

Waits count simulated time (``run.async_wait_until``), so the same test passes at any ``--sitl-speed``.
"""
from __future__ import annotations

import asyncio
import json
import os
import time

import numpy as np
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def _takeoff_and_land(run, alt_m: float) -> dict:
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await mavsdk.add_any_connection(run.api_url)
    system = await mavsdk.first_autopilot(timeout_s=30.0)
    assert system is not None, "no autopilot"
    tel, action = TelemetryAsync(system), ActionAsync(system)
    state = {"healthy": False, "alt": 0.0, "armed": False}

    async def watch_health():
        async for h in tel.subscribe_health_all_ok():
            state["healthy"] = h

    async def watch_position():
        async for p in tel.subscribe_position():
            state["alt"] = p.relative_altitude_m

    async def watch_armed():
        async for a in tel.subscribe_armed():
            state["armed"] = a

    t0 = time.time()
    tasks = [asyncio.ensure_future(c()) for c in (watch_health, watch_position, watch_armed)]
    try:
        assert await run.async_wait_until(lambda: state["healthy"], 30.0), "not healthy in 30 s (sim time)"
        await action.set_takeoff_altitude(alt_m)
        await action.arm()
        await action.takeoff()
        assert await run.async_wait_until(lambda: abs(state["alt"] - alt_m) < 0.1, 20.0), state
        await run.async_wait_sim(3.0)
        top = state["alt"]
        await action.land()
        assert await run.async_wait_until(lambda: not state["armed"], 30.0), "not disarmed 30 s after land"
        return {"hover_alt": top, "pid": os.getpid(), "wall": (t0, time.time())}
    finally:
        for t in tasks:
            t.cancel()
        mavsdk.destroy()


def test_takeoff_to_one_metre(trirotor_sitl):
    run = trirotor_sitl(seed=11)
    r = asyncio.run(_takeoff_and_land(run, 1.0))
    assert abs(r["hover_alt"] - 1.0) < 0.1
    (run.root / "worker.json").write_text(json.dumps(r))


def test_takeoff_to_two_metres_with_wind(trirotor_sitl):
    run = trirotor_sitl("--wind", "2,1,0", seed=12)
    r = asyncio.run(_takeoff_and_land(run, 2.0))
    assert abs(r["hover_alt"] - 2.0) < 0.1
    truth = np.genfromtxt(run.log_dir / "truth.csv", delimiter=",", names=True)
    assert abs(-truth["pos_d"].min() - 2.0) < 0.2
    (run.root / "worker.json").write_text(json.dumps(r))
