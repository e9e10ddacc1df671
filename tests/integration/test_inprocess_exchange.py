"""The in-process SITL's exchange without frames (payload values through ``mavwire.Spec.through``) flies exactly
the flight that real MAVLink frames give (``wire=True``): skipping the framing changes the speed, never a number.
"""
from __future__ import annotations

import hashlib

from autopilot.commander.script import FlightScript
from simulator.environment import Environment, Wind
from trirotor_sitl.inprocess import BATTERY_EVERY, InProcessSitl

STEPS = 4500  # 18 s: takeoff to 1 m, 6 s hover, landing, auto-disarm


def _fly(wire: bool) -> tuple[str, list[tuple[int, int, str]], InProcessSitl]:
    env = Environment(wind=Wind(steady_ned=(1.0, 0.5, 0.0), gust_sigma=(0.4, 0.4, 0.2)))
    s = InProcessSitl(seed=23, env=env, script=FlightScript(takeoff_alt_m=1.0, land_after_s=6.0), battery_soc=0.6,
                      wire=wire)
    h = hashlib.sha256()
    for _ in range(STEPS):
        s.step()
        h.update(repr(s.core.truth()).encode())
        h.update(repr(s.vehicle.snapshot().battery).encode())
    return h.hexdigest(), [(e.time_us, e.severity, e.text) for e in s.events], s


def test_payload_values_and_real_frames_fly_the_same_flight():
    # GIVEN one seeded flight in wind and gusts with GPS (5 Hz) and BATTERY_STATUS (2 Hz) in play
    # WHEN it is flown once exchanging framed bytes and once exchanging payload values
    framed_hash, framed_events, framed = _fly(wire=True)
    direct_hash, direct_events, direct = _fly(wire=False)
    # THEN the framed run really went through the frame reader (every datagram on its fast path) ...
    n_msgs = STEPS + STEPS // BATTERY_EVERY
    assert framed._ap_reader.fast >= n_msgs and framed._ap_reader.fallback == 0
    assert framed._sim_reader.fast == STEPS and direct._ap_reader.fast == 0
    # ... the flight flew (took off, landed, disarmed) and read the battery ...
    texts = [t for _, _, t in framed_events]
    assert any("akeoff" in t for t in texts) and not framed.vehicle.snapshot().armed, texts
    battery = framed.vehicle.snapshot().battery
    assert battery is not None and battery.time_us >= (STEPS - BATTERY_EVERY) * 4000 and 10.0 < battery.voltage_v < 12.6
    # ... and both give the same truth at every step, the same battery readings and the same events
    assert direct_hash == framed_hash
    assert direct_events == framed_events
