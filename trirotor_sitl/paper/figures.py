"""Figures 3–7 of the paper from the reproduction's traces (matplotlib, imported only when figures are drawn)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from trirotor_sitl.closed_loop import Trace
from trirotor_sitl.metrics import altitude
from trirotor_sitl.paper.spec import COLORS, LABELS, PRIMARY
from simulator import airframe as sim_airframe
from simulator.environment import Environment
from simulator.trim import hover_trim

# ---------------------------------------------------------------------------------------------------------------
# Figures
def _traces_by_ctrl(results: Sequence[Any], set_name: str) -> dict[str, Trace]:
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


def write_figures(results: Sequence[Any], out: Path, quick: bool) -> list[str]:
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


