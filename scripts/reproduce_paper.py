"""Reproduce the seed paper's §4 results (model-and-control.md §5–§6) with the in-process closed loop.

Usage (from the repository root)::

    python scripts/reproduce_paper.py --out DIR [--quick] [--jobs N]

For each of the four controllers ("ndo_pid", "pid", "ndo_bks", "cascade") it flies

* ``torque``        the primary scenario (eq. 34 as a body torque [N m], all loops on),
* ``accel``         the sensitivity reading (eq. 34 as an angular acceleration [rad/s²]),
* ``off``           no disturbance, all loops on,
* ``attitude_only`` no disturbance, position loop off, η_r = (φ*, 0, 0),

and writes figures 3–7 of the paper for the primary scenario (plus the accel reading's attitude), ``metrics.json``
and ``report.md`` into DIR. ``--quick`` flies only the primary scenario (used by the integration test).

Every run flies on the true state (no sensor noise, no estimator), as the paper does (model-and-control.md §6.6).
The claims' verdicts in the report are derived from the measured numbers with the criteria printed next to them.
"""
from __future__ import annotations

import time

_T_START = time.perf_counter()  # [s] start of the whole reproduction (imports included)

import argparse
import json
import logging
import math
import multiprocessing as mp
import os
import platform
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

_REPO_ROOT = Path(__file__).resolve().parents[1]
if str(_REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(_REPO_ROOT))

import numpy as np  # noqa: E402

from scripts.closed_loop import Scenario, Trace, run  # noqa: E402
from scripts.metrics import (ALT_BAND_M, ATT_BAND_RAD, NEVER_SETTLED_MARGIN_S, SPEED_BAND_MPS, W_SS,  # noqa: E402
                             altitude, compute_metrics, ndo_check)
from simulator import airframe as sim_airframe  # noqa: E402
from simulator.environment import Environment  # noqa: E402
from simulator.trim import hover_trim  # noqa: E402

log = logging.getLogger("reproduce_paper")

CONTROLLERS: tuple[str, ...] = ("ndo_pid", "pid", "ndo_bks", "cascade")
LABELS: dict[str, str] = {"ndo_pid": "NDO-PID", "pid": "PID", "ndo_bks": "NDO-BKS", "cascade": "PX4-casc"}
COLORS: dict[str, str] = {"ndo_pid": "tab:blue", "pid": "tab:red", "ndo_bks": "tab:green", "cascade": "tab:orange"}
#: scenario set name -> keyword arguments of Scenario (besides the controller)
SCENARIO_SETS: dict[str, dict[str, Any]] = {
    "torque": {"disturbance": "torque"},
    "accel": {"disturbance": "accel"},
    "off": {"disturbance": "off"},
    "attitude_only": {"disturbance": "off", "attitude_only": True},
}
PRIMARY = "torque"
#: which sets keep their full traces in the parent (for the figures)
PLOTTED_SETS = ("torque", "accel")

