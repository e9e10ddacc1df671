#!/usr/bin/env python3
"""Benchmark of the simulator core: cost of one RK4 physics step, of one 250 Hz HIL step (RK4 at the default physics rate + sensors),
and of 30 s of simulated hover, in wall seconds per simulated second. Prints figures side by side; ``--json``
makes the last line a JSON object.

    python scripts/bench_physics.py [--json]
"""
from __future__ import annotations

import argparse
import json
import time

from simulator.core import SensorConfig, SimCore
from simulator.environment import Environment, Wind

BUDGET_US = 100.0  # goal: ≤ 100 µs of physics per 4 ms of simulated time (10 % of a 250 Hz real-time loop)


def best_of(fn, repeats: int = 5) -> float:
    return min(fn() for _ in range(repeats))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    env = Environment(wind=Wind(steady_ned=(1.0, 0.5, 0.0), gust_sigma=(0.3, 0.3, 0.1)))
    core = SimCore(env=env, seed=1)
    core.reset_hover(1.0)
    cmd = core.command

    def rk4_step() -> float:
        n = 20000
        t0 = time.perf_counter()
        for i in range(n):
            core.plant.step(cmd, 1e-3, i * 1e-3)
        return (time.perf_counter() - t0) / n * 1e6

    def hil_step(sensors: bool) -> float:
        n = 5000
        t0 = time.perf_counter()
        if sensors:
            for _ in range(n):
                core.step(cmd, 4000)
        else:
            for _ in range(n):
                core.advance(cmd, 4000)
        return (time.perf_counter() - t0) / n * 1e6

    def flight_30s() -> float:
        c = SimCore(env=env, seed=2)
        c.reset_hover(1.0)
        t0 = time.perf_counter()
        for _ in range(7500):
            c.step(c.command, 4000)
        return (time.perf_counter() - t0) / 30.0

    core.reset_hover(1.0)
    r = {
        "rk4_step_us": best_of(rk4_step),
        "hil_step_physics_us": best_of(lambda: hil_step(False)),
        "hil_step_with_sensors_us": best_of(lambda: hil_step(True)),
        "wall_s_per_sim_s_30s": best_of(flight_30s, 3),
    }
    r["budget_fraction"] = r["hil_step_with_sensors_us"] / 4000.0
    r["max_real_time_factor_physics_only"] = 4000.0 / r["hil_step_with_sensors_us"]
    noise_free = SimCore(env=env, sensors=SensorConfig.noise_free(), seed=3)
    noise_free.reset_hover(1.0)
    print(f"{'figure':<44}{'value':>12}")
    print(f"{'one RK4 physics step':<44}{r['rk4_step_us']:>10.1f} µs")
    print(f"{'one 4 ms HIL step, physics only':<44}{r['hil_step_physics_us']:>10.1f} µs   (goal ≤ {BUDGET_US:.0f} µs)")
    print(f"{'one 4 ms HIL step, physics + sensors':<44}{r['hil_step_with_sensors_us']:>10.1f} µs   "
          f"= {100 * r['budget_fraction']:.1f} % of the 250 Hz budget")
    print(f"{'30 s hover: wall s per simulated s':<44}{r['wall_s_per_sim_s_30s']:>10.4f}      "
          f"(≈ {1 / r['wall_s_per_sim_s_30s']:.0f}x real time, core alone)")
    if args.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
