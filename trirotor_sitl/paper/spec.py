"""What the paper reproduction flies and the figures it is judged against (docs/model.md §9), and the
formatting helpers its report shares. Data and pure helpers only; :mod:`trirotor_sitl.paper.reproduce` runs it
all.

The controllers flown are every entry of ``autopilot.control.registry.NAMES`` (not repeated here); this module
only gives each registered name a short label and a plot colour (a test fails if a registered controller has
none).
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np

#: registry name -> short label for tables and legends
LABELS: dict[str, str] = {"ndo_pid": "NDO-PID", "pid": "PID", "ndo_bks": "NDO-BKS", "cascade": "PX4-casc"}
#: registry name -> matplotlib colour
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
# Reference figures of the throwaway reference simulation (docs/model.md §9.3, docs/paper/report.md).
# None = "n/s".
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

# Criteria of the verdicts on the paper's claims (docs/model.md §9.3, docs/paper/report.md)
CLAIM1_T_S, CLAIM2_T_S, CLAIM_TIME_TOL = 5.0, 4.0, 0.20  # "≈ 5 s", "≈ 4 s" accepted up to +20 %
CLAIM4_T_TOL_N, CLAIM4_M_TOL_NM, CLAIM4_ALPHA_TOL_DEG = 0.1, 0.01, 1.0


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


def inf_if_none(v: float | None) -> float:
    """None (never settled) ranks as +∞ (worst)."""
    return math.inf if v is None else float(v)


