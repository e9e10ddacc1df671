"""One campaign run: the scripted flight (auto-takeoff, hover, land) flown either by the two real processes in
lockstep through ``trirotor-sitl`` or by the in-process closed loop (simulator core + the whole autopilot stack,
no sockets), and its metrics against truth (``trirotor_sitl/campaign/metrics.py``).

Runs in a Dask worker: it takes and returns plain data, writes only under its own run folder, and never raises
for a failed flight (the result says what went wrong); only a broken installation raises.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from trirotor_sitl.campaign import metrics
from trirotor_sitl.campaign.spec import Run
from trirotor_sitl.launcher import die_with_parent

HEALTHY_S = 4.0  # [s] simulated, from start until the pre-arm checks pass (GPS, estimator)
TAKEOFF_S = 2.0  # [s] from the takeoff command to "takeoff complete", besides the climb
CLIMB_S_PER_M = 1.0  # [s/m] climb allowance
LAND_S = 4.0  # [s] touchdown detection and the disarm
DESCENT_S_PER_M = 1.5  # [s/m] descent allowance
END_AFTER_LANDED_S = 1.0  # [s] a flight ends this long after the disarm on the ground: its duration is a bound


def duration_s(run: Run) -> tuple[float, float]:
    """(simulated seconds to fly, land-after [s] from the takeoff command; 0 for a mission, which lands itself)."""
    if "mission" in run.flight:
        return run.flight["duration_s"], 0.0
    alt, hover = run.flight["takeoff_alt_m"], run.flight["hover_s"]
    land_after = TAKEOFF_S + CLIMB_S_PER_M * alt + hover
    return HEALTHY_S + land_after + LAND_S + DESCENT_S_PER_M * alt, land_after


def _controller_index(name: str) -> int:
    from autopilot.control.registry import entry
    return entry(name).index


def run_sitl(run: Run, folder: Path) -> dict:
    """The flight with both processes (lockstep, as fast as possible); metrics from truth.csv, flight.csv and the
    ULog's allocation topic."""
    f = run.factors
    dur, land_after = duration_s(run)
    log_dir = folder / "log"
    script = ["--mission", run.flight["mission"], "--auto-mission"] if "mission" in run.flight else \
        ["--auto-takeoff", str(run.flight["takeoff_alt_m"]), "--auto-land-after", f"{land_after:.3f}"]
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher", "--auto-ports", "--log-dir", str(log_dir),
           "--speed-factor", "0", "--duration", f"{dur:.3f}", "--seed", str(run.seed), "--quiet", *script,
           "--airframe", f["airframe"], "--wind", f"{f['wind_n_m_s']},{f['wind_e_m_s']},0",
           "--gust", str(f["gust_m_s"]), "--disturbance", f["disturbance"], "--noise-scale", str(f["noise_scale"]),
           "--mass-scale", str(f["mass_scale"]), "--inertia-scale", str(f["inertia_scale"]),
           "--param", f"ATT_CTRL={_controller_index(f['controller'])}",
           "--end-after-landed", str(END_AFTER_LANDED_S)]
    if f["fault"]:
        cmd += ["--fault", f["fault"]]
    t0 = time.monotonic()
    # the launcher dies with this worker (a killed Dask worker leaves no flight behind)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=max(120.0, dur * 2.0), preexec_fn=die_with_parent)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        return {"status": "error", "error": f"launcher exit {p.returncode}: {p.stderr.strip()[-300:]}",
                "wall_s": wall}
    from trirotor_sitl.logs import read_csv
    truth, _ = read_csv(log_dir / "truth.csv")
    est, events = read_csv(log_dir / "flight.csv")
    trace = metrics.Trace(truth["time_us"], np.stack([truth[k] for k in ("pos_n", "pos_e", "pos_d")], 1),
                          np.stack([truth[k] for k in ("q_w", "q_x", "q_y", "q_z")], 1), truth["crashed"] > 0,
                          truth["armed"] > 0, events, _saturation_share(log_dir.parent), est["time_us"],
                          est["mode"])
    try:  # the simulated time flown (less than dur when the flight ended after landing)
        flown = float(json.loads((log_dir / "sim_stats.json").read_text())["sim_s"])
    except (OSError, ValueError, KeyError):
        flown = dur
    return {**_evaluate(run, trace), "wall_s": wall, "sim_s": flown}


def _evaluate(run: Run, trace: metrics.Trace) -> dict:
    """The hover metrics, or for a mission flight the track metrics against the plan's legs."""
    if "mission" not in run.flight:
        return metrics.evaluate(trace, run.flight["takeoff_alt_m"])
    from autopilot.core.geo import FlatEarth
    from autopilot.navigation.qgc_plan import parse_plan, plan_waypoints
    from simulator.environment import Environment
    env = Environment()  # the simulator's home: truth is north/east of it
    fe = FlatEarth(env.home_lat_deg, env.home_lon_deg)
    wps = [(*fe.to_ne(lat, lon), radius or metrics.NAV_ACC_RAD_M) for lat, lon, _, radius in
           plan_waypoints(parse_plan(Path(run.flight["mission"]).read_text())[0])]
    return metrics.evaluate_mission(trace, wps)