# ---------------------------------------------------------------------------------------------------------------
# Reference figures of the throwaway reference simulation (model-and-control.md §6.2–§6.4). None = "n/s".
# These are the numbers to meet or beat; the verdicts below never read them.
REF_PRIMARY: dict[str, dict[str, float | None]] = {
    "ndo_pid": dict(ts_th=None, ts_att=None, os_th_pct=67.8, ts_h=3.10, os_h_pct=0.62, t_v=None, rms_e_phi=0.0283,
                    rms_e_theta=0.0372, rms_e_psi=0.0065, rms_h=0.0035, amp_deg=2.43, iae_att=2.24, iae_h=1.09,
                    peak_omega=19.4, peak_alpha_deg=21.0, sat_pct=0.0, max_xy=0.10, mean_roll=-0.124),
    "pid": dict(ts_th=None, ts_att=None, os_th_pct=88.1, ts_h=2.79, os_h_pct=1.90, t_v=None, rms_e_phi=0.287,
                rms_e_theta=0.295, rms_e_psi=0.073, rms_h=0.0075, amp_deg=20.9, iae_att=17.3, iae_h=1.14,
                peak_omega=19.3, peak_alpha_deg=21.9, sat_pct=0.0, max_xy=0.61, mean_roll=-0.124),
    "ndo_bks": dict(ts_th=None, ts_att=None, os_th_pct=63.6, ts_h=3.02, os_h_pct=0.75, t_v=None, rms_e_phi=0.0429,
                    rms_e_theta=0.0562, rms_e_psi=0.0078, rms_h=0.0036, amp_deg=3.69, iae_att=3.24, iae_h=1.09,
                    peak_omega=19.3, peak_alpha_deg=21.2, sat_pct=0.0, max_xy=0.10, mean_roll=-0.124),
    "cascade": dict(ts_th=None, ts_att=None, os_th_pct=48.2, ts_h=2.89, os_h_pct=1.25, t_v=None, rms_e_phi=0.154,
                    rms_e_theta=0.166, rms_e_psi=0.035, rms_h=0.0049, amp_deg=10.8, iae_att=9.53, iae_h=1.08,
                    peak_omega=19.5, peak_alpha_deg=21.4, sat_pct=0.0, max_xy=0.36, mean_roll=-0.124),
}
REF_ACCEL: dict[str, dict[str, float | None]] = {
    "ndo_pid": dict(ts_att=2.10, os_th_pct=67.6, t_v=2.80, rms_e_phi=4.6e-4, rms_e_theta=4.8e-4, rms_e_psi=2.1e-4,
                    amp_deg=0.035, iae_att=0.394, ts_h=2.93),
    "pid": dict(ts_att=2.17, os_th_pct=72.0, t_v=3.01, rms_e_phi=3.5e-3, rms_e_theta=3.8e-3, rms_e_psi=1.8e-3,
                amp_deg=0.248, iae_att=0.583, ts_h=2.93),
    "ndo_bks": dict(ts_att=4.08, os_th_pct=58.9, t_v=3.69, rms_e_phi=6.7e-4, rms_e_theta=7.2e-4, rms_e_psi=2.5e-4,
                    amp_deg=0.048, iae_att=0.503, ts_h=2.93),
    "cascade": dict(ts_att=2.91, os_th_pct=46.7, t_v=2.80, rms_e_phi=1.9e-3, rms_e_theta=2.1e-3, rms_e_psi=1.1e-3,
                    amp_deg=0.137, iae_att=0.323, ts_h=2.94),
}
REF_ATT_ONLY: dict[str, dict[str, float | None]] = {
    "ndo_pid": dict(ts_att=2.16, os_th_pct=20.6, iae_att=0.205),
    "pid": dict(ts_att=2.19, os_th_pct=20.5, iae_att=0.210),
    "ndo_bks": dict(ts_att=0.97, os_th_pct=0.0, iae_att=0.175),
    "cascade": dict(ts_att=0.44, os_th_pct=0.0, iae_att=0.105),
}
REF_NDO: dict[str, float] = dict(corr_phi=1.000, corr_theta=1.000, corr_psi=1.000, rms_err_phi=0.20,
                                 rms_err_theta=0.37, rms_err_psi=0.02, rms_d_phi=12.3, rms_d_theta=12.9,
                                 rms_d_psi=3.9)

# Project acceptance (NDO-PID, primary scenario)
ACCEPT_RMS_RAD: tuple[float, float, float] = (0.035, 0.045, 0.010)  # φ, θ, ψ
ACCEPT_RMS_H_M: float = 0.005
ACCEPT_PITCH_FACTOR_VS_PID: float = 5.0

# Criteria of the claims' verdicts (§5.3)
CLAIM1_T_S, CLAIM2_T_S, CLAIM_TIME_TOL = 5.0, 4.0, 0.20  # "≈ 5 s", "≈ 4 s" accepted up to +20 %
CLAIM4_T_TOL_N, CLAIM4_M_TOL_NM, CLAIM4_ALPHA_TOL_DEG = 0.1, 0.01, 1.0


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
    return [Job(s, Scenario(controller=c, **SCENARIO_SETS[s])) for s in sets for c in CONTROLLERS]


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
# Formatting helpers
def fmt(v: float | None, spec: str = ".3g") -> str:
    """Number for a table; None is the spec's "n/s" (never settled)."""
    if v is None:
        return "n/s"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan"
    return format(v, spec)


