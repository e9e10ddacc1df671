#!/usr/bin/env python3
"""Benchmark of ULog logging: µs to pack one record (ulogio.format.Topic.data_message) for a few layouts, to
build the autopilot's fast and slow record sets from a real snapshot (autopilot.logger.ulog_topics.records), and the
process CPU per 250 Hz control step of FlightRecorder.on_snapshot / on_step (writer thread included: it shares
the GIL), against the same flight without a recorder. Best of several repeats; machines are noisy.

    python scripts/bench_ulog.py [--json]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time

from autopilot.logger import ulog_topics as ut
from autopilot.logger.ulog_recorder import FlightRecorder, params_for_log
from trirotor_sitl.inprocess import InProcessSitl
from ulogio.format import Topic


def per_call_us(fn, n: int, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def flying() -> InProcessSitl:
    s = InProcessSitl(seed=3)
    s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    s.vehicle.requests.arm(False)
    s.vehicle.requests.takeoff(5.0)
    s.run(8.0)
    return s


def loop_us(kind: str, steps: int = 2500) -> float:
    """Process CPU µs per control step (main and writer threads) while hovering."""
    s = flying()
    v = s.vehicle
    rec = None
    if kind != "none":
        st = v.params
        rec = FlightRecorder(tempfile.mkdtemp(prefix="bench_ulog_"),
                             params_for_log(st))
    t0 = time.process_time()
    for _ in range(steps):
        r = s.step()
        if kind == "on_snapshot":
            rec.on_snapshot(v.snapshot())
        elif kind == "on_step":
            rec.on_step(v.snapshot, changed=r is not None and r.heartbeat_due)
    if rec is not None:
        rec.close()
    return (time.process_time() - t0) / steps * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out: dict[str, float] = {}

    scalars = Topic("scalars", ["uint64_t timestamp"] + [f"float f{i}" for i in range(20)])
    sv = tuple(float(i) for i in range(20))
    out["pack_20_floats_us"] = per_call_us(lambda: scalars.data_message(0, 1, sv), 50_000)
    att = ut.VEHICLE_ATTITUDE
    av = (1, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), 0)
    flat = (1, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
    out["pack_vehicle_attitude_fields_us"] = per_call_us(lambda: att.data_message(0, 1, av), 50_000)
    out["pack_vehicle_attitude_flat_us"] = per_call_us(lambda: att.data_message(0, 1, flat), 50_000)
    out["pack_attitude_from_dict_us"] = per_call_us(lambda: att.data_message(0, 1, {"q": av[1]}), 50_000)

    snap = flying().vehicle.snapshot()
    fast = ut.records(snap, slow=False)
    slow = ut.records(snap, fast=False)
    out["records_fast_build_us"] = per_call_us(lambda: ut.records(snap, slow=False), 20_000)
    out["records_slow_build_us"] = per_call_us(lambda: ut.records(snap, fast=False), 20_000)
    out["pack_fast_set_us"] = per_call_us(lambda: [t.data_message(0, ts, v) for t, ts, v in fast], 20_000)
    out["pack_per_record_us"] = out["pack_fast_set_us"] / len(fast)  # the recorder's records, flat form
    out["fast_records"], out["slow_records"] = len(fast), len(slow)

    for kind in ("none", "on_snapshot", "on_step"):
        out[f"step_cpu_{kind}_us"] = min(loop_us(kind) for _ in range(5))
    out["recorder_on_snapshot_us_per_step"] = out["step_cpu_on_snapshot_us"] - out["step_cpu_none_us"]
    out["recorder_on_step_us_per_step"] = out["step_cpu_on_step_us"] - out["step_cpu_none_us"]

    for k, v in out.items():
        print(f"{k:36s} {v:8.2f}")
    if args.json:
        print(json.dumps({k: round(v, 3) for k, v in out.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
