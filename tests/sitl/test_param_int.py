"""Every integer parameter set and read back through MAVSDK's set_param_int / get_param_int, with both
MAVSDK-Python APIs: the native ``mavsdk`` ≥ 4 and the classic gRPC one (``mavsdk-grpc``, the ``mavsdk<4`` API under
its own import name), against the real processes (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import asyncio
import socket

import pytest

from autopilot.core.params import INT32
from autopilot.vehicle.parameters import all_params
from ground.common import connect

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

INT_PARAMS = [p for p in all_params() if p.type == INT32]


def _free_tcp_port() -> int:
    """A TCP port free now, for the classic API's mavsdk_server (gRPC)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _other_value(p) -> int:
    """A valid value other than the default (the default itself when the range has one value)."""
    d = int(p.default)
    return d + 1 if d + 1 <= p.max else (d - 1 if d - 1 >= p.min else d)


async def _native(url: str) -> dict[str, tuple[int, int]]:
    from mavsdk.asyncio.plugins.param import ParamAsync
    mavsdk, system = await connect(url, timeout_s=20.0)
    try:
        param = ParamAsync(system)
        out = {}
        for p in INT_PARAMS:
            v = _other_value(p)
            await param.set_param_int(p.name, v)
            got = await param.get_param_int(p.name)
            await param.set_param_int(p.name, int(p.default))
            out[p.name] = (v, got)
        return out
    finally:
        mavsdk.destroy()


async def _classic(url: str, grpc_port: int) -> dict[str, tuple[int, int]]:
    from mavsdk_grpc import System
    drone = System(port=grpc_port)
    await drone.connect(system_address=url)
    try:
        async for state in drone.core.connection_state():
            if state.is_connected:
                break
        out = {}
        for p in INT_PARAMS:
            v = _other_value(p)
            await drone.param.set_param_int(p.name, v)
            got = await drone.param.get_param_int(p.name)
            await drone.param.set_param_int(p.name, int(p.default))
            out[p.name] = (v, got)
        return out
    finally:
        drone._stop_mavsdk_server()


@pytest.mark.parametrize("api", ["native", "classic"])
def test_every_integer_parameter_round_trips_through_mavsdk(sitl_factory, api):
    # GIVEN the SITL and a MAVSDK of the chosen API on its API port
    sitl = sitl_factory("--speed-factor", "2")
    # WHEN each INT32 parameter is set to a value other than its default, read back, and reset
    if api == "native":
        got = asyncio.run(_native(sitl.api_url))
    else:
        got = asyncio.run(asyncio.wait_for(_classic(sitl.api_url, _free_tcp_port()), 120.0))
    # THEN every call succeeded (an error raises) and every read-back is the value written
    assert set(got) == {p.name for p in INT_PARAMS} and len(got) >= 15
    bad = {k: v for k, v in got.items() if v[0] != v[1]}
    assert not bad, bad
