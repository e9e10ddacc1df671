#!/usr/bin/env python3
"""Navigation benchmark: a square mission of long legs flown by the whole stack in one process (the simulator core
and the full autopilot joined by the HIL codecs; trirotor_sitl.inprocess), judged against truth.

Default: the long-range case of issue 11 — 200 m legs at 10 m/s, 25 m up, a 5 m/s wind from the north with 1 m/s
gusts. Prints, side by side for the listed seeds: cross-track RMS and max on the legs, the speed held mid-leg, the
time to complete (takeoff to landed), peak tilt about the hover trim, the share of control steps with the rotors or
the tail servo at a limit and the longest such run, and the share where the allocation had to limit the demanded
moment (yaw shed first, PX4-like) without an actuator at its limit.

    python scripts/bench_navigation.py [--side 200] [--alt 25] [--speed 10] [--wind 5] [--gust 1] [--seeds 1,2,3]
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import MissionItem, Mode
from autopilot.navigation.plan import make_plan
from simulator.environment import Environment, Wind
from trirotor_sitl.inprocess import InProcessSitl
from trirotor_sitl.track import leg_stats, overall

CORNERS = ((1, 0), (1, 1), (0, 1), (0, 0))
NAN = math.nan


def mission(home: tuple[float, float, float], side: float, alt: float) -> list[MissionItem]:
    fe = FlatEarth(home[0], home[1])
    items = [MissionItem(0, 6, 22, 1, 1, NAN, NAN, NAN, NAN, round(home[0] * 1e7), round(home[1] * 1e7), alt, 0)]
    for n, e in CORNERS:
        lat, lon = fe.to_geodetic(n * side, e * side)
        items.append(MissionItem(len(items), 6, 16, 0, 1, 0.5, 1.0, 0.0, NAN, round(lat * 1e7), round(lon * 1e7),
                                 alt, 0))
    items.append(MissionItem(len(items), 2, 20, 0, 1, NAN, NAN, NAN, NAN, 0, 0, 0.0, 0))
    return items


def fly(seed: int, side: float, alt: float, speed: float, wind: float, gust: float) -> dict:
    env = Environment(wind=Wind(steady_ned=(wind, 0.0, 0.0), gust_sigma=(gust, gust, gust / 2)))
    s = InProcessSitl(seed=seed, env=env, params={"MPC_XY_CRUISE": speed})
    if not s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 60.0):
        raise RuntimeError("the vehicle never became ready to arm")
    v = s.vehicle
    _, why = v.requests.commit_plan(make_plan(0, mission(v.snapshot().home, side, alt)))
    if why or v.requests.mission_start(0).result:
        raise RuntimeError(f"mission refused: {why}")
    model = v.model
    trim_roll = v._fc.trim_roll
    pos, vel, tilts, rotor_sat, servo_sat, limited = [], [], [], [], [], []
    t0, wall0 = s.time_us, time.perf_counter()
    while s.time_us - t0 < 900e6:
        s.step()
        snap = v.snapshot()
        tr = s.core.truth()
        pos.append(tr.pos_ned[:2])
        vel.append(tr.vel_ned[:2])
        fo = snap.flight
        if fo is not None:
            tilts.append(max(abs(fo.eta[0] - trim_roll), abs(fo.eta[1])))
            w = fo.rotor_speed_cmd
            rotor_sat.append(max(w) >= model.omega_max * (1 - 1e-6) or min(w) <= model.omega_min + 1e-9)
            servo_sat.append(abs(fo.tilt_cmd) >= model.tilt_max * (1 - 1e-6))
            limited.append(fo.allocation.saturated)
        if not snap.armed and snap.mode is not Mode.MISSION and s.time_us - t0 > 10e6:
            break
    wall = time.perf_counter() - wall0
    ne, vne = np.array(pos), np.array(vel)
    corners = [(n * side, e * side) for n, e in CORNERS]
    legs = [((0.0, 0.0), corners[0])] + [(corners[i], corners[i + 1]) for i in range(3)]
    stats = leg_stats(ne, vne, legs, end_margin_m=max(5.0, 0.05 * side), corridor_m=10.0)
    rms, mx = overall(stats)
    sat = np.array(rotor_sat) | np.array(servo_sat)
    longest, run = 0, 0
    for x in sat:
        run = run + 1 if x else 0
        longest = max(longest, run)
    return {"seed": seed, "cross_track_rms_m": rms, "cross_track_max_m": mx,
            "speed_mid_leg_m_s": float(np.mean([st.speed_mean_m_s for st in stats])),
            "time_s": (s.time_us - t0) * 1e-6, "peak_tilt_deg": math.degrees(max(tilts)),
            "rotor_sat_share": float(np.mean(rotor_sat)), "servo_sat_share": float(np.mean(servo_sat)),
            "longest_sat_ms": longest * 4.0, "allocation_limited_share": float(np.mean(limited)), "real_time_factor": (s.time_us - t0) * 1e-6 / wall,
            "landed_from_home_m": float(np.hypot(*ne[-1]))}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--side", type=float, default=200.0, help="leg length [m]")
    p.add_argument("--alt", type=float, default=25.0, help="altitude above home [m]")
    p.add_argument("--speed", type=float, default=10.0, help="cruise speed, MPC_XY_CRUISE [m/s]")
    p.add_argument("--wind", type=float, default=5.0, help="steady wind from the north [m/s]")
    p.add_argument("--gust", type=float, default=1.0, help="gust standard deviation [m/s]")
    p.add_argument("--seeds", default="1,2,3", help="comma-separated seeds")
    p.add_argument("--json", action="store_true", help="also print the results as a JSON line")
    a = p.parse_args()
    seeds = [int(x) for x in a.seeds.split(",")]
    print(f"square mission: {a.side:g} m legs at {a.speed:g} m/s, {a.alt:g} m up, wind {a.wind:g} m/s from the north, "
          f"gusts {a.gust:g} m/s; judged on truth (legs without their first and last {max(5.0, 0.05 * a.side):g} m)",
          flush=True)
    rows = []
    print(f"{'seed':>4} {'xt RMS':>7} {'xt max':>7} {'speed':>6} {'time':>6} {'tilt':>5} {'rotor sat':>9} "
          f"{'servo sat':>9} {'longest':>8} {'alloc lim':>9} {'landed':>7} {'RTF':>5}")
    for seed in seeds:
        r = fly(seed, a.side, a.alt, a.speed, a.wind, a.gust)
        rows.append(r)
        print(f"{seed:>4} {r['cross_track_rms_m']:6.2f}m {r['cross_track_max_m']:6.2f}m {r['speed_mid_leg_m_s']:5.1f} "
              f"{r['time_s']:5.0f}s {r['peak_tilt_deg']:4.0f}° {100 * r['rotor_sat_share']:8.2f}% "
              f"{100 * r['servo_sat_share']:8.2f}% {r['longest_sat_ms']:6.0f}ms {100 * r['allocation_limited_share']:8.2f}% "
              f"{r['landed_from_home_m']:6.2f}m "
              f"{r['real_time_factor']:4.0f}x", flush=True)
    if a.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
