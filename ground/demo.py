#!/usr/bin/env python3
"""The SITL demo: start both processes, fly a MAVSDK takeoff to 1 m, hover, land; print a summary (telemetry and
truth, in vehicle time) and write a plot and a flight report under the output folder.

Each step shows what it waits for while it runs; a failure ends in one line and a non-zero exit code.

    python -m ground.demo [--out out/demo] [--hover 10] [--speed-factor 1] [--identity PX4|GENERIC] [--seed 1]
"""
from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ground.console import Console, GroundError, run_main
from ground.takeoff_hover_land import FlightSummary, fly, plot
from trirotor_sitl.launcher import wait_for_ports
from trirotor_sitl.logs import read_csv
from trirotor_sitl.options import Parser, number

START_TIMEOUT_S = 60.0  # [s, wall] for the launcher to bring both processes up


def truth_hover_error(log_dir: Path, s: FlightSummary, alt: float) -> dict:
    """True altitude error over the hover window. The window is in vehicle time since the takeoff command,
    and the truth log's time is the same clock (HIL_SENSOR time in lockstep), at any speed factor; {} when the
    script ran on the wall clock."""
    if s.takeoff_time_us < 0:
        return {}
    truth, _ = read_csv(log_dir / "truth.csv")
    t0 = s.takeoff_time_us
    w = (truth["time_us"] >= t0 + s.hover_window[0] * 1e6) & (truth["time_us"] <= t0 + s.hover_window[1] * 1e6)
    if not w.any():
        return {}
    h = -truth["pos_d"][w]
    xy = np.stack([truth["pos_n"][w], truth["pos_e"][w]], axis=1)
    return {"truth_mean_err_m": float(h.mean() - alt), "truth_max_err_m": float(np.abs(h - alt).max()),
            "truth_xy_radius_m": float(np.linalg.norm(xy - xy.mean(axis=0), axis=1).max()), "n": int(w.sum())}


def _flight_report(log_dir: Path, out: Path) -> Path | None:
    """trirotor-report on this run's flight log (the newest ULog under <data>/log/<date>/), or None if none."""
    from trirotor_sitl import report
    flights = sorted(log_dir.glob("*/*.ulg"), key=lambda p: p.stat().st_mtime)
    if not flights:
        return None
    page = out / flights[-1].stem
    return page / "report.html" if report.main([str(flights[-1]), "--out", str(page)]) == 0 else None


def _wait_until_up(sitl: subprocess.Popen, ports_file: Path, timeout_s: float) -> str | None:
    """The MAVSDK URL of the SITL once its launcher has written ``ports_file`` (its vehicles are up), or None if
    the launcher exited first or timeout_s [s] of wall time passed."""
    vehicles = wait_for_ports(sitl, ports_file, timeout_s)
    return vehicles[0]["api_url"] if vehicles else None


def build_parser() -> Parser:
    p = Parser(prog="python -m ground.demo", description=" ".join(__doc__.split("\n\n")[0].split()))
    p.add_argument("--out", default="out/demo", metavar="DIR",
                   help="Folder for the plot, the summary, the flight report and the logs (default: out/demo).")
    p.add_argument("--hover", type=number(0.0), default=10.0, metavar="S",
                   help="Hover time in s of vehicle time (default: 10).")
    p.add_argument("--speed-factor", type=number(0.0), default=1.0, metavar="X",
                   help="Simulated seconds per wall second; 0 runs as fast as it can (default: 1, real time).")
    p.add_argument("--identity", choices=["GENERIC", "PX4"], default="PX4",
                   help="What the vehicle's HEARTBEAT says it is, MAV_IDENTITY (default: PX4).")
    p.add_argument("--seed", type=int, default=1, help="Noise seed of the simulator (default: 1).")
    p.add_argument("--auto-ports", action="store_true", help="Free ports chosen at start, to run beside another "
                   "SITL (default: PX4's, MAVSDK on 14540 and a ground station on 14550).")
    p.add_argument("--verbose", action="store_true", help="A traceback on a failure (default: one line).")
    return p


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    return run_main("demo", lambda console: _demo(a, console), a.verbose)


