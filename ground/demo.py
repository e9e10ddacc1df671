#!/usr/bin/env python3
"""The SITL demo: start both processes, fly a MAVSDK takeoff to 1 m, hover, land; print a summary (telemetry and
truth) and write a plot.

    python -m ground.demo [--out out/demo] [--hover 10] [--speed-factor 1] [--identity PX4|GENERIC]
"""
from __future__ import annotations

import argparse
import asyncio
import json
import signal
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from trirotor_sitl.launcher import wait_for_ports
from trirotor_sitl.logs import read_csv
from ground.takeoff_hover_land import fly, plot


def truth_hover_error(log_dir: Path, window_s: tuple[float, float], alt: float) -> dict:
    """True altitude error over the hover window (sim time = wall time from the takeoff at speed factor 1)."""
    truth, _ = read_csv(log_dir / "truth.csv")
    _, events = read_csv(log_dir / "flight.csv")
    t0 = next(t for t, text in events if "-> takeoff" in text)
    w = (truth["time_us"] >= t0 + window_s[0] * 1e6) & (truth["time_us"] <= t0 + window_s[1] * 1e6)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--hover", type=float, default=10.0)
    ap.add_argument("--speed-factor", type=float, default=1.0)
    ap.add_argument("--identity", choices=["GENERIC", "PX4"], default="PX4")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log_dir = out / "log"
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher",
           "--log-dir", str(log_dir), "--speed-factor", str(a.speed_factor),
           "--seed", str(a.seed), "--param", f"MAV_IDENTITY={1 if a.identity == 'PX4' else 0}", "--quiet",
           "--params-file", str(out / "params.json"), "--ports-file", str(out / "ports.json")]
    (out / "ports.json").unlink(missing_ok=True)
    print(f"starting the SITL: {' '.join(cmd[1:])}", flush=True)
    sitl = subprocess.Popen(cmd)
    try:
        api_url = _wait_until_up(sitl, out / "ports.json", timeout_s=60.0)
        if api_url is None:  # the launcher said why (a port in use: another SITL); never fly someone else's
            print("demo: the SITL did not start (see above); nothing was flown", file=sys.stderr)
            return 2
        s = asyncio.run(fly(api_url, alt=1.0, hover_s=a.hover, timeout_s=60.0))
    finally:
        sitl.send_signal(signal.SIGTERM)
        sitl.wait(timeout=20)
    plot(s, 1.0, str(out / "takeoff_hover_land.png"))
    t = truth_hover_error(log_dir, s.hover_window, 1.0) if a.speed_factor == 1.0 else {}
    (out / "summary.json").write_text(json.dumps({**asdict(s), **t}, indent=1))
    report_page = _flight_report(log_dir, out / "report")
    print("\n=== trirotor-sitl demo: MAVSDK takeoff to 1 m, hover, land ===")
    print(f"autopilot identity      {s.autopilot_type}")
    print(f"discovered / healthy    {s.discovered_s:.2f} s / {s.healthy_s:.2f} s later")
    print(f"takeoff to 1 m          within 0.05 m {s.takeoff_reached_s:.2f} s after the command")
    print(f"hover {a.hover:.0f} s, telemetry   mean error {100 * s.hover_mean_err_m:+.1f} cm, "
          f"max |error| {100 * s.hover_max_err_m:.1f} cm")
    if t:
        print(f"hover {a.hover:.0f} s, truth       mean error {100 * t['truth_mean_err_m']:+.1f} cm, "
              f"max |error| {100 * t['truth_max_err_m']:.1f} cm, horizontal hold radius "
              f"{100 * t['truth_xy_radius_m']:.1f} cm")
    print(f"land                    landed and disarmed {s.landed_disarmed_s:.2f} s after the command")
    print(f"actions                 {', '.join(f'{k}: {v}' for k, v in s.actions.items())}")
    print(f"plot                    {out / 'takeoff_hover_land.png'}")
    print(f"logs                    {log_dir} (truth.csv, flight.csv, truth.ulg, mav.tlog), summary "
          f"{out / 'summary.json'}")
    if report_page is not None:
        print(f"flight report           {report_page} (trirotor-report on {report_page.parent.name}.ulg)")
    return 0 if all(v == "SUCCESS" for v in s.actions.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
