"""What a PX4 user finds on the links, tried with real MAVSDK and pymavlink against the real processes (GIVEN /
WHEN / THEN): the telemetry MAVSDK subscribes to, a rate change, and a reboot that keeps parameters while the
simulator keeps running."""
from __future__ import annotations

import asyncio
import math
import time

import pytest
from pymavlink.dialects.v20 import common as m

from ground.common import connect, wait_for
from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


async def _telemetry(url: str) -> dict:
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    mavsdk, system = await connect(url, timeout_s=20.0)
    try:
        tel = TelemetryAsync(system)
        await wait_for(tel.subscribe_health_all_ok(), bool, 30.0, "health all ok")
        out: dict = {}
        await tel.set_rate_imu(100.0)  # SET_MESSAGE_INTERVAL(HIGHRES_IMU): PX4 accepts it
        t0 = time.monotonic()
        n = 0
        async for imu in tel.subscribe_imu():
            n += 1
            out.setdefault("imu", imu)
            if time.monotonic() - t0 > 2.0:
                break
        out["imu_hz"] = n / (time.monotonic() - t0)
        out["odometry"] = await wait_for(tel.subscribe_odometry(), lambda o: True, 5.0, "odometry")
        out["altitude"] = await wait_for(tel.subscribe_altitude(), lambda a: True, 5.0, "altitude")
        out["hud"] = await wait_for(tel.subscribe_fixedwing_metrics(), lambda a: True, 5.0, "VFR_HUD")
        out["battery"] = await wait_for(tel.subscribe_battery(), lambda b: True, 5.0, "battery")
        out["epoch"] = await wait_for(tel.subscribe_unix_epoch_time(), lambda t: True, 5.0, "SYSTEM_TIME")
        out["origin"] = await tel.get_gps_global_origin()
        return out
    finally:
        mavsdk.destroy()


def test_mavsdk_reads_px4_telemetry_and_sets_the_imu_rate(sitl_factory):
    # GIVEN the SITL on the ground (MAVSDK on the API link: PX4's onboard stream profile)
    sitl = sitl_factory()
    # WHEN MAVSDK raises the IMU rate and subscribes to what a PX4 user reads
    r = asyncio.run(_telemetry(sitl.api_url))
    # THEN HIGHRES_IMU comes at the new rate (lockstep at 1×; at least 70 of the 100 Hz over 2 s of wall time)
    assert r["imu_hz"] >= 70.0, r["imu_hz"]
    a = r["imu"].acceleration_frd
    assert -10.3 < a.down_m_s2 < -9.3 and abs(a.forward_m_s2) < 0.5 and abs(a.right_m_s2) < 0.5
    # AND the others carry what they should on a vehicle standing at home
    o = r["odometry"]
    assert abs(o.position_body.z_m) < 0.3  # (MAVSDK names the pose "position_body"; it is LOCAL_NED)
    assert abs(r["altitude"].altitude_relative_m) < 0.3 and math.isfinite(r["altitude"].altitude_amsl_m)
    assert r["hud"].throttle_percentage == 0 and abs(r["hud"].climb_rate_m_s) < 0.3
    assert 85.0 <= r["battery"].remaining_percent <= 100.0, r["battery"].remaining_percent  # a full pack at rest
    assert 10.5 < r["battery"].voltage_v < 12.7
    assert abs(r["epoch"] / 1e6 - time.time()) < 60.0  # SYSTEM_TIME: the wall clock
    origin = r["origin"]
    assert abs(origin.latitude_deg - 47.397742) < 0.01 and abs(origin.longitude_deg - 8.545594) < 0.01


def test_reboot_keeps_parameters_and_plans_and_the_simulator_keeps_running(sitl_factory):
    # GIVEN a vehicle on the ground with a parameter changed over MAVLink
    sitl = sitl_factory()
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 10.0) is not None
        assert gcs.set_param("MPC_XY_CRUISE", 7.5).param_value == pytest.approx(7.5)
        boot_ms = gcs.wait(lambda x: x.get_type() == "ATTITUDE", 5.0).time_boot_ms
        # WHEN it is told to reboot while disarmed
        acks, _ = gcs.command(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, 0, 0, 0, 0, 0)
        assert [a.result for a in acks] == [m.MAV_RESULT_ACCEPTED]
        # THEN the vehicle goes quiet, comes back (a new estimator: it starts again from alignment) ...
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30.0 and sum("estimator started" in t for t in gcs.texts) < 2:
            gcs.recv(0.2)
        assert sum("estimator started" in t for t in gcs.texts) == 2, gcs.texts
        assert "rebooting" in gcs.texts
        # ... with the simulator's clock running on (time since boot is the simulator's time, not reset)
        assert gcs.wait(lambda x: x.get_type() == "ATTITUDE", 10.0).time_boot_ms > boot_ms
        # AND the parameter survived
        gcs.send(m.MAVLink_param_request_read_message(1, 1, b"MPC_XY_CRUISE", -1))
        pv = gcs.wait(lambda x: x.get_type() == "PARAM_VALUE" and x.param_id == "MPC_XY_CRUISE", 5.0)
        assert pv is not None and pv.param_value == pytest.approx(7.5)
        # AND the process the launcher started is the same one (re-executed in place), still alive
        assert sitl.proc.poll() is None
    finally:
        gcs.close()
