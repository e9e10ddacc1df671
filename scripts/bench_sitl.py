#!/usr/bin/env python3
"""SITL benchmark with both real processes over UDP on 127.0.0.1.

Lockstep mode (default): a 30 s simulated takeoff and hover as fast as possible; prints the real-time factor
(simulated s per wall s), per-step wall time of each process (p50/p99) and lost HIL exchanges, for both
processes on one core and on two cores, side by side (docs/performance.md §4: cross-core wake-ups
cost ~100 µs here).
``--realtime``: free-running at 250 Hz for 60 s: sensor-to-actuator latency p50/p99 and deadline misses.
``--json``: the last line is a JSON object with at least ``real_time_factor`` (the median over ``--repeats`` runs
of the launcher's default placement, both processes on one core).
``--logging``: logging on (ULog flight log, tlog, flight.csv) against off, interleaved on one core: the ratio of
the real-time factors and the log records dropped.
``--against DIR|REV``: also run another version, a checkout folder or a git revision of this repository (checked
out for the run in a temporary worktree), interleaved with this code on one core, and print both side by side:
real-time factors, flights of 60 s per core-hour, their ratio (the host's speed drifts between runs).
``--against pure``: this code as built by ``trirotor-native build`` against the same source run as pure Python
(TRIROTOR_SITL_PURE=1). A worktree of another revision has no build: it always runs pure Python.
``--inprocess``: the in-process SITL (the simulator core and the whole autopilot vehicle in one process, no
sockets; ``trirotor_sitl.inprocess``) instead of the two processes: the same takeoff and hover, one core.
Flights per core-hour count the lockstep flight alone (both processes share the core); the campaign's own
figure (``trirotor-campaign --against``) includes each flight's launch.

    python scripts/bench_sitl.py [--json] [--realtime] [--inprocess] [--duration S] [--against DIR|REV|pure]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from trirotor_native.build import MODULES, status
from trirotor_sitl.campaign.compare import MISSION_S, flights_per_core_hour
from trirotor_sitl.checkout import CheckoutError, env_for, other_code
from trirotor_sitl.launcher import free_udp_port

INPROCESS = r"""
import json, os, sys, time
os.sched_setaffinity(0, {0})
from autopilot.commander.script import FlightScript
from simulator.environment import Environment, Wind
from trirotor_sitl.inprocess import InProcessSitl
from trirotor_native.guard import states
s = InProcessSitl(seed=1, env=Environment(wind=Wind(steady_ned=(0.5, 0.3, 0.0), gust_sigma=(0.2, 0.2, 0.2))),
                  script=FlightScript(takeoff_alt_m=1.0))
t0 = time.perf_counter()
s.run(float(sys.argv[1]))
wall = time.perf_counter() - t0
sim_s = float(sys.argv[1])
print(json.dumps({"real_time_factor": sim_s / wall, "step_us": wall / (sim_s / 0.004) * 1e6,
                  "states": states()}))
