"""Flying with sticks through real MAVSDK ManualControl against the real processes, judged against truth (GIVEN /
WHEN / THEN): Position mode holds with centred sticks and flies forward at full stick, Altitude mode keeps its
height while the wind drifts it, and silence on the stick stream triggers the manual-control-loss failsafe."""
from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from ground.manual_tour import manual_tour
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def test_mavsdk_manual_control_position_altitude_and_stick_loss(sitl_factory):
    # GIVEN the SITL in real time with a 3 m/s wind from the south, and the stick-loss action set to Land
    sitl = sitl_factory("--wind", "3,0,0", "--param", "NAV_RCL_ACT=3")
    # WHEN a MAVSDK script takes off to 5 m, streams sticks, flies POSCTL (centred, full forward 3 s, centred)
    # and ALTCTL (centred), then stops the stick stream
    rep = asyncio.run(manual_tour(sitl.api_url, rc_loss=True))
    sitl.stop()
    tr, _ = read_csv(sitl.log_dir / "truth.csv")
    _, events = read_csv(sitl.log_dir / "flight.csv")
    t0 = [t for t, text in events if text.endswith("-> takeoff")][0]
    t = (tr["time_us"] - t0) * 1e-6
    p = np.stack([tr["pos_n"], tr["pos_e"], tr["pos_d"]], 1)

    def window(name: str, last_s: float | None = None) -> np.ndarray:
        a, b = rep.phases[name]
        return (t >= (a if last_s is None else b - last_s)) & (t <= b)

    # THEN with centred sticks POSCTL held its position within 0.3 m (and its height within 0.3 m)
    w = window("pos_hold")
    hold = p[w]
    assert np.hypot(*(hold[:, :2] - hold[0, :2]).T).max() <= 0.3
    assert np.abs(hold[:, 2] - hold[0, 2]).max() <= 0.3
    # AND 3 s of full forward stick moved it at least 10 m forward (along its heading)
    h = math.radians(rep.heading_deg)
    w = window("forward")
    ahead = (p[w][-1, :2] - p[w][0, :2]) @ np.array([math.cos(h), math.sin(h)])
    assert ahead >= 10.0, ahead
    # AND centred again it braked (from about 9 m/s) and held where it stopped: the last 4 s within 0.3 m
    stop = p[window("brake_hold", 4.0)]
    assert np.hypot(*(stop[:, :2] - stop[0, :2]).T).max() <= 0.3
    # AND in ALTCTL with centred sticks it kept its height within 0.3 m while the wind carried it (it drifted
    # more than 2 m: there is no position hold in this mode)
    alt = p[window("alt_hold")]
    assert np.abs(alt[:, 2] - alt[0, 2]).max() <= 0.3
    assert np.hypot(*(alt[-1, :2] - alt[0, :2])) > 2.0
    # AND when the sticks went silent the failsafe landed it after COM_RC_LOSS_T (0.5 s; the last stick message
    # left up to one 50 ms stream period before the script's clock started) and it disarmed on the ground
    assert rep.failsafe_mode == "LAND", rep.failsafe_mode
    assert 0.4 <= rep.failsafe_s <= 0.7, rep.failsafe_s
    assert rep.landed
    assert any("manual control lost" in text for _, text in events)
