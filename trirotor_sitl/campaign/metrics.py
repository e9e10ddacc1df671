"""Per-run metrics of a scripted hover flight, against truth. Pure: arrays in, numbers out.

* ``ok``: the takeoff completed, the vehicle ended landed and disarmed, nothing crashed, no failsafe;
* ``settle_s``: from the takeoff (the mode's start) to the first true altitude within 5 cm of the target;
* ``alt_rms_m`` / ``alt_max_err_m``: true altitude error over the hover (1 s after "takeoff complete" to the
  land command); ``hold_radius_m``: the largest horizontal distance from the hover's mean position; ``drift_m``:
  mean position of the hover's last second against its first;
* ``max_tilt_deg``: the true tilt's maximum while armed; ``saturation``: the share of armed control steps with a
  saturated allocation; ``failsafes``: failsafe events, ``crashed``: the plant's crash flag.

A mission flight (:func:`evaluate_mission`) has instead: ``ok`` when every waypoint was passed within its
acceptance radius (the item's param2, else NAV_ACC_RAD's default of 10 m: inside it the vehicle turns for the next
leg, as PX4 does) and the vehicle ended landed and disarmed, with no crash and no failsafe; ``xt_rms_m`` /
``xt_max_m``: the true cross-track error on the legs between waypoints (``trirotor_sitl/track.py``, each leg's
ends excluded over the acceptance radius); ``mission_s``: from the mission's start to the disarm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SETTLE_M = 0.05  # [m] the altitude band that counts as "reached"
NAV_ACC_RAD_M = 10.0  # [m] PX4's default waypoint acceptance radius (NAV_ACC_RAD), where an item sets none
HOVER_START_S = 1.0  # [s] after "takeoff complete"


@dataclass(frozen=True)
class Trace:
    """What a run leaves: truth samples (time [µs], position NED [m], attitude [w, x, y, z], crash and arming
    flags), the autopilot's events (time [µs], text) and the saturated share of its armed control steps."""

    t_us: np.ndarray
    pos_ned: np.ndarray  # (n, 3)
    q_ned_frd: np.ndarray  # (n, 4)
    crashed: np.ndarray
    armed: np.ndarray
    events: list[tuple[int, str]]
    saturation: float
    mode_t_us: np.ndarray  # the autopilot's mode (Mode.value) at these times [µs]
    mode: np.ndarray


def _first(events: list[tuple[int, str]], needle: str) -> int | None:
    return next((t for t, text in events if needle in text), None)


def _first_mode(tr: Trace, mode: str, after_us: float = -math.inf) -> int | None:
    i = np.flatnonzero((tr.mode == mode) & (tr.mode_t_us >= after_us))
    return int(tr.mode_t_us[i[0]]) if len(i) else None


