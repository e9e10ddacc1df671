"""The verdicts on the paper's claims and the project's acceptance checks, derived from the measured metrics only
(docs/model.md §9.3; the criteria are printed next to each verdict in the report). Pure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from autopilot.control.registry import NAMES
from trirotor_sitl.metrics import ATT_BAND_RAD, NEVER_SETTLED_MARGIN_S, SPEED_BAND_MPS
from trirotor_sitl.paper.spec import (ACCEPT_PITCH_FACTOR_VS_PID, ACCEPT_RMS_H_M, ACCEPT_RMS_RAD, CLAIM1_T_S,
                                      CLAIM2_T_S, CLAIM4_ALPHA_TOL_DEG, CLAIM4_M_TOL_NM, CLAIM4_T_TOL_N,
                                      CLAIM_TIME_TOL, PRIMARY, inf_if_none)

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
                   _outcome(flags), "; ".join(ev) + ". Both use the same NDO; the design check attributes the margin to the "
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
            own = inf_if_none(ms[s]["ndo_pid"][k])
            best_c = min(NAMES, key=lambda c: inf_if_none(ms[s][c][k]))
            best = inf_if_none(ms[s][best_c][k])
            margin = max(WIN_REL_TOL * abs(own if math.isfinite(own) else best), WIN_ABS_TOL[k])
            beaten_by = [c for c in NAMES if c != "ndo_pid" and inf_if_none(ms[s][c][k]) < own - margin]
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