"""


def child_env(tree: Path | None, pure: bool) -> dict[str, str] | None:
    """The environment of a run of the code in ``tree`` (None: this code); ``pure``: without its build."""
    env = env_for(tree)
    if pure:
        env = dict(env or os.environ, TRIROTOR_SITL_PURE="1")
    return env


def run_inprocess(duration: float, tree: Path | None = None, pure: bool = False) -> dict:
    """One in-process takeoff and hover of ``duration`` simulated seconds in a child process on core 0 (the
    same wind and gusts as the two-process run): its real-time factor and mean wall time per 4 ms step."""
    r = subprocess.run([sys.executable, "-c", INPROCESS, str(duration)], capture_output=True, text=True,
                       check=True, timeout=600, env=child_env(tree, pure), cwd=tree)
    return json.loads(r.stdout.strip().splitlines()[-1])


def code_line() -> str:
    """Which build this checkout runs: compiled modules (trirotor-native build) or pure Python."""
    return "this code: " + "; ".join(status(pkg) for pkg in MODULES)


def run_pair(duration: float, realtime: bool, cpus: tuple[int, int] | None, tree: Path | None = None,
             logging_on: bool = False, pure: bool = False) -> dict:
    """One two-process run; ``tree``: run the code checked out there instead of this one; ``logging_on``: the
    autopilot writes its ULog flight log, tlog and flight.csv (in a temporary folder) as a user's run does;
    ``pure``: without the compiled build (TRIROTOR_SITL_PURE=1)."""
    port = free_udp_port()
    env = child_env(tree, pure)
    with tempfile.TemporaryDirectory() as d:
        ap_stats, sim_stats = Path(d) / "ap.json", Path(d) / "sim.json"
        ap = [sys.executable, "-m", "autopilot", "--sim", f"udpin:127.0.0.1:{port}", "--auto-takeoff", "1.0",
              "--stats-file", str(ap_stats)]
        sim = [sys.executable, "-m", "simulator", "--connect", f"udpout:127.0.0.1:{port}", "--duration",
               str(duration), "--stats-file", str(sim_stats), "--wind", "0.5,0.3,0", "--gust", "0.2"]
        if logging_on:
            ap += ["--data-dir", d, "--log-dir", d]
        if realtime:
            sim += ["--no-lockstep", "--speed-factor", "1"]
        else:
            sim += ["--speed-factor", "0"]
        if cpus is not None:
            ap += ["--cpu", str(cpus[0])]
            sim += ["--cpu", str(cpus[1])]
        pa = subprocess.Popen(ap, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=tree)
        time.sleep(0.5)
        t0 = time.monotonic()
        subprocess.run(sim, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True,
                       timeout=600, env=env, cwd=tree)
        wall = time.monotonic() - t0
        pa.terminate()
        pa.wait(timeout=10)
        s = json.loads(sim_stats.read_text())
        a = json.loads(ap_stats.read_text())
    return {"wall_s": wall, "sim": s, "ap": a}


def fmt(v, unit="", nd=1) -> str:
    return "-" if v is None else f"{v:.{nd}f}{unit}"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--realtime", action="store_true")
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--repeats", type=int, default=3, help="lockstep runs per placement")
    p.add_argument("--against", default=None, metavar="DIR|REV|pure",
                   help="another version to compare with, a checkout folder or a git revision (one core); "
                        "'pure': this code without its compiled build")
    p.add_argument("--inprocess", action="store_true",
                   help="the in-process SITL (no sockets) instead of the two processes, one core")
    p.add_argument("--logging", action="store_true",
                   help="logging on (ULog, tlog, flight.csv) against off, interleaved, one core")
    args = p.parse_args()
    print(code_line())
    if args.against == "pure":
        return compare(args, None, pure=True)
    if args.inprocess and args.against is None:
        return bench_inprocess(args)
    if args.against is not None:
        try:
            with other_code(args.against) as tree:
                return compare(args, tree)
        except CheckoutError as e:
            print(f"bench_sitl: --against: {e}", file=sys.stderr)
            return 2
    if args.logging:
        return compare_logging(args)
    if args.realtime:
        dur = args.duration or 60.0
        r = run_pair(dur, True, (0, 0))  # the launcher's default placement
        s = r["sim"]
        print(f"real-time mode, 250 Hz, {dur:.0f} s: latency p50 {fmt(s['latency_p50_us'], ' µs')}, "
              f"p99 {fmt(s['latency_p99_us'], ' µs')}, max {fmt(s['latency_max_us'], ' µs')}, "
              f"deadline misses {s['deadline_misses']} of {s['steps']} steps (answers that came later: "
              f"{s.get('late_answers', 0)}, the latest {fmt(s.get('late_answers_max_us'), ' µs')}; "
              f"a miss is an answer after the step's end, or after "
              f"half a period when the sample left late: {s.get('late_steps', 0)} samples left over a quarter period "
              f"late; {s.get('late_wakeups', 0)} answers found only after the wait ended, their kernel receive times decide; "
              f"kernel timestamps {'on' if s.get('rx_kernel_timestamps') else 'OFF: read times used'}); "
              f"autopilot loop p50/p99 "
              f"{fmt(r['ap']['loop_p50_us'])}/{fmt(r['ap']['loop_p99_us'])} µs")
        out = {"mode": "realtime", "latency_p50_us": s["latency_p50_us"], "latency_p99_us": s["latency_p99_us"],
               "deadline_misses": s["deadline_misses"], "late_wakeups": s.get("late_wakeups", 0),
               "late_steps": s.get("late_steps", 0), "steps": s["steps"]}
    else:
        dur = args.duration or 30.0
        placements = {"one core": (0, 0), "two cores": (0, 1), "unpinned": None}
        runs: dict[str, list[dict]] = {k: [] for k in placements}
        for _ in range(args.repeats):  # interleaved, so a slow spell of the host hits every placement alike
            for name, cpus in placements.items():
                runs[name].append(run_pair(dur, False, cpus))
        print(f"lockstep, {dur:.0f} s simulated, as fast as possible, {args.repeats} runs per placement "
              f"(the host's speed drifts between runs: median and range)")
        print(f"{'placement':<12}{'RTF median':>11}{'range':>15}{'sim step p50/p99 [µs]':>24}"
              f"{'autopilot loop p50/p99 [µs]':>30}{'lost':>6}{'resends':>9}")
        out_runs = {}
        for name, rs in runs.items():
            rtf = sorted(r["sim"].get("real_time_factor") or 0.0 for r in rs)
            med = statistics.median(rtf)
            mid = min(rs, key=lambda r: abs((r["sim"].get("real_time_factor") or 0.0) - med))  # the median run
            s, a = mid["sim"], mid["ap"]
            lost, resends = sum(r["sim"]["lost"] for r in rs), sum(r["sim"]["resends"] for r in rs)
            print(f"{name:<12}{fmt(med, 'x'):>11}{fmt(rtf[0], 'x') + ' - ' + fmt(rtf[-1], 'x'):>15}"
                  f"{fmt(s['step_wall_p50_us']) + ' / ' + fmt(s['step_wall_p99_us']):>24}"
                  f"{fmt(a['loop_p50_us']) + ' / ' + fmt(a['loop_p99_us']):>30}{lost:>6}{resends:>9}")
            out_runs[name] = {"median": med, "min": rtf[0], "max": rtf[-1], "lost": lost, "resends": resends}
        d = out_runs["one core"]  # the launcher's default placement
        print(f"one core: {flights_per_core_hour(d['median']):.0f} flights of {MISSION_S:.0f} s per core-hour")
        out = {"mode": "lockstep", "real_time_factor": d["median"], "real_time_factor_min": d["min"],
               "flights_per_core_hour": flights_per_core_hour(d["median"]), "lost": d["lost"],
               "best_placement": max(out_runs, key=lambda k: out_runs[k]["median"]), "by_placement": out_runs}
    if args.json:
        print(json.dumps(out))
    return 0


def bench_inprocess(args: argparse.Namespace) -> int:
    """The in-process SITL alone: the median real-time factor of ``--repeats`` runs, flights per core-hour."""
    dur = args.duration or 30.0
    rs = [run_inprocess(dur) for _ in range(args.repeats)]
    rtf = sorted(r["real_time_factor"] for r in rs)
    med = statistics.median(rtf)
    step_us = statistics.median(r["step_us"] for r in rs)
    print(f"in process, {dur:.0f} s simulated takeoff and hover, one core, {args.repeats} runs: RTF median "
          f"{med:.1f}x (range {rtf[0]:.1f} - {rtf[-1]:.1f}), {step_us:.1f} µs per 4 ms step = "
          f"{flights_per_core_hour(med):.0f} flights of {MISSION_S:.0f} s per core-hour")
    if args.json:
        print(json.dumps({"mode": "inprocess", "real_time_factor": med, "real_time_factor_min": rtf[0],
                          "flights_per_core_hour": flights_per_core_hour(med), "runs": rtf}))
    return 0


def compare(args: argparse.Namespace, other: Path | None, pure: bool = False) -> int:
    """This code against ``other`` (or, with ``pure``, against itself without its compiled build),
    interleaved, on one core: real-time factor and flights per core-hour side by side (in process with
    ``--inprocess``)."""
    dur = args.duration or 30.0
    label = "pure Python (TRIROTOR_SITL_PURE=1)" if pure else str(args.against)
    trees = {"this code": (None, False), label: (other, pure)}
    rtf: dict[str, list[float]] = {k: [] for k in trees}
    loop: dict[str, list[float]] = {k: [] for k in trees}
    for i in range(args.repeats):  # ABBA order: neither version always runs first
        for name, (tree, no_build) in (list(trees.items()) if i % 2 == 0 else list(trees.items())[::-1]):
            if args.inprocess:
                r = run_inprocess(dur, tree, no_build)
                rtf[name].append(r["real_time_factor"])
                loop[name].append(r["step_us"])
            else:
                r = run_pair(dur, False, (0, 0), tree, pure=no_build)
                rtf[name].append(r["sim"].get("real_time_factor") or 0.0)
                loop[name].append(r["ap"]["loop_p50_us"] or 0.0)
    where = "in process" if args.inprocess else "lockstep"
    what = "mean step" if args.inprocess else "autopilot loop p50"
    print(f"{where}, {dur:.0f} s simulated, one core, {args.repeats} interleaved runs each")
    for name in trees:
        med = statistics.median(rtf[name])
        print(f"{name:<40} RTF median {med:6.1f}x (runs {', '.join(f'{v:.1f}' for v in rtf[name])})"
              f"  {flights_per_core_hour(med):5.0f} flights of {MISSION_S:.0f} s per core-hour"
              f"  {what} {statistics.median(loop[name]):6.1f} µs")
    a, b = (statistics.median(v) for v in rtf.values())
    print(f"ratio this / other: {a / b:.2f}")
    if args.json:
        print(json.dumps({"mode": "compare", "where": where, "other": label, "real_time_factor": a,
                          "other_real_time_factor": b, "flights_per_core_hour": flights_per_core_hour(a),
                          "other_flights_per_core_hour": flights_per_core_hour(b), "ratio": a / b,
                          "runs": rtf["this code"], "other_runs": rtf[label]}))
    return 0


def compare_logging(args: argparse.Namespace) -> int:
    """Logging on against off, interleaved, both processes on one core: the real-time factor, the autopilot's
    loop time and the log records dropped (a full writer queue)."""
    dur = args.duration or 30.0
    rtf: dict[bool, list[float]] = {False: [], True: []}
    loop: dict[bool, list[float]] = {False: [], True: []}
    dropped, records, tlog_dropped = 0, 0, 0
    for _ in range(args.repeats):
        for on in (False, True):
            r = run_pair(dur, False, (0, 0), logging_on=on)
            rtf[on].append(r["sim"].get("real_time_factor") or 0.0)
            loop[on].append(r["ap"]["loop_p50_us"] or 0.0)
            if on:
                dropped += r["ap"].get("ulog_dropped") or 0
                records += r["ap"].get("ulog_records") or 0
                tlog_dropped += r["ap"].get("tlog_dropped") or 0
    print(f"lockstep, {dur:.0f} s simulated, one core, {args.repeats} interleaved runs each")
    for on in (False, True):
        print(f"logging {'on ' if on else 'off'}  RTF median {statistics.median(rtf[on]):6.1f}x "
              f"(runs {', '.join(f'{v:.1f}' for v in rtf[on])})  autopilot loop p50 "
              f"{statistics.median(loop[on]):6.1f} µs")
    ratio = statistics.median(rtf[True]) / statistics.median(rtf[False])
    print(f"ratio on / off: {ratio:.3f}; ULog records written {records}, dropped {dropped}; tlog frames dropped "
          f"{tlog_dropped}")
    if args.json:
        print(json.dumps({"mode": "logging", "rtf_off": statistics.median(rtf[False]),
                          "rtf_on": statistics.median(rtf[True]), "ratio": ratio, "ulog_records": records,
                          "ulog_dropped": dropped, "tlog_dropped": tlog_dropped}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
