"""Every MAVSDK offboard form flown by a real MAVSDK script against the real processes, judged against the
simulator's truth (GIVEN / WHEN / THEN). The script is ``ground/offboard_tour.py``; the SITL runs in lockstep at
real time, so the phases' wall-clock times map onto simulated time from the moment offboard started.

Tolerances: horizontal positions within 0.6 m of the target (the estimate cannot beat the GPS bias, σ 0.3 m per
axis with a 300 s correlation time, plus 0.1 m of tracking), heights within 0.2 m (barometer-held), velocities
within 10 % (the issue's figure), the bank within 2° once settled (ω_n = 6 rad/s: settled well within 1.5 s).
"""
from __future__ import annotations

import asyncio

import numpy as np
import pytest

from ground.offboard_tour import tour
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


class Truth:
    def __init__(self, log_dir, t0_us: int) -> None:
        tr, _ = read_csv(log_dir / "truth.csv")
        self.t = (tr["time_us"] - t0_us) * 1e-6  # [s] after offboard started
        self.p = np.stack([tr["pos_n"], tr["pos_e"], tr["pos_d"]], 1)
        self.v = np.stack([tr["vel_n"], tr["vel_e"], tr["vel_d"]], 1)
        q = np.stack([tr[k] for k in ("q_w", "q_x", "q_y", "q_z")], 1)
        self.roll = np.degrees(np.arctan2(2 * (q[:, 0] * q[:, 1] + q[:, 2] * q[:, 3]),
                                          1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)))
        self.r = np.degrees(tr["omega_z"])
        self.on_ground = tr["on_ground"]

    def last(self, phase, seconds: float) -> np.ndarray:
        """Samples of the last `seconds` of a phase."""
        return (self.t >= phase.end_s - seconds) & (self.t <= phase.end_s)


def _check_position(tr: Truth, phase, target, seconds: float = 2.0) -> None:
    w = tr.last(phase, seconds)
    err = tr.p[w] - np.asarray(target)
    h, v = np.hypot(err[:, 0], err[:, 1]).max(), np.abs(err[:, 2]).max()
    assert h <= 0.6 and v <= 0.2, (phase.name, h, v)


def test_every_offboard_form_flies_as_commanded(sitl_factory):
    # GIVEN the SITL in real time, disarmed on the ground
    sitl = sitl_factory()
    # WHEN a MAVSDK script arms, streams a position 5 m up, starts offboard on the ground and flies every form
    rep = asyncio.run(tour(sitl.api_url, timeout_s=40.0))
    sitl.stop()
    assert rep.landed
    _, events = read_csv(sitl.log_dir / "flight.csv")
    t0 = [t for t, text in events if text.endswith("-> offboard")][0]
    tr = Truth(sitl.log_dir, t0)
    # THEN offboard lifted it from the ground to 5 m
    climb = rep.phase("climb")
    assert tr.on_ground[tr.last(climb, climb.end_s)][0] == 1
    _check_position(tr, climb, (0.0, 0.0, -5.0))
    # AND the position setpoint (with a 90° heading) was reached and held
    _check_position(tr, rep.phase("position"), (4.0, -3.0, -6.0))
    # AND each NED velocity was flown at 2 m/s within 10 %, the other axes near zero
    for name, axis, sign in (("vel_north", 0, 1.0), ("vel_east", 1, 1.0), ("vel_up", 2, -1.0)):
        v = tr.v[tr.last(rep.phase(name), 1.5)].mean(0)
        assert abs(sign * v[axis] - 2.0) <= 0.2, (name, v)
        assert all(abs(v[k]) <= 0.25 for k in range(3) if k != axis), (name, v)
    # AND the body velocity with a 60°/s yaw rate turned at 60°/s and flew 2 m/s (within 10 %)
    w = tr.last(rep.phase("vel_body"), 3.0)
    assert abs(tr.r[w].mean() - 60.0) <= 6.0, tr.r[w].mean()
    speed = np.hypot(tr.v[w, 0], tr.v[w, 1]).mean()
    assert abs(speed - 2.0) <= 0.2, speed
    # AND position + velocity flew the 1 m/s line north: over its last 2 s within 0.3 m (+ the GPS bias) of the
    # streamed point across and along the line, moving north at the streamed 1 m/s within 20 % (the position term
    # is still taking out the overshoot of the line's start)
    pv = rep.phase("pos_vel")
    w = tr.last(pv, 2.0)
    e0 = pv.command["line_start_ned"][1]
    assert np.abs(tr.p[w, 1] - e0).max() <= 0.6, np.abs(tr.p[w, 1] - e0).max()
    fl, _ = read_csv(sitl.log_dir / "flight.csv")
    sp_n = np.interp(tr.t[w], (fl["time_us"] - t0) * 1e-6, fl["sp_n"])  # the setpoint in force (autopilot log)
    assert np.abs(tr.p[w, 0] - sp_n).max() <= 0.6, np.abs(tr.p[w, 0] - sp_n).max()
    assert 0.8 <= tr.v[w, 0].mean() <= 1.2, tr.v[w, 0].mean()
    # AND the attitude setpoints banked the vehicle 30° right, then 30° left, each held within 2°
    for name, roll in (("roll_right", 30.0), ("roll_left", -30.0)):
        w = tr.last(rep.phase(name), 0.5)
        assert np.abs(tr.roll[w] - roll).max() <= 2.0, (name, tr.roll[w].min(), tr.roll[w].max())
    # AND the global setpoint (10 m north of home, 6 m above it) was reached and held
    g = rep.phase("global")
    _check_position(tr, g, g.command["ned"], seconds=3.0)