async def _demo(a, console: Console) -> int:
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log_dir = out / "log"
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher",
           "--log-dir", str(log_dir), "--speed-factor", str(a.speed_factor),
           "--seed", str(a.seed), "--param", f"MAV_IDENTITY={1 if a.identity == 'PX4' else 0}", "--quiet",
           "--params-file", str(out / "params.json"), "--ports-file", str(out / "ports.json"),
           *(["--auto-ports"] if a.auto_ports else [])]
    (out / "ports.json").unlink(missing_ok=True)
    console.note(f"demo: trirotor-sitl {' '.join(cmd[3:])}")
    sitl = subprocess.Popen(cmd)  # noqa: ASYNC220 - started once, waited for in a thread
    try:
        with console.step(f"starting the SITL, autopilot and simulator (up to {START_TIMEOUT_S:g} s)"):
            api_url = await asyncio.to_thread(_wait_until_up, sitl, out / "ports.json", START_TIMEOUT_S)
            if api_url is None:  # the launcher said why (a port in use: another SITL); never fly someone else's
                raise GroundError("the SITL did not start (its reason is above); nothing was flown")
        s = await fly(api_url, alt=1.0, hover_s=a.hover, timeout_s=60.0, console=console)
    finally:
        with console.step("stopping the SITL"):
            sitl.send_signal(signal.SIGTERM)
            await asyncio.to_thread(sitl.wait, 20)
    with console.step(f"writing the plot and the flight report under {out}"):
        plot(s, 1.0, str(out / "takeoff_hover_land.png"))
        t = truth_hover_error(log_dir, s, 1.0)
        (out / "summary.json").write_text(json.dumps({**asdict(s), **t}, indent=1))
        report_page = await asyncio.to_thread(_flight_report, log_dir, out / "report")
    console.close()
    _print_summary(a, s, t, out, log_dir, report_page)
    return 0 if all(v == "SUCCESS" for v in s.actions.values()) else 1


def _print_summary(a, s: FlightSummary, t: dict, out: Path, log_dir: Path, report_page: Path | None) -> None:
    u = "s" if s.clock == "vehicle" else "s (wall)"
    print(f"\n=== trirotor-sitl demo: MAVSDK takeoff to 1 m, hover, land ({s.clock} time) ===")
    print(f"autopilot identity      {s.autopilot_type}")
    print(f"discovered / healthy    {s.discovered_s:.2f} s (wall) / {s.healthy_s:.2f} {u} later")
    print(f"takeoff to 1 m          within 0.05 m {s.takeoff_reached_s:.2f} {u} after the command")
    print(f"hover {a.hover:g} s, telemetry   mean error {100 * s.hover_mean_err_m:+.1f} cm, "
          f"max |error| {100 * s.hover_max_err_m:.1f} cm")
    if t:
        print(f"hover {a.hover:g} s, truth       mean error {100 * t['truth_mean_err_m']:+.1f} cm, "
              f"max |error| {100 * t['truth_max_err_m']:.1f} cm, horizontal hold radius "
              f"{100 * t['truth_xy_radius_m']:.1f} cm")
    print(f"land                    landed and disarmed {s.landed_disarmed_s:.2f} {u} after the command")
    print(f"actions                 {', '.join(f'{k}: {v}' for k, v in s.actions.items())}")
    print(f"plot                    {out / 'takeoff_hover_land.png'}")
    print(f"logs                    {log_dir} (truth.csv, flight.csv, truth.ulg, mav.tlog), summary "
          f"{out / 'summary.json'}")
    if report_page is not None:
        print(f"flight report           {report_page} (trirotor-report on {report_page.parent.name}.ulg)")


if __name__ == "__main__":
    raise SystemExit(main())
