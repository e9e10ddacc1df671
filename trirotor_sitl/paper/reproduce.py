"""Reproduce the seed paper's §4 results (docs/model.md §9) with the in-process closed loop.

Front end: ``python scripts/reproduce_paper.py --out DIR [--quick] [--jobs N]`` (or ``python -m
trirotor_sitl.paper.reproduce``), which calls :func:`main`.

For each controller of the registry (``autopilot.control.registry.NAMES``: "ndo_pid", "pid", "ndo_bks",
"cascade") it flies

* ``torque``        the primary scenario (eq. 34 as a body torque [N m], all loops on),
* ``accel``         the sensitivity reading (eq. 34 as an angular acceleration [rad/s²]),
* ``off``           no disturbance, all loops on,
* ``attitude_only`` no disturbance, position loop off, η_r = (φ*, 0, 0),

and writes figures 3–7 of the paper for the primary scenario (plus the accel reading's attitude), ``metrics.json``
and ``report.md`` into DIR. ``--quick`` flies only the primary scenario (used by the integration test).

Every run flies on the true state (no sensor noise, no estimator), as the paper does (docs/model.md §9.1).
The claims' verdicts in the report are derived from the measured numbers with the criteria printed next to them.
:func:`main` is the command line (it prints a summary); everything else logs.
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import multiprocessing as mp
import os
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from autopilot.control.registry import NAMES
from simulator import airframe as sim_airframe
from simulator.environment import Environment
from simulator.trim import hover_trim
from trirotor_sitl.closed_loop import Scenario, Trace, run
from trirotor_sitl.metrics import (ALT_BAND_M, ATT_BAND_RAD, NEVER_SETTLED_MARGIN_S, SPEED_BAND_MPS, W_SS,
                                   compute_metrics, ndo_check)
from trirotor_sitl.paper import T_IMPORT
from trirotor_sitl.paper.claims import WIN_REL_TOL, acceptance, claim1, claim2, claim3, claim4, losses
from trirotor_sitl.paper.figures import write_figures
from trirotor_sitl.paper.spec import (LABELS, PLOTTED_SETS, PRIMARY, REF_ACCEL, REF_ATT_ONLY, REF_NDO,
                                      REF_PRIMARY, SCENARIO_SETS, fmt, json_safe, md_table)

log = logging.getLogger(__name__)

# ---------------------------------------------------------------------------------------------------------------
# Running
@dataclass(frozen=True)
class Job:
    """One closed-loop run: the scenario set it belongs to, and its Scenario."""

    set_name: str
    scenario: Scenario


@dataclass
class RunResult:
    """What the parent keeps from one run (the full trace only for the plotted sets)."""

    set_name: str
    controller: str
    metrics: dict[str, Any]
    ndo: dict[str, Any]
    run_wall_s: float  # [s] wall time of run() + metrics, as seen by the worker
    trace: Trace | None


def make_jobs(quick: bool) -> list[Job]:
    """All (set, controller) runs; only the primary set when ``quick``."""
    sets = [PRIMARY] if quick else list(SCENARIO_SETS)
    return [Job(s, Scenario(controller=c, **SCENARIO_SETS[s])) for s in sets for c in NAMES]


def execute(job: Job) -> RunResult:
    """Fly one job and reduce it to metrics (module level so that worker processes can pickle it)."""
    t0 = time.perf_counter()
    trace = run(job.scenario)
    metrics = compute_metrics(trace)
    ndo = ndo_check(trace)
    wall = time.perf_counter() - t0
    log.info("%-13s %-8s %.2f s", job.set_name, job.scenario.controller, wall)
    return RunResult(job.set_name, job.scenario.controller, metrics, ndo, wall,
                     trace if job.set_name in PLOTTED_SETS else None)


def run_all(jobs: Sequence[Job], n_jobs: int) -> list[RunResult]:
    """Run the jobs sequentially (n_jobs ≤ 1) or on a process pool of ``n_jobs`` workers, in job order."""
    if n_jobs <= 1 or len(jobs) <= 1:
        return [execute(j) for j in jobs]
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("fork" if "fork" in methods else "spawn")
    with ctx.Pool(processes=n_jobs) as pool:
        return pool.map(execute, jobs, chunksize=1)


# ---------------------------------------------------------------------------------------------------------------
# Report
PRIMARY_COLS: tuple[tuple[str, str, str], ...] = (
    ("ts_th", "ts_th [s]", ".2f"), ("ts_att", "ts_att [s]", ".2f"), ("os_th_pct", "OS_th %", ".1f"),
    ("ts_h", "ts_h [s]", ".2f"), ("os_h_pct", "OS_h %", ".2f"), ("t_v", "t_v [s]", ".2f"),
    ("rms_e_phi", "rms_e φ [rad]", ".3g"), ("rms_e_theta", "rms_e θ [rad]", ".3g"),
    ("rms_e_psi", "rms_e ψ [rad]", ".3g"), ("rms_h", "rms_h [m]", ".2g"), ("amp_deg", "amp [deg]", ".3g"),
    ("iae_att", "IAE_att [rad s]", ".3g"), ("iae_h", "IAE_h [m s]", ".3g"), ("peak_omega", "peak ω [rad/s]", ".1f"),
    ("peak_alpha_deg", "peak α [deg]", ".1f"), ("sat_pct", "sat %", ".2g"), ("max_xy", "max_xy [m]", ".2f"),
    ("mean_roll", "mean φ [rad]", ".4f"),
)
ACCEL_COLS = (("ts_att", "ts_att [s]", ".2f"), ("os_th_pct", "OS_th %", ".1f"), ("t_v", "t_v [s]", ".2f"),
              ("rms_e_phi", "rms_e φ [rad]", ".2g"), ("rms_e_theta", "rms_e θ [rad]", ".2g"),
              ("rms_e_psi", "rms_e ψ [rad]", ".2g"), ("amp_deg", "amp [deg]", ".3g"),
              ("iae_att", "IAE_att", ".3g"), ("ts_h", "ts_h [s]", ".2f"))
OFF_COLS = (("ts_att", "ts_att [s]", ".2f"), ("os_th_pct", "OS_th %", ".1f"), ("t_v", "t_v [s]", ".2f"),
            ("iae_att", "IAE_att", ".3g"), ("ts_h", "ts_h [s]", ".2f"), ("os_h_pct", "OS_h %", ".2f"),
            ("iae_h", "IAE_h", ".3g"), ("max_xy", "max_xy [m]", ".3f"))
ATT_COLS = (("ts_att", "ts_att [s]", ".2f"), ("os_th_pct", "OS_th %", ".1f"), ("iae_att", "IAE_att", ".3g"))


def _measured_table(ms: dict[str, dict[str, Any]], cols: Sequence[tuple[str, str, str]],
                    ref: dict[str, dict[str, float | None]] | None) -> str:
    """Rows per controller; with ``ref`` every cell is 'measured (reference)'."""
    rows = []
    for c in NAMES:
        cells = []
        for k, _, spec in cols:
            cell = fmt(ms[c][k], spec)
            if ref is not None and k in ref.get(c, {}):
                cell += f" ({fmt(ref[c][k], spec)})"
            cells.append(cell)
        rows.append([f"**{LABELS[c]}**" if c == "ndo_pid" else LABELS[c], *cells])
    return md_table(["ctrl", *[h for _, h, _ in cols]], rows)


def _side_by_side(m: dict[str, Any], ref: dict[str, float | None], cols: Sequence[tuple[str, str, str]]) -> str:
    rows = []
    for k, head, spec in cols:
        if k not in ref:
            continue
        v, r = m[k], ref[k]
        if v is None or r is None:
            rel = "both n/s" if v is None and r is None else "differs (n/s)"
        elif r == 0:
            rel = "—" if v == 0 else f"{v:+.3g} abs"
        else:
            rel = f"{(v - r) / abs(r):+.1%}"
        rows.append([head, fmt(v, spec), fmt(r, spec), rel])
    return md_table(["metric", "measured", "reference", "Δ rel."], rows)


def write_report(out: Path, ms: dict[str, dict[str, dict[str, Any]]], ndo: dict[str, Any], meta: dict[str, Any],
                 mg: float, figures: Sequence[str]) -> str:
    """report.md; returns the text."""
    L: list[str] = []
    L.append("# Reproduction of the seed paper's §4 results (NDO-PID trirotor)\n")
    L.append(f"Generated by `scripts/reproduce_paper.py`{' --quick' if meta['quick'] else ''}. "
             f"Python {meta['python'].split()[0]}, numpy {meta['numpy']}; {meta['n_runs']} runs, "
             f"{meta['jobs']} process(es); total wall time **{meta['total_wall_s']:.1f} s**.\n")
    L.append("**Conditions.** All runs fly on the *true* state: perfect measurement, no sensor noise and no "
             "estimator, as in the paper (docs/model.md §9.4). Initial attitude η₀ = (−0.01, 0.4, 0.01) rad, "
             f"h_r = 1 m, x_r = y_r = ψ_r = 0; controller {meta['control_rate_hz']:.0f} Hz (ZOH), plant RK4 "
             f"{meta['physics_rate_hz']:.0f} Hz, {meta['duration_s']:.0f} s. Disturbance d(t) = 0.15 sin(πt) + "
             "0.15 sin(πt/10) on each body axis: *torque* = body torque in N m (primary reading), *accel* = angular "
             "acceleration in rad/s² (d_τ = J d).\n")
    L.append(f"**Metric definitions** (docs/model.md §9.2, `trirotor_sitl/metrics.py`): W_ss = [{W_SS[0]:.0f}, {W_SS[1]:.0f}] s; "
             f"settling = last time outside the band (±{ATT_BAND_RAD} rad attitude, ±{ALT_BAND_M} m altitude, "
             f"{SPEED_BAND_MPS} m/s speed) around the W_ss mean; \"n/s\" = never settled (last exceedance within "
             f"the final {NEVER_SETTLED_MARGIN_S:.0f} s). IAE by the ZOH rectangle rule over [0, 30] s.\n")
    L.append("Figures: " + ", ".join(f"`{f}`" for f in figures) + ".\n")

    L.append("## Primary scenario (torque disturbance, all loops on) — cf. docs/model.md §9.3\n")
    L.append("Cells: measured (reference figure, docs/model.md §9.3).\n")
    L.append(_measured_table(ms[PRIMARY], PRIMARY_COLS, REF_PRIMARY) + "\n")
    L.append("### NDO-PID, measured vs reference\n")
    L.append(_side_by_side(ms[PRIMARY]["ndo_pid"], REF_PRIMARY["ndo_pid"], PRIMARY_COLS) + "\n")

    L.append("### NDO check (docs/model.md §9.3; NDO-PID, torque, over W_ss, rad/s²)\n")
    rows = []
    for ax, sym in (("phi", "φ"), ("theta", "θ"), ("psi", "ψ")):
        rows.append([sym, f"{ndo[f'corr_{ax}']:.4f} ({REF_NDO[f'corr_{ax}']:.3f})",
                     f"{ndo[f'rms_err_{ax}']:.3g} ({REF_NDO[f'rms_err_{ax}']:.2g})",
                     f"{ndo[f'rms_d_{ax}']:.3g} ({REF_NDO[f'rms_d_{ax}']:.3g})"])
    L.append(md_table(["axis", "corr(d̂, d) (ref)", "RMS(d̂ − d) (ref)", "RMS(d) (ref)"], rows) + "\n")

    if "accel" in ms:
        L.append("## Sensitivity: accel reading (rad/s²), all loops on — cf. docs/model.md §9.3\n")
        L.append(_measured_table(ms["accel"], ACCEL_COLS, REF_ACCEL) + "\n")
    if "off" in ms:
        L.append("## No disturbance, all loops on\n")
        L.append("(No reference table; the design check quoted transient IAE 0.19–0.32 for the cascade "
                 "against 0.37–0.39 for the others with no or small disturbance.)\n")
        L.append(_measured_table(ms["off"], OFF_COLS, None) + "\n")
    if "attitude_only" in ms:
        L.append("## No disturbance, attitude-only (position loop off, η_r = (φ*, 0, 0)) — cf. docs/model.md §9.3\n")
        L.append(_measured_table(ms["attitude_only"], ATT_COLS, REF_ATT_ONLY) + "\n")

    L.append("## Improvement factors of NDO-PID (primary scenario, W_ss RMS error ratio other / NDO-PID)\n")
    rows = []
    for other in (c for c in NAMES if c != "ndo_pid"):
        rows.append([f"over {LABELS[other]}"] + [
            f"{ms[PRIMARY][other][k] / ms[PRIMARY]['ndo_pid'][k]:.2f}×"
            for k in ("rms_e_phi", "rms_e_theta", "rms_e_psi")])
    L.append(md_table(["", "φ", "**θ (pitch)**", "ψ"], rows) + "\n")

    L.append("## The paper's claims (docs/model.md §9), verdicts computed from the numbers above\n")
    verdicts = [claim1(ms), claim2(ms), claim3(ms), claim4(ms, mg)]
    for v in verdicts:
        L.append(f"- **Claim {v.claim}** — **{v.outcome}**.  \n  Criterion: {v.criterion}.  \n  Measured: {v.evidence}.")
    L.append("")
    if meta["quick"]:
        L.append("*`--quick`: only the primary scenario was flown, so the verdicts rest on it alone.*\n")

    L.append("### Where NDO-PID does not win\n")
    lost = losses(ms)
    if lost:
        L.append(f"Every compared metric (lower is better) on which another controller beats NDO-PID by more "
                 f"than {WIN_REL_TOL:.0%} and more than a noise floor (mm, 0.02 s, 0.1 %, …; `WIN_ABS_TOL`):\n")
        L.append(md_table(["scenario", "metric", "NDO-PID", "best", "best value", "all that beat NDO-PID"],
                          [[s, k, fmt(v, ".3g"), LABELS[c], fmt(b, ".3g"),
                            ", ".join(f"{LABELS[o]} {fmt(ms[s][o][k], '.3g')}" for o in by)]
                           for s, k, v, c, b, by in lost]) + "\n")
    else:
        L.append("NDO-PID is best (within 1 %) on every compared metric.\n")
    if "off" in ms and "attitude_only" in ms:
        d_off = abs(ms["off"]["ndo_pid"]["iae_att"] - ms["off"]["pid"]["iae_att"]) / ms["off"]["pid"]["iae_att"]
        L.append(f"Without a disturbance the NDO changes the transient by {d_off:.1%} in IAE_att "
                 f"(NDO-PID {ms['off']['ndo_pid']['iae_att']:.3f} vs PID {ms['off']['pid']['iae_att']:.3f} rad s), "
                 "i.e. the NDO-PID's transient is essentially the PID's.\n")

    L.append("## Project acceptance (NDO-PID, primary scenario)\n")
    acc = acceptance(ms)
    L.append(md_table(["check", "measured", "result"], [[c, v, "PASS" if ok else "FAIL"] for c, v, ok in acc]))
    L.append(f"\nOverall: **{'PASS' if all(ok for _, _, ok in acc) else 'FAIL'}**\n")

    L.append("## Run times\n")
    L.append(md_table(["scenario", "controller", "closed loop [s]", "run + metrics [s]"],
                      [[r["set"], LABELS[r["controller"]], f"{r['loop_wall_s']:.2f}", f"{r['run_wall_s']:.2f}"]
                       for r in meta["runs"]]))
    L.append(f"\nRuns phase {meta['runs_wall_s']:.1f} s, figures {meta['figures_wall_s']:.1f} s, total "
             f"{meta['total_wall_s']:.1f} s (since interpreter start of the script).\n")
    text = "\n".join(L)
    (out / "report.md").write_text(text, encoding="utf-8")
    return text


# ---------------------------------------------------------------------------------------------------------------
def usable_cpus() -> int:
    """CPUs this process may run on (the affinity mask where the OS has one, else os.cpu_count())."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return os.cpu_count() or 1


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True, help="output directory (created)")
    p.add_argument("--quick", action="store_true", help="fly only the primary (torque) scenario")
    p.add_argument("--jobs", type=int, default=0,
                   help="worker processes; 0 = min(2, usable CPUs) (default), 1 = sequential")
    p.add_argument("-v", "--verbose", action="store_true", help="log every run")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None, t_start: float | None = None) -> int:
    """Run the reproduction with command-line arguments ``argv`` (None: sys.argv[1:]); returns the exit code.

    ``t_start`` [s, time.perf_counter()] is where the reported total wall time starts; by default when
    ``trirotor_sitl.paper`` was first imported (the front end's first import)."""
    t_begin = T_IMPORT if t_start is None else t_start
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    n_jobs = args.jobs if args.jobs > 0 else min(2, usable_cpus())

    jobs = make_jobs(args.quick)
    t_runs = time.perf_counter()
    results = run_all(jobs, n_jobs)
    runs_wall = time.perf_counter() - t_runs

    ms: dict[str, dict[str, dict[str, Any]]] = {}
    for r in results:
        ms.setdefault(r.set_name, {})[r.controller] = r.metrics
    ndo = next(r.ndo for r in results if r.set_name == PRIMARY and r.controller == "ndo_pid")

    t_fig = time.perf_counter()
    figures = write_figures(results, out, args.quick)
    figures_wall = time.perf_counter() - t_fig

    sc0 = jobs[0].scenario
    trim = hover_trim(sim_airframe.by_name(sc0.airframe), Environment().gravity)
    mg = math.hypot(trim.thrust, trim.side_force)
    meta: dict[str, Any] = {
        "quick": bool(args.quick), "jobs": n_jobs, "n_runs": len(jobs), "cpu_count": os.cpu_count(), "usable_cpus": usable_cpus(),
        "duration_s": sc0.duration_s, "control_rate_hz": sc0.control_rate_hz, "physics_rate_hz": sc0.physics_rate_hz,
        "scenario_defaults": {k: v for k, v in asdict(sc0).items() if k not in ("controller", "disturbance")},
        "steady_window_s": list(W_SS),
        "python": sys.version, "numpy": np.__version__, "platform": platform.platform(),
        "runs": [{"set": r.set_name, "controller": r.controller, "loop_wall_s": r.metrics["wall_s"],
                  "run_wall_s": r.run_wall_s} for r in results],
        "runs_wall_s": runs_wall, "figures_wall_s": figures_wall,
        "true_state": True, "sensor_noise": False,
    }
    # the report's total includes writing metrics.json and report.md only approximately (they take milliseconds)
    meta["total_wall_s"] = time.perf_counter() - t_begin
    write_report(out, ms, ndo, meta, mg, figures)
    meta["total_wall_s"] = time.perf_counter() - t_begin

    doc: dict[str, Any] = {c: ms[PRIMARY][c] for c in NAMES}
    doc["scenarios"] = {s: ms[s] for s in ("accel", "off", "attitude_only") if s in ms}
    doc["ndo_check"] = ndo
    doc["meta"] = meta
    (out / "metrics.json").write_text(json.dumps(json_safe(doc), indent=2, allow_nan=False), encoding="utf-8")

    # CLI summary
    print(f"wrote {out}/metrics.json, report.md and {len(figures)} figures")
    print(f"{'ctrl':9s} {'rms φ':>8s} {'rms θ':>8s} {'rms ψ':>8s} {'rms_h':>8s} {'amp°':>6s} {'IAE_att':>8s}  (torque)")
    for c in NAMES:
        m = ms[PRIMARY][c]
        print(f"{LABELS[c]:9s} {m['rms_e_phi']:8.4f} {m['rms_e_theta']:8.4f} {m['rms_e_psi']:8.4f} "
              f"{m['rms_h']:8.4f} {m['amp_deg']:6.2f} {m['iae_att']:8.3f}")
    for v in (claim1(ms), claim2(ms), claim3(ms), claim4(ms, mg)):
        print(f"claim {v.claim}: {v.outcome}")
    acc = acceptance(ms)
    print("acceptance:", "PASS" if all(ok for _, _, ok in acc) else "FAIL",
          "; ".join(f"{c}: {v} {'ok' if ok else 'FAIL'}" for c, v, ok in acc))
    print(f"runs {runs_wall:.1f} s ({len(jobs)} runs, {n_jobs} process(es)), figures {figures_wall:.1f} s, "
          f"total wall time {meta['total_wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
