"""Metrics of docs/model.md §9.2 computed from a closed-loop :class:`~trirotor_sitl.closed_loop.Trace`.

Pure functions, no side effects: every metric is a vectorised numpy reduction over the trace arrays.

Conventions and the choices made where docs/model.md §9.2 leaves room (stated once here, repeated where they
matter):

* **Windows.** W_ss = [10, 30] s is the set of samples with 10 ≤ t ≤ 30 s (closed interval; with the 500 Hz
  trace of a 30 s run that is t = 10.000 … 29.998 s). Steady means η̄, h̄ are the sample means over W_ss.
* **Angle errors** η_r − η are wrapped to (−π, π] on every axis (only ψ can ever need it).
* **Altitude** h = −z_NED; its reference is ``trace.scenario.h_ref`` (1 m in the paper's scenario).
* **Settling time** of a signal s with band b around its steady mean s̄: the time stamp of the *last sample*
  with |s − s̄| > b, over the whole run (0 s when no sample ever exceeds the band). If that last exceedance
  lies within the final :data:`NEVER_SETTLED_MARGIN_S` = 1 s of the run (t_last ≥ t_end − 1 s, with t_end the
  last sample time) the signal is reported as never settled, ``None`` ("n/s" in the spec's tables).
  ts_att is the maximum over the three axes and is ``None`` if any axis is ``None``.
* **Integrals** (IAE) use the left-rectangle rule over the zero-order-hold samples: each sample's value is held
  for its own step Δt_k = t_{k+1} − t_k (the last sample is held for the previous step), so the integral covers
  [t_0, t_end + Δt] = [0, 30] s exactly for the paper's run and a constant c integrates to c·30 exactly.
* **Overshoots** follow the spec's formulas literally (no clipping is applied to OS_h, so it is negative when h
  never reaches h_ref); OS_th uses θ₀ = ``scenario.eta0[1]`` (0.4 rad) in place of the literal 0.4.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from trirotor_sitl.closed_loop import Trace

#: Steady-state window W_ss [s].
W_SS: tuple[float, float] = (10.0, 30.0)
#: Attitude settling band [rad] = 2 % of the largest initial attitude deviation (0.4 rad).
ATT_BAND_RAD: float = 0.008
#: Altitude settling band [m].
ALT_BAND_M: float = 0.02
#: Speed threshold for t_v [m/s].
SPEED_BAND_MPS: float = 0.05
#: An exceedance this close to the end of the run [s] means "never settled" (None).
NEVER_SETTLED_MARGIN_S: float = 1.0
#: Horizontal excursion is measured for t > this time [s].
XY_AFTER_S: float = 5.0

_AXES = ("phi", "theta", "psi")


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Wrap angles [rad] to (−π, π]."""
    w = np.mod(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def steady_mask(t: np.ndarray, window: tuple[float, float] = W_SS) -> np.ndarray:
    """Boolean mask of the samples with window[0] ≤ t ≤ window[1] [s]."""
    t = np.asarray(t, dtype=float)
    mask = (t >= window[0]) & (t <= window[1])
    if not mask.any():
        raise ValueError(f"no samples in the steady window {window} s (trace ends at {t[-1] if t.size else None} s)")
    return mask


def hold_steps(t: np.ndarray) -> np.ndarray:
    """Zero-order-hold duration [s] of each sample: t_{k+1} − t_k, the last one repeating the previous step."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return np.zeros_like(t)
    dt = np.diff(t)
    return np.append(dt, dt[-1])


def integral_abs(t: np.ndarray, e: np.ndarray) -> float:
    """∫|e| dt by the left-rectangle (ZOH) rule; ``e`` is (n,) or (n, k) and its columns are summed first."""
    e = np.abs(np.asarray(e, dtype=float))
    if e.ndim == 2:
        e = e.sum(axis=1)
    return float(np.sum(e * hold_steps(t)))


def rms(x: np.ndarray, axis: int | None = 0) -> np.ndarray | float:
    """Root mean square along ``axis`` (same unit as ``x``)."""
    return np.sqrt(np.mean(np.square(np.asarray(x, dtype=float)), axis=axis))


def settling_time(t: np.ndarray, dev: np.ndarray, band: float,
                  margin_s: float = NEVER_SETTLED_MARGIN_S) -> float | None:
    """Last time [s] at which |dev| > band, or ``None`` if that time is within ``margin_s`` of the end.

    ``dev`` is the deviation from the final value (same unit as ``band``). Returns ``float(t[0])`` when the
    signal never leaves the band.
    """
    t = np.asarray(t, dtype=float)
    out = np.abs(np.asarray(dev, dtype=float)) > band
    idx = np.flatnonzero(out)
    if idx.size == 0:
        return float(t[0])
    t_last = float(t[idx[-1]])
    if t_last >= float(t[-1]) - margin_s:
        return None
    return t_last


def _max_or_none(values: list[float | None]) -> float | None:
    """Max of settling times, ``None`` if any is ``None``."""
    if any(v is None for v in values):
        return None
    return float(max(values))  # type: ignore[type-var]


def altitude(trace: Trace) -> np.ndarray:
    """h = −z_NED [m]."""
    return -np.asarray(trace.pos_ned, dtype=float)[:, 2]


def attitude_error(trace: Trace) -> np.ndarray:
    """η_r − η [rad], (n, 3), wrapped to (−π, π]."""
    return wrap_pi(np.asarray(trace.eta_ref, dtype=float) - np.asarray(trace.eta, dtype=float))


def compute_metrics(trace: Trace) -> dict[str, Any]:
    """All docs/model.md §9.2 metrics of one run, as a flat dict of floats (``None`` = never settled).

    Keys and units:

    * ``rms_e_phi``, ``rms_e_theta``, ``rms_e_psi`` [rad]: RMS of wrap(η_r − η) over W_ss.
    * ``rms_h`` [m]: RMS of h_ref − h over W_ss.
    * ``ts_phi``, ``ts_th``, ``ts_psi``, ``ts_att`` [s]: 2 % settling, band 0.008 rad around η̄ (module docstring).
    * ``ts_h`` [s]: settling of h, band 0.02 m around h̄ (the steady mean, "the same definition" as attitude).
    * ``os_th_pct`` [%]: max(0, −min(θ − θ̄)) / (θ₀ − θ̄) · 100 over the whole run.
    * ``os_h_pct`` [%]: (max h − h_ref) / h_ref · 100 (= (max h − 1)·100 for h_ref = 1 m), not clipped.
    * ``amp_deg`` [deg]: max over axes of (max η_i − min η_i)/2 over W_ss.
    * ``iae_att`` [rad s]: ∫ Σ_i |η_r,i − η_i| dt over the whole run. ``iae_h`` [m s]: ∫ |h_ref − h| dt.
    * ``peak_omega`` [rad/s]: max rotor_cmd. ``peak_alpha_deg`` [deg]: max |tilt_cmd|.
    * ``sat_pct`` [%]: percentage of control steps in which the allocation saturated.
    * ``t_v`` [s]: last time |v| (3-D NED speed) > 0.05 m/s, ``None`` within the last 1 s (same rule as ts).
    * ``max_xy`` [m]: max √(x² + y²) for t > 5 s.
    * ``mean_roll``, ``mean_pitch``, ``mean_yaw`` [rad]: η̄ over W_ss; ``trim_roll`` [rad]: the controller's φ*.
    * ``mean_thrust`` [N], ``mean_mx``, ``mean_my``, ``mean_mz`` [N m], ``mean_alpha_deg`` [deg]: achieved T, M
      and commanded tilt averaged over W_ss (the "u → (2, 0, 0, 0)" claim).
    * ``wall_s`` [s]: wall time of the closed loop itself, from the trace.
    """
    t = np.asarray(trace.t, dtype=float)
    eta = np.asarray(trace.eta, dtype=float)
    ss = steady_mask(t)
    e_att = attitude_error(trace)
    h = altitude(trace)
    h_ref = float(trace.scenario.h_ref)
    e_h = h_ref - h

    rms_att = rms(e_att[ss])
    eta_bar = eta[ss].mean(axis=0)
    ts_axes = [settling_time(t, eta[:, i] - eta_bar[i], ATT_BAND_RAD) for i in range(3)]
    h_bar = float(h[ss].mean())

    theta0 = float(trace.scenario.eta0[1])
    th_dev = eta[:, 1] - eta_bar[1]
    os_th = max(0.0, -float(th_dev.min())) / (theta0 - eta_bar[1]) * 100.0 if theta0 != eta_bar[1] else math.nan

    amp = np.degrees(0.5 * (eta[ss].max(axis=0) - eta[ss].min(axis=0)))
    speed = np.linalg.norm(np.asarray(trace.vel_ned, dtype=float), axis=1)
    pos = np.asarray(trace.pos_ned, dtype=float)
    after = t > XY_AFTER_S
    xy = np.hypot(pos[after, 0], pos[after, 1])
    moment_ss = np.asarray(trace.moment, dtype=float)[ss].mean(axis=0)
    tilt = np.asarray(trace.tilt_cmd, dtype=float)
    sat = np.asarray(trace.saturated, dtype=bool)

    return {
        "rms_e_phi": float(rms_att[0]),
        "rms_e_theta": float(rms_att[1]),
        "rms_e_psi": float(rms_att[2]),
        "rms_h": float(rms(e_h[ss], axis=None)),
        "ts_phi": ts_axes[0],
        "ts_th": ts_axes[1],
        "ts_psi": ts_axes[2],
        "ts_att": _max_or_none(ts_axes),
        "ts_h": settling_time(t, h - h_bar, ALT_BAND_M),
        "os_th_pct": float(os_th),
        "os_h_pct": float((h.max() - h_ref) / h_ref * 100.0),
        "amp_deg": float(amp.max()),
        "iae_att": integral_abs(t, e_att),
        "iae_h": integral_abs(t, e_h),
        "peak_omega": float(np.max(trace.rotor_cmd)),
        "peak_alpha_deg": float(np.degrees(np.max(np.abs(tilt)))),
        "sat_pct": float(sat.mean() * 100.0) if sat.size else 0.0,
        "t_v": settling_time(t, speed, SPEED_BAND_MPS),
        "max_xy": float(xy.max()) if xy.size else 0.0,
        "mean_roll": float(eta_bar[0]),
        "mean_pitch": float(eta_bar[1]),
        "mean_yaw": float(eta_bar[2]),
        "trim_roll": float(trace.trim_roll),
        "mean_thrust": float(np.asarray(trace.thrust, dtype=float)[ss].mean()),
        "mean_mx": float(moment_ss[0]),
        "mean_my": float(moment_ss[1]),
        "mean_mz": float(moment_ss[2]),
        "mean_alpha_deg": float(np.degrees(tilt[ss].mean())),
        "wall_s": float(trace.wall_s),
    }


def ndo_check(trace: Trace) -> dict[str, Any]:
    """The observer check (docs/model.md §9.2, "NDO check") over W_ss: d̂ against the true E J⁻¹ d_τ, per axis
    (rad/s²).

    Keys ``corr_<axis>`` (Pearson correlation, NaN when either signal is constant, e.g. no disturbance),
    ``rms_err_<axis>`` = RMS(d̂ − d_true) [rad/s²] and ``rms_d_<axis>`` = RMS(d_true) [rad/s²], for
    axis in phi, theta, psi.
    """
    ss = steady_mask(trace.t)
    d_hat = np.asarray(trace.d_hat, dtype=float)[ss]
    d_true = np.asarray(trace.d_true, dtype=float)[ss]
    a = d_hat - d_hat.mean(axis=0)
    b = d_true - d_true.mean(axis=0)
    den = np.sqrt(np.sum(a * a, axis=0) * np.sum(b * b, axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.where(den > 0.0, np.sum(a * b, axis=0) / np.where(den > 0.0, den, 1.0), np.nan)
    rms_err = rms(d_hat - d_true)
    rms_d = rms(d_true)
    out: dict[str, Any] = {}
    for i, ax in enumerate(_AXES):
        out[f"corr_{ax}"] = float(corr[i])
        out[f"rms_err_{ax}"] = float(rms_err[i])
        out[f"rms_d_{ax}"] = float(rms_d[i])
    return out


__all__ = ["W_SS", "ATT_BAND_RAD", "ALT_BAND_M", "SPEED_BAND_MPS", "NEVER_SETTLED_MARGIN_S", "XY_AFTER_S",
           "wrap_pi", "steady_mask", "hold_steps", "integral_abs", "rms", "settling_time", "altitude",
           "attitude_error", "compute_metrics", "ndo_check"]