def evaluate(tr: Trace, alt_m: float) -> dict:
    """The metrics of the module docstring; NaN where the flight did not get that far."""
    nan = math.nan
    t = tr.t_us
    h = -tr.pos_ned[:, 2]
    q = tr.q_ned_frd
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    t_cmd = _first_mode(tr, "takeoff")
    t_done = _first(tr.events, "takeoff complete")
    t_land = _first_mode(tr, "land", t_done) if t_done is not None else None
    failsafes = [text for _, text in tr.events if text.startswith("failsafe:")]
    out = {"settle_s": nan, "alt_rms_m": nan, "alt_max_err_m": nan, "hold_radius_m": nan, "drift_m": nan,
           "max_tilt_deg": float(tilt[tr.armed].max()) if tr.armed.any() else nan,
           "saturation": tr.saturation, "failsafes": len(failsafes),
           "first_failsafe": failsafes[0] if failsafes else "",
           "crashed": bool(tr.crashed.any())}
    if t_cmd is not None:
        reached = np.flatnonzero((t >= t_cmd) & (np.abs(h - alt_m) <= SETTLE_M))
        if len(reached):
            out["settle_s"] = float((t[reached[0]] - t_cmd) * 1e-6)
    if t_done is not None:
        end = t_land if t_land is not None else t[-1]
        w = (t >= t_done + HOVER_START_S * 1e6) & (t <= end)
        if w.sum() >= 2:
            e = h[w] - alt_m
            xy = tr.pos_ned[w, :2]
            tw = t[w]
            out["alt_rms_m"] = float(np.sqrt(np.mean(e ** 2)))
            out["alt_max_err_m"] = float(np.abs(e).max())
            out["hold_radius_m"] = float(np.linalg.norm(xy - xy.mean(axis=0), axis=1).max())
            first, last = xy[tw <= tw[0] + 1e6], xy[tw >= tw[-1] - 1e6]
            out["drift_m"] = float(np.linalg.norm(last.mean(axis=0) - first.mean(axis=0)))
    landed = bool(len(t)) and not tr.armed[-1] and h[-1] < 0.2
    out["ok"] = bool(t_done is not None and landed and not out["crashed"] and not failsafes)
    out["status"] = "ok" if out["ok"] else "failed"
    if not out["ok"]:
        why = ("crashed" if out["crashed"] else f"failsafe ({failsafes[0]})" if failsafes else
               "no takeoff completed" if t_done is None else "not landed and disarmed at the end")
        out["error"] = why
    return out


def evaluate_mission(tr: Trace, waypoints: list[tuple[float, float, float]]) -> dict:
    """A mission flight against its plan's waypoints (north [m], east [m] of home, acceptance radius [m]; in plan
    order); NaN where the flight did not get that far."""
    from trirotor_sitl.track import closest_approach, leg_stats, overall
    nan = math.nan
    t = tr.t_us
    h = -tr.pos_ned[:, 2]
    q = tr.q_ned_frd
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    failsafes = [text for _, text in tr.events if text.startswith("failsafe:")]
    out = {"settle_s": nan, "alt_rms_m": nan, "alt_max_err_m": nan, "hold_radius_m": nan, "drift_m": nan,
           "xt_rms_m": nan, "xt_max_m": nan, "mission_s": nan,
           "max_tilt_deg": float(tilt[tr.armed].max()) if tr.armed.any() else nan,
           "saturation": tr.saturation, "failsafes": len(failsafes),
           "first_failsafe": failsafes[0] if failsafes else "", "crashed": bool(tr.crashed.any())}
    t_start = _first_mode(tr, "mission")
    missed = len(waypoints)
    if t_start is not None:
        fly = (t >= t_start) & tr.armed
        ne = tr.pos_ned[fly, :2]
        if len(ne) >= 2:
            dt_s = np.maximum(np.gradient(t[fly] * 1e-6), 1e-6)
            vel = np.gradient(ne, axis=0) / dt_s[:, None]
            stats = []
            for (an, ae, ar), (bn, be, br) in zip(waypoints, waypoints[1:]):
                margin = max(ar, br)
                if math.dist((an, ae), (bn, be)) > 2.0 * margin:
                    stats += leg_stats(ne, vel, [((an, ae), (bn, be))], end_margin_m=margin)
            out["xt_rms_m"], out["xt_max_m"] = overall(stats)
            missed = sum(closest_approach(ne, (n, e)) > r for n, e, r in waypoints)
            off = np.flatnonzero((t >= t_start) & ~tr.armed)
            if len(off):
                out["mission_s"] = float((t[off[0]] - t_start) * 1e-6)
    landed = bool(len(t)) and not tr.armed[-1] and h[-1] < 0.2
    out["ok"] = bool(t_start is not None and missed == 0 and landed and not out["crashed"] and not failsafes)
    out["status"] = "ok" if out["ok"] else "failed"
    if not out["ok"]:
        out["error"] = ("crashed" if out["crashed"] else f"failsafe ({failsafes[0]})" if failsafes else
                        "the mission never started" if t_start is None else
                        f"{missed} waypoint(s) not passed within their acceptance radius" if missed else
                        "not landed and disarmed at the end")
    return out
