"""Failsafes in the real two-process SITL (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import time

import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
LAND_MODE = 4 << 16 | 6 << 24


def test_gcs_loss_lands_at_the_threshold(sitl_factory):
    # GIVEN a hovering vehicle, a GCS sending heartbeats at 1 Hz, and NAV_DLL_ACT = land after 3 s
    sitl = sitl_factory("--auto-takeoff", "1.0", "--param", "NAV_DLL_ACT=3", "--param", "COM_DL_LOSS_T=3")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0) is not None
        end = time.monotonic() + 30.0
        hovering = False
        while time.monotonic() < end and not hovering:
            gcs.heartbeat()
            hovering = gcs.wait(lambda x: x.get_type() == "STATUSTEXT" and "takeoff complete" in x.text, 1.0) is not None
        assert hovering
        for _ in range(3):
            gcs.heartbeat()
            gcs.recv(1.0)
        # WHEN the heartbeats stop
        gcs.heartbeat()
        t_last = time.monotonic()
        land = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and x.custom_mode == LAND_MODE, 8.0)
        t_act = time.monotonic()
        # THEN the vehicle switches to LAND 3 s later (± 0.2 s), says why, and lands and disarms
        assert land is not None
        assert 2.8 <= t_act - t_last <= 3.2 + 0.05, t_act - t_last  # + one 20 Hz receive period
        assert gcs.wait_text("GCS link lost") is not None
        disarmed = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and not x.base_mode & 128, 15.0)
        assert disarmed is not None
    finally:
        gcs.close()