def json_safe(obj: Any) -> Any:
    """Replace non-finite floats by None and numpy scalars by Python ones, recursively."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def md_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A GitHub markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _inf(v: float | None) -> float:
    """None (never settled) ranks as +∞ (worst)."""
    return math.inf if v is None else float(v)


# ---------------------------------------------------------------------------------------------------------------
# Figures
def _traces_by_ctrl(results: Sequence[RunResult], set_name: str) -> dict[str, Trace]:
    return {r.controller: r.trace for r in results if r.set_name == set_name and r.trace is not None}


def _scenario_title(set_name: str) -> str:
    d = {"torque": "eq. 34 as body torque d_τ [N m]", "accel": "eq. 34 as angular acceleration [rad/s²]",
         "off": "no disturbance", "attitude_only": "no disturbance, position loop off"}[set_name]
    return (f"{d}; η₀ = (−0.01, 0.4, 0.01) rad, h_r = 1 m; 500 Hz control, RK4 2 kHz; true state, no noise")


def _fig_stack(traces: dict[str, Trace], getters: Sequence[tuple[str, Callable[[Trace], np.ndarray]]],
               title: str, path: Path, refs: Sequence[Callable[[Trace], np.ndarray] | None] | None = None,
               hlines: Sequence[Sequence[tuple[float, str]]] | None = None) -> None:
    """One figure: a row per signal, the controllers overlaid, optional dashed references and dotted lines."""
    import matplotlib.pyplot as plt

    n = len(getters)
    fig, axes = plt.subplots(n, 1, figsize=(11, 2.3 * n + 0.8), sharex=True, squeeze=False)
    for i, (ylabel, get) in enumerate(getters):
        ax = axes[i, 0]
        for c, tr in traces.items():
            ax.plot(tr.t, get(tr), color=COLORS[c], lw=1.1, label=LABELS[c])
            if refs is not None and refs[i] is not None:
                ax.plot(tr.t, refs[i](tr), color=COLORS[c], lw=0.9, ls="--", alpha=0.8,
                        label=f"{LABELS[c]} ref")
        if hlines is not None:
            for j, (val, lab) in enumerate(hlines[i]):
                ax.axhline(val, color=("k", "0.45")[j % 2], ls=(":", "-.")[j % 2], lw=1.0, label=lab)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(loc="upper right", fontsize=8, ncol=4 if refs is None or refs[0] is None else 4)
        elif hlines is not None and hlines[i]:
            ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 0].set_xlim(0.0, max(float(tr.t[-1]) for tr in traces.values()))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(results: Sequence[RunResult], out: Path, quick: bool) -> list[str]:
    """Figures 3–7 of the paper for the primary scenario, plus fig3 for the accel reading. Returns file names."""
    import matplotlib

    matplotlib.use("Agg")
    prim = _traces_by_ctrl(results, PRIMARY)
    any_tr = next(iter(prim.values()))
    trim = hover_trim(sim_airframe.by_name(any_tr.scenario.airframe), Environment().gravity)
    sub = _scenario_title(PRIMARY)
    written: list[str] = []

    att = [("φ [rad]", lambda tr: tr.eta[:, 0]), ("θ [rad]", lambda tr: tr.eta[:, 1]),
           ("ψ [rad]", lambda tr: tr.eta[:, 2])]
    att_refs = [lambda tr: tr.eta_ref[:, 0], lambda tr: tr.eta_ref[:, 1], lambda tr: tr.eta_ref[:, 2]]
    _fig_stack(prim, att, f"Fig. 3 — attitude (solid) and its reference (dashed)\n{sub}",
               out / "fig3_attitude.png", refs=att_refs)
    written.append("fig3_attitude.png")

    _fig_stack(prim, [("h = −z [m]", altitude)], f"Fig. 4 — altitude\n{sub}", out / "fig4_altitude.png",
               refs=[lambda tr: np.full_like(tr.t, tr.scenario.h_ref)])
    written.append("fig4_altitude.png")

    u = [("T (achieved) [N]", lambda tr: tr.thrust), ("M_x (achieved) [N m]", lambda tr: tr.moment[:, 0]),
         ("M_y (achieved) [N m]", lambda tr: tr.moment[:, 1]), ("M_z (achieved) [N m]", lambda tr: tr.moment[:, 2]),
         ("tail tilt α_cmd [deg]", lambda tr: np.degrees(tr.tilt_cmd))]
    hl = [[(trim.thrust, f"hover trim T* = {trim.thrust:.2f} N"), (2.0, "paper's u₁ → 2")], [], [], [],
          [(math.degrees(trim.tilt), f"trim α* = {math.degrees(trim.tilt):.1f}°")]]
    _fig_stack(prim, u, f"Fig. 5 — control inputs (paper's u₁..u₄ = T, M_x, M_y, M_z; plus the tilt α)\n{sub}",
               out / "fig5_control_inputs.png", hlines=hl)
    written.append("fig5_control_inputs.png")

    vel = [("v_n [m/s]", lambda tr: tr.vel_ned[:, 0]), ("v_e [m/s]", lambda tr: tr.vel_ned[:, 1]),
           ("v_d [m/s]", lambda tr: tr.vel_ned[:, 2])]
    _fig_stack(prim, vel, f"Fig. 6 — linear velocity (NED)\n{sub}", out / "fig6_linear_velocity.png")
    written.append("fig6_linear_velocity.png")

    rates = [("p [rad/s]", lambda tr: tr.omega_frd[:, 0]), ("q [rad/s]", lambda tr: tr.omega_frd[:, 1]),
             ("r [rad/s]", lambda tr: tr.omega_frd[:, 2])]
    _fig_stack(prim, rates, f"Fig. 7 — body angular velocity (FRD)\n{sub}", out / "fig7_angular_velocity.png")
    written.append("fig7_angular_velocity.png")

    if not quick:
        acc = _traces_by_ctrl(results, "accel")
        _fig_stack(acc, att, f"Fig. 3 (accel reading) — attitude (solid) and reference (dashed)\n"
                             f"{_scenario_title('accel')}", out / "fig3_attitude_accel.png", refs=att_refs)
        written.append("fig3_attitude_accel.png")
    return written


# ---------------------------------------------------------------------------------------------------------------
# Verdicts (all derived from the measured metrics)
@dataclass
class Verdict:
    """A claim, the criterion applied, the outcome and the numbers it rests on."""

    claim: str
    criterion: str
    outcome: str  # "holds" | "does not hold" | "partly holds" | "not evaluated"
    evidence: str


def _outcome(flags: dict[str, bool]) -> str:
    """'holds' / 'does not hold' when all cases agree, else which cases it holds in and which not."""
    if not flags:
        return "not evaluated"
    if all(flags.values()):
        return "holds"
    if not any(flags.values()):
        return "does not hold"
    yes = ", ".join(k for k, v in flags.items() if v)
    no = ", ".join(k for k, v in flags.items() if not v)
    return f"holds only in: {yes}; does not hold in: {no}"


def _s(v: float | None) -> str:
    """A time for the evidence text: 'n/s' or '2.09 s'."""
    return "n/s (never settled)" if v is None else f"{v:.2f} s"


_CASE = {"torque": "torque (primary)", "accel": "accel", "off": "no disturbance"}


def claim1(ms: dict[str, dict[str, dict[str, Any]]]) -> Verdict:
    """Claim 1: the attitude converges (to zero) after about 5 s — NDO-PID, every flown reading."""
    lim = CLAIM1_T_S * (1.0 + CLAIM_TIME_TOL)
    flags: dict[str, bool] = {}
    zero_flags: dict[str, bool] = {}
    ev = []
    for s in ("torque", "accel", "off"):
        if s not in ms:
            continue
        m = ms[s]["ndo_pid"]
        ok = m["ts_att"] is not None and m["ts_att"] <= lim
        flags[_CASE[s]] = ok
        means = (m["mean_roll"], m["mean_pitch"], m["mean_yaw"])
        zero_flags[_CASE[s]] = all(abs(v) <= ATT_BAND_RAD for v in means)
        ev.append(f"{_CASE[s]}: ts_att = {_s(m['ts_att'])}, residual amp = {m['amp_deg']:.3g}°, "
                  f"η̄ = ({means[0]:+.4f}, {means[1]:+.1e}, {means[2]:+.1e}) rad")
    outcome = _outcome(flags)
    if flags:
        outcome += ("; converges to zero" if all(zero_flags.values()) else
                    "; the 'to zero' part does not hold anywhere (φ̄ ≈ φ*)" if not any(zero_flags.values()) else
                    "; 'to zero' holds only in: " + ", ".join(k for k, v in zero_flags.items() if v))
    return Verdict(
        "1: attitude converges (to zero) after ≈ 5 s",
        f"NDO-PID settles into the ±{ATT_BAND_RAD} rad (2 %) band around η̄ on all axes, ts_att ≤ {lim:.1f} s "
        f"(5 s + {CLAIM_TIME_TOL:.0%}), and never leaves it in the last {NEVER_SETTLED_MARGIN_S:.0f} s; "
        f"'to zero' additionally requires |η̄_i| ≤ {ATT_BAND_RAD} rad",
        outcome, "; ".join(ev))


def claim2(ms: dict[str, dict[str, dict[str, Any]]]) -> Verdict:
    """Claim 2: the velocities converge in about 4 s — NDO-PID, readings with the position loop on."""
    lim = CLAIM2_T_S * (1.0 + CLAIM_TIME_TOL)
    flags: dict[str, bool] = {}
    ev = []
    for s in ("torque", "accel", "off"):
        if s not in ms:
            continue
        m = ms[s]["ndo_pid"]
        flags[_CASE[s]] = m["t_v"] is not None and m["t_v"] <= lim
        ev.append(f"{_CASE[s]}: t_v = {_s(m['t_v'])}")
    return Verdict("2: velocities converge in ≈ 4 s",
                   f"NDO-PID |v| ≤ {SPEED_BAND_MPS} m/s from t_v ≤ {lim:.1f} s (4 s + {CLAIM_TIME_TOL:.0%}) to the end",
                   _outcome(flags), "; ".join(ev))


def _rms_norm(m: dict[str, Any]) -> float:
    return math.sqrt(m["rms_e_phi"] ** 2 + m["rms_e_theta"] ** 2 + m["rms_e_psi"] ** 2)


def claim3(ms: dict[str, dict[str, dict[str, Any]]]) -> Verdict:
    """Claim 3: NDO-PID has less steady-state error and is more robust than NDO-BKS (disturbed readings)."""
    flags: dict[str, bool] = {}
    ev = []
    for s in ("torque", "accel"):
        if s not in ms:
            continue
        a, b = ms[s]["ndo_pid"], ms[s]["ndo_bks"]
        per_axis = [a[k] < b[k] for k in ("rms_e_phi", "rms_e_theta", "rms_e_psi")]
        flags[_CASE[s]] = all(per_axis) and a["amp_deg"] < b["amp_deg"]
        red = 1.0 - _rms_norm(a) / _rms_norm(b)
        ev.append(f"{_CASE[s]}: rms_e NDO-PID {a['rms_e_phi']:.3g}/{a['rms_e_theta']:.3g}/{a['rms_e_psi']:.3g} vs "
                  f"NDO-BKS {b['rms_e_phi']:.3g}/{b['rms_e_theta']:.3g}/{b['rms_e_psi']:.3g} rad "
                  f"(norm {red:.0%} {'lower' if red >= 0 else 'higher'}), amp {a['amp_deg']:.3g}° vs {b['amp_deg']:.3g}°")
    return Verdict("3: NDO-PID has less steady-state error / is more robust than NDO-BKS",
                   "in every disturbed reading flown (torque, accel) NDO-PID's W_ss RMS attitude error is lower on "
                   "all three axes and its oscillation amplitude amp_deg is lower than NDO-BKS's",
                   _outcome(flags), "; ".join(ev) + ". Both use the same NDO; §6.5 item 3 attributes the margin to the "
                   "PID's integral action and stiffer gains rather than to the observer")


def claim4(ms: dict[str, dict[str, dict[str, Any]]], mg: float) -> Verdict:
    """Claim 4: u → (2, 0, 0, 0), read as T → 2 N, M → 0, α → 0 (steady means over W_ss)."""
    s = "off" if "off" in ms else PRIMARY
    m = ms[s]["ndo_pid"]
    parts = {
        "T → 2 N": abs(m["mean_thrust"] - 2.0) <= CLAIM4_T_TOL_N,
        "M → 0": all(abs(m[k]) <= CLAIM4_M_TOL_NM for k in ("mean_mx", "mean_my", "mean_mz")),
        "α → 0": abs(m["mean_alpha_deg"]) <= CLAIM4_ALPHA_TOL_DEG,
    }
    ev = (f"{s} scenario, NDO-PID, means over W_ss: T̄ = {m['mean_thrust']:.3f} N (mg = {mg:.3f} N, mg/4 = "
          f"{mg / 4:.3f} N), M̄ = ({m['mean_mx']:.1e}, {m['mean_my']:.1e}, {m['mean_mz']:.1e}) N m, "
          f"ᾱ = {m['mean_alpha_deg']:.2f}°; " + ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in parts.items()))
    return Verdict("4: u → (2, 0, 0, 0)",
                   f"|T̄ − 2| ≤ {CLAIM4_T_TOL_N} N, |M̄_i| ≤ {CLAIM4_M_TOL_NM} N m, |ᾱ| ≤ {CLAIM4_ALPHA_TOL_DEG}° "
                   "(u₄ read as the tilt α); all three parts must hold",
                   "holds" if all(parts.values()) else "does not hold" + (
                       " (only " + ", ".join(k for k, v in parts.items() if v) + ")" if any(parts.values()) else ""),
                   ev)


#: metrics compared in the "where NDO-PID does not win" table, lower is better, per scenario set
WIN_METRICS: dict[str, tuple[str, ...]] = {
    "torque": ("rms_e_phi", "rms_e_theta", "rms_e_psi", "rms_h", "amp_deg", "iae_att", "iae_h", "os_th_pct",
               "os_h_pct", "ts_h", "max_xy"),
    "accel": ("rms_e_phi", "rms_e_theta", "rms_e_psi", "amp_deg", "iae_att", "os_th_pct", "ts_att", "ts_h", "t_v",
              "max_xy"),
    "off": ("iae_att", "iae_h", "os_th_pct", "os_h_pct", "ts_att", "ts_h", "t_v", "max_xy"),
    "attitude_only": ("iae_att", "os_th_pct", "ts_att"),
}
WIN_REL_TOL = 0.01  # another controller must be better by more than 1 % to count as "NDO-PID does not win"
#: ... and by more than this absolute amount (unit of the metric), so that numerical noise is never a "loss"
WIN_ABS_TOL: dict[str, float] = {"rms_e_phi": 1e-5, "rms_e_theta": 1e-5, "rms_e_psi": 1e-5, "rms_h": 1e-5,
                                 "amp_deg": 1e-3, "iae_att": 1e-3, "iae_h": 1e-3, "os_th_pct": 0.1,
                                 "os_h_pct": 0.05, "ts_att": 0.02, "ts_h": 0.02, "t_v": 0.02, "max_xy": 0.01}


def losses(ms: dict[str, dict[str, dict[str, Any]]]
           ) -> list[tuple[str, str, float | None, str, float | None, list[str]]]:
    """(set, metric, NDO-PID value, best controller, best value, all controllers that beat NDO-PID) per loss."""
    out = []
    for s, keys in WIN_METRICS.items():
        if s not in ms:
            continue
        for k in keys:
            own = _inf(ms[s]["ndo_pid"][k])
            best_c = min(CONTROLLERS, key=lambda c: _inf(ms[s][c][k]))
            best = _inf(ms[s][best_c][k])
            margin = max(WIN_REL_TOL * abs(own if math.isfinite(own) else best), WIN_ABS_TOL[k])
            beaten_by = [c for c in CONTROLLERS if c != "ndo_pid" and _inf(ms[s][c][k]) < own - margin]
            if beaten_by:
                out.append((s, k, ms[s]["ndo_pid"][k], best_c, ms[s][best_c][k], beaten_by))
    return out


def acceptance(ms: dict[str, dict[str, dict[str, Any]]]) -> list[tuple[str, str, bool]]:
    """Project acceptance checks on the primary scenario: (check, measured, pass)."""
    a, p = ms[PRIMARY]["ndo_pid"], ms[PRIMARY]["pid"]
    out = []
    for k, lim in zip(("rms_e_phi", "rms_e_theta", "rms_e_psi"), ACCEPT_RMS_RAD):
        out.append((f"NDO-PID {k} ≤ {lim} rad", f"{a[k]:.4f}", a[k] <= lim))
    out.append((f"NDO-PID rms_h ≤ {ACCEPT_RMS_H_M} m", f"{a['rms_h']:.4f}", a["rms_h"] <= ACCEPT_RMS_H_M))
    f = p["rms_e_theta"] / a["rms_e_theta"]
    out.append((f"pitch RMS ≥ {ACCEPT_PITCH_FACTOR_VS_PID:g}× better than PID", f"{f:.1f}×",
                f >= ACCEPT_PITCH_FACTOR_VS_PID))
    return out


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
    for c in CONTROLLERS:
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
    return md_table(["metric", "measured", "reference (§6)", "Δ rel."], rows)


def write_report(out: Path, ms: dict[str, dict[str, dict[str, Any]]], ndo: dict[str, Any], meta: dict[str, Any],
                 mg: float, figures: Sequence[str]) -> str:
    """report.md; returns the text."""
    L: list[str] = []
    L.append("# Reproduction of the seed paper's §4 results (NDO-PID trirotor)\n")
    L.append(f"Generated by `scripts/reproduce_paper.py`{' --quick' if meta['quick'] else ''}. "
             f"Python {meta['python'].split()[0]}, numpy {meta['numpy']}; {meta['n_runs']} runs, "
             f"{meta['jobs']} process(es); total wall time **{meta['total_wall_s']:.1f} s**.\n")
    L.append("**Conditions.** All runs fly on the *true* state: perfect measurement, no sensor noise and no "
             "estimator, as in the paper (model-and-control.md §6.6). Initial attitude η₀ = (−0.01, 0.4, 0.01) rad, "
             f"h_r = 1 m, x_r = y_r = ψ_r = 0; controller {meta['control_rate_hz']:.0f} Hz (ZOH), plant RK4 "
             f"{meta['physics_rate_hz']:.0f} Hz, {meta['duration_s']:.0f} s. Disturbance d(t) = 0.15 sin(πt) + "
             "0.15 sin(πt/10) on each body axis: *torque* = body torque in N m (primary reading), *accel* = angular "
             "acceleration in rad/s² (d_τ = J d).\n")
    L.append(f"**Metric definitions** (§5.4, `scripts/metrics.py`): W_ss = [{W_SS[0]:.0f}, {W_SS[1]:.0f}] s; settling "
             f"= last time outside the band (±{ATT_BAND_RAD} rad attitude, ±{ALT_BAND_M} m altitude, "
             f"{SPEED_BAND_MPS} m/s speed) around the W_ss mean; \"n/s\" = never settled (last exceedance within "
             f"the final {NEVER_SETTLED_MARGIN_S:.0f} s). IAE by the ZOH rectangle rule over [0, 30] s.\n")
    L.append("Figures: " + ", ".join(f"`{f}`" for f in figures) + ".\n")

    L.append("## Primary scenario (torque disturbance, all loops on) — cf. §6.3\n")
    L.append("Cells: measured (reference figure of §6.3).\n")
    L.append(_measured_table(ms[PRIMARY], PRIMARY_COLS, REF_PRIMARY) + "\n")
    L.append("### NDO-PID, measured vs reference\n")
    L.append(_side_by_side(ms[PRIMARY]["ndo_pid"], REF_PRIMARY["ndo_pid"], PRIMARY_COLS) + "\n")

    L.append("### NDO check (§6.2; NDO-PID, torque, over W_ss, rad/s²)\n")
    rows = []
    for ax, sym in (("phi", "φ"), ("theta", "θ"), ("psi", "ψ")):
        rows.append([sym, f"{ndo[f'corr_{ax}']:.4f} ({REF_NDO[f'corr_{ax}']:.3f})",
                     f"{ndo[f'rms_err_{ax}']:.3g} ({REF_NDO[f'rms_err_{ax}']:.2g})",
                     f"{ndo[f'rms_d_{ax}']:.3g} ({REF_NDO[f'rms_d_{ax}']:.3g})"])
    L.append(md_table(["axis", "corr(d̂, d) (ref)", "RMS(d̂ − d) (ref)", "RMS(d) (ref)"], rows) + "\n")

    if "accel" in ms:
        L.append("## Sensitivity: accel reading (rad/s²), all loops on — cf. §6.4\n")
        L.append(_measured_table(ms["accel"], ACCEL_COLS, REF_ACCEL) + "\n")
    if "off" in ms:
        L.append("## No disturbance, all loops on\n")
        L.append("(No reference table in the spec; §6.5 item 4 quotes transient IAE 0.19–0.32 for the cascade "
                 "against 0.37–0.39 for the others with no or small disturbance.)\n")
        L.append(_measured_table(ms["off"], OFF_COLS, None) + "\n")
    if "attitude_only" in ms:
        L.append("## No disturbance, attitude-only (position loop off, η_r = (φ*, 0, 0)) — cf. §6.4\n")
        L.append(_measured_table(ms["attitude_only"], ATT_COLS, REF_ATT_ONLY) + "\n")

    L.append("## Improvement factors of NDO-PID (primary scenario, W_ss RMS error ratio other / NDO-PID)\n")
    rows = []
    for other in ("pid", "ndo_bks", "cascade"):
        rows.append([f"over {LABELS[other]}"] + [
            f"{ms[PRIMARY][other][k] / ms[PRIMARY]['ndo_pid'][k]:.2f}×"
            for k in ("rms_e_phi", "rms_e_theta", "rms_e_psi")])
    L.append(md_table(["", "φ", "**θ (pitch)**", "ψ"], rows) + "\n")

    L.append("## The paper's claims (§5.3), verdicts computed from the numbers above\n")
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


def main(argv: Sequence[str] | None = None) -> int:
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
    meta["total_wall_s"] = time.perf_counter() - _T_START
    write_report(out, ms, ndo, meta, mg, figures)
    meta["total_wall_s"] = time.perf_counter() - _T_START

    doc: dict[str, Any] = {c: ms[PRIMARY][c] for c in CONTROLLERS}
    doc["scenarios"] = {s: ms[s] for s in ("accel", "off", "attitude_only") if s in ms}
    doc["ndo_check"] = ndo
    doc["meta"] = meta
    (out / "metrics.json").write_text(json.dumps(json_safe(doc), indent=2, allow_nan=False), encoding="utf-8")

    # CLI summary
    print(f"wrote {out}/metrics.json, report.md and {len(figures)} figures")
    print(f"{'ctrl':9s} {'rms φ':>8s} {'rms θ':>8s} {'rms ψ':>8s} {'rms_h':>8s} {'amp°':>6s} {'IAE_att':>8s}  (torque)")
    for c in CONTROLLERS:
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
