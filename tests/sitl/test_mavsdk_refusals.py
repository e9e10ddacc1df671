"""Refusals seen through real MAVSDK: the right result, a STATUSTEXT that says why, and MAVSDK keeps running."""
from __future__ import annotations

import asyncio

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError, ActionResult
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, wait_for
from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


async def _refused(coro) -> ActionResult:
    try:
        await coro
    except ActionError as e:
        return e.result
    return ActionResult.Result.SUCCESS if hasattr(ActionResult, "Result") else "SUCCESS"


async def _scenario(sitl) -> dict:
    out: dict = {}
    mavsdk, system = await connect(sitl.api_url, timeout_s=10.0)
    try:
        tel, action = TelemetryAsync(system), ActionAsync(system)
        texts: list[str] = []

        async def collect() -> None:
            async for st in tel.subscribe_status_text():
                texts.append(st.text)

        task = asyncio.ensure_future(collect())
        # arm while the estimator has not converged (right after start)
        out["arm_unhealthy"] = await _refused(action.arm())
        await asyncio.sleep(0.5)
        out["arm_unhealthy_text"] = list(texts)
        # takeoff while disarmed
        out["takeoff_disarmed"] = await _refused(action.takeoff())
        await wait_for(tel.subscribe_health_all_ok(), bool, 30.0, "health all ok")
        # arm with a low battery (the simulator starts at 10 % charge)
        texts.clear()
        out["arm_low_battery"] = await _refused(action.arm())
        await asyncio.sleep(0.5)
        out["arm_low_battery_text"] = list(texts)
        # meanwhile a pymavlink GCS sends an unknown command, a command for another system, a bad parameter
        gcs = PymavlinkGcs(sitl.gcs_port)
        try:
            gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 3.0)
            out["unknown_cmd"] = [a.result for a in gcs.command(31999)[0]]
            out["other_system"] = [a.result for a in gcs.command(400, 1.0, target=77, timeout_s=0.8)[0]]
            out["param_out_of_range"] = gcs.set_param("MIS_TAKEOFF_ALT", -3.0).param_value
            out["param_text"] = gcs.wait_text("MIS_TAKEOFF_ALT")
        finally:
            gcs.close()
        # and MAVSDK is still alive and connected, with fresh telemetry
        out["connected"] = await system.is_connected()
        pos = await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m == p.relative_altitude_m,
                             5.0, "a position update")
        out["position_ok"] = pos is not None
        task.cancel()
    finally:
        mavsdk.destroy()
    return out


def test_refusals_through_mavsdk(sitl_factory):
    # GIVEN the SITL with a battery at 10 % (COM_ARM_BAT_MIN is 20 %)
    sitl = sitl_factory("--battery-soc", "0.10")
    # WHEN MAVSDK and a pymavlink GCS try what must be refused
    r = asyncio.run(_scenario(sitl))
    denied = ActionResult.COMMAND_DENIED
    # THEN each refusal has the right result and a reason a pilot can read
    assert r["arm_unhealthy"] == denied and any("Arming denied" in t for t in r["arm_unhealthy_text"]), r
    assert r["takeoff_disarmed"] == denied, r
    assert r["arm_low_battery"] == denied and any("battery low" in t for t in r["arm_low_battery_text"]), r
    assert r["unknown_cmd"] == [3] and r["other_system"] == [], r  # UNSUPPORTED; no ACK for system 77
    assert r["param_out_of_range"] == pytest.approx(2.5) and "outside" in r["param_text"], r  # PX4 default kept
    # AND MAVSDK kept running and connected
    assert r["connected"] and r["position_ok"]
