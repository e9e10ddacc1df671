"""``trirotor-sitl``: start the simulator and the autopilot as two processes with sensible defaults.

Real time, lockstep, default airframe, light wind, sensor noise on. Ctrl-C / SIGTERM stops both cleanly; if
either child dies the other is stopped and the exit code says which (10 + the simulator's code, 20 + the
autopilot's). Spawns ``python -m simulator`` and ``python -m autopilot``; it imports neither. Run it as
``trirotor-sitl`` (the console script) or ``python -m trirotor_sitl.launcher``.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trirotor-sitl", description=__doc__.splitlines()[0])
    p.add_argument("--speed-factor", type=float, default=1.0, help="sim seconds per wall second; 0 = max")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--disturbance", default="off", choices=["off", "torque", "accel"])
    p.add_argument("--airframe", default="table1")
    p.add_argument("--log-dir", default="logs/latest")
    p.add_argument("--port", type=int, default=14560, help="UDP port of the HIL link on 127.0.0.1")
    p.add_argument("--wind", default="0.5,0.3,0", help="steady wind N,E,D [m/s] (light by default)")
    p.add_argument("--gust", type=float, default=0.2, help="gust standard deviation [m/s]")
    p.add_argument("--duration", type=float, default=0.0, help="simulated seconds; 0 = until stopped")
    p.add_argument("--auto-takeoff", type=float, default=0.0, help="autopilot arms and takes off to this [m]")
    p.add_argument("--auto-land-after", type=float, default=0.0)
    p.add_argument("--no-noise", action="store_true")
    p.add_argument("--battery-soc", type=float, default=1.0, help="initial battery state of charge (0..1)")
    p.add_argument("--fault", action="append", default=[], metavar="UNIT:TYPE[:N]@T", help="simulator fault (repeatable)")
    p.add_argument("--hil-loss", type=float, default=0.0, help="share of HIL datagrams the simulator drops")
    p.add_argument("--no-lockstep", action="store_true")
    p.add_argument("--cpu-placement", choices=["same", "split", "none"], default="same",
                   help="pin both processes to one core (default: a lockstep hand-off across cores costs ~100 µs "
                        "here, docs/architecture.md §7), to two cores, or not at all")
    p.add_argument("--gcs-port", type=int, default=14550, help="UDP port ground stations listen on (127.0.0.1)")
    p.add_argument("--api-port", type=int, default=14540, help="UDP port MAVSDK / API clients listen on (127.0.0.1)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="autopilot parameter at start")
    p.add_argument("--params-file", default="", help="autopilot parameter file (default: next to the log dir)")
    p.add_argument("--quiet", action="store_true")
    return p


def child_commands(a: argparse.Namespace) -> tuple[list[str], list[str]]:
    log_dir = str(Path(a.log_dir))
    ap = [sys.executable, "-m", "autopilot", "--sim", f"udpin:127.0.0.1:{a.port}", "--airframe", a.airframe,
          "--log-dir", log_dir, "--stats-file", str(Path(log_dir) / "autopilot_stats.json")]
    ap += ["--gcs", f"udpout:127.0.0.1:{a.gcs_port}", "--onboard", f"udpout:127.0.0.1:{a.api_port}",
           "--params-file", a.params_file or str(Path(log_dir).parent / "params.json")]
    for item in a.param:
        ap += ["--param", item]
    if a.auto_takeoff > 0:
        ap += ["--auto-takeoff", str(a.auto_takeoff)]
    if a.auto_land_after > 0:
        ap += ["--auto-land-after", str(a.auto_land_after)]
    sim = [sys.executable, "-m", "simulator", "--connect", f"udpout:127.0.0.1:{a.port}", "--airframe", a.airframe,
           "--seed", str(a.seed), "--speed-factor", str(a.speed_factor), "--disturbance", a.disturbance,
           "--wind", a.wind, "--gust", str(a.gust), "--log-dir", log_dir,
           "--stats-file", str(Path(log_dir) / "sim_stats.json"), "--duration", str(a.duration)]
    cpus = sorted(os.sched_getaffinity(0))
    if a.cpu_placement != "none":
        c_ap = cpus[0]
        c_sim = cpus[0] if a.cpu_placement == "same" or len(cpus) < 2 else cpus[1]
        ap += ["--cpu", str(c_ap)]
        sim += ["--cpu", str(c_sim)]
    if a.no_noise:
        sim.append("--no-noise")
    sim += ["--battery-soc", str(a.battery_soc), "--hil-loss", str(a.hil_loss)]
    for f in a.fault:
        sim += ["--fault", f]
    if a.no_lockstep:
        sim.append("--no-lockstep")
    return sim, ap


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    Path(a.log_dir).mkdir(parents=True, exist_ok=True)
    sim_cmd, ap_cmd = child_commands(a)
    out = subprocess.DEVNULL if a.quiet else None
    ap = subprocess.Popen(ap_cmd, stdout=out, stderr=out)
    time.sleep(0.3)  # the autopilot binds its port first (PX4's test runner starts the simulator first; either works)
    sim = subprocess.Popen(sim_cmd, stdout=out, stderr=out)
    print(f"trirotor-sitl: HIL link udp 127.0.0.1:{a.port}; logs in {a.log_dir}; "
          f"autopilot pid {ap.pid}, simulator pid {sim.pid}", flush=True)
    stopping = False

    def _stop(signum, frame) -> None:  # noqa: ARG001
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    code = 0
    while True:
        if stopping:
            break
        rs, ra = sim.poll(), ap.poll()
        if rs is not None or ra is not None:
            if rs is not None and not (rs == 0 and a.duration > 0):
                code = 10 + (rs if rs > 0 else 9)
                print(f"trirotor-sitl: simulator exited with {rs}; stopping the autopilot", file=sys.stderr)
            elif ra is not None:
                code = 20 + (ra if ra > 0 else 9)
                print(f"trirotor-sitl: autopilot exited with {ra}; stopping the simulator", file=sys.stderr)
            break
        time.sleep(0.1)
    for p in (sim, ap):
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in (sim, ap):
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