def _saturation_share(data_dir: Path) -> float:
    try:
        from pyulog import ULog
        logs = sorted(data_dir.glob("log/*/*.ulg"))
        if not logs:
            return float("nan")
        u = ULog(str(logs[-1]), ["allocation"])
        d = u.data_list[0].data["saturated"]
        return float(np.mean(d)) if len(d) else float("nan")
    except Exception:  # noqa: BLE001 - a metric, never a failed run
        return float("nan")


def run_inprocess(run: Run, folder: Path) -> dict:  # noqa: ARG001 - same signature as run_sitl
    """The flight in one process (no sockets, no clocks): the simulator core and the autopilot's Vehicle
    exchanging the same MAVLink bytes; truth sampled at 50 Hz."""
    from autopilot.commander.script import FlightScript
    from simulator.core import LandedWatch, SensorConfig
    from simulator.environment import Disturbance, DisturbanceMode, Environment, Wind
    from trirotor_sitl.inprocess import InProcessSitl
    f = run.factors
    dur, land_after = duration_s(run)
    env = Environment(wind=Wind(steady_ned=(f["wind_n_m_s"], f["wind_e_m_s"], 0.0),
                                gust_sigma=(f["gust_m_s"], f["gust_m_s"], f["gust_m_s"] / 2)),
                      disturbance=Disturbance(mode=DisturbanceMode(f["disturbance"])))
    t0 = time.monotonic()
    mission = "mission" in run.flight
    sitl = InProcessSitl(seed=run.seed, airframe=f["airframe"], env=env,
                         sensors=SensorConfig().scaled(f["noise_scale"]),
                         params={"ATT_CTRL": _controller_index(f["controller"])},
                         script=FlightScript(mission=True) if mission else
                         FlightScript(run.flight["takeoff_alt_m"], land_after),
                         mass_scale=f["mass_scale"], inertia_scale=f["inertia_scale"])
    if mission:  # as the autopilot's --mission does: each plan type committed as an upload
        from autopilot.navigation.plan import make_plan
        from autopilot.navigation.qgc_plan import parse_plan
        for mtype, items in parse_plan(Path(run.flight["mission"]).read_text()).items():
            _, why = sitl.vehicle.requests.commit_plan(make_plan(mtype, items))
            if why:
                return {"status": "error", "error": f"plan refused: {why}"}
    if f["fault"]:
        from simulator.faults import parse_fault_spec
        faults = [parse_fault_spec(f["fault"])]
    else:
        faults = []
    n = round(dur * 250)
    t_us, pos, q, crashed, armed, sat, modes = [], [], [], [], [], [], []
    landed = LandedWatch(END_AFTER_LANDED_S)  # the simulator's --end-after-landed
    for k in range(n):
        while faults and faults[0][0] * 1e6 <= sitl.time_us:
            _, unit, ftype, inst = faults.pop(0)
            sitl.core.inject_fault(unit, ftype, inst)
        r = sitl.step()
        if k % 5 == 0:
            tr = sitl.core.truth()
            t_us.append(tr.time_us)
            pos.append(tr.pos_ned)
            q.append(tr.q_ned_frd)
            crashed.append(tr.crashed)
            armed.append(bool(r.actuators.armed) if r is not None else False)
            snap = sitl.vehicle.snapshot()
            modes.append(snap.mode.value)
            fo = snap.flight
            sat.append(bool(fo.allocation.saturated) if fo is not None and fo.allocation is not None else False)
            if landed.over(tr.time_us, armed[-1], lambda: tr.on_ground):  # on the 50 Hz samples
                break
    wall = time.monotonic() - t0
    events = [(e.time_us, e.text) for e in sitl.events]
    trace = metrics.Trace(np.array(t_us), np.array(pos), np.array(q), np.array(crashed), np.array(armed), events,
                          float(np.mean([s for s, a in zip(sat, armed) if a])) if any(armed) else float("nan"),
                          np.array(t_us), np.array(modes))
    return {**_evaluate(run, trace), "wall_s": wall, "sim_s": sitl.time_us * 1e-6}


def run_one(run: Run, root: str) -> dict:
    """Fly ``run`` in ``root/<run_id>/`` and return its result row (the run's factors, seed, metrics, status)."""
    folder = Path(root) / run.run_id
    folder.mkdir(parents=True, exist_ok=True)
    try:
        out = (run_sitl if run.mode == "sitl" else run_inprocess)(run, folder)
    except subprocess.TimeoutExpired as e:
        out = {"status": "error", "error": f"timed out after {e.timeout:.0f} s"}
    except Exception as e:  # noqa: BLE001 - a flight that breaks is a result, not a lost run
        out = {"status": "error", "error": f"{type(e).__name__}: {e}"}
    return {"run_id": run.run_id, "seed": run.seed, "mode": run.mode, **run.factors, **out}
