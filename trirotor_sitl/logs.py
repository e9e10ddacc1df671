"""Readers for the truth log (simulator, ``truth.csv``) and the flight log (autopilot, ``flight.csv``), for the
demo, the SITL tests and the scripts. Both are CSV with a header row and ``# time_us text`` event lines."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def read_csv(path: Path) -> tuple[dict[str, np.ndarray], list[tuple[int, str]]]:
    """Columns by name (numeric where possible) and the '# time_us text' event lines."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    events, rows = [], []
    for ln in lines[1:]:
        if ln.startswith("#"):
            t, _, text = ln[2:].partition(" ")
            events.append((int(t), text))
        elif ln.count(",") == len(header) - 1:
            rows.append(ln.split(","))
    cols: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        vals = [r[i] for r in rows]
        try:
            cols[name] = np.array(vals, dtype=float)
        except ValueError:
            cols[name] = np.array(vals)
    return cols, events


def euler(qw, qx, qy, qz):
    roll = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx ** 2 + qy ** 2))
    pitch = np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1))
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy ** 2 + qz ** 2))
    return roll, pitch, yaw


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def hover_metrics(log_dir: Path, settle_s: float = 2.0, window_s: float = 10.0, alt_m: float = 1.0) -> dict:
    """Hover quality against truth over a window that starts ``settle_s`` after "takeoff complete".

    Returns the true altitude error mean and standard deviation [m], the horizontal drift (mean position of the
    window's last second against its first) and hold radius (largest distance from the window's mean position)
    [m], and the RMS attitude-estimate error per axis [deg] (estimate interpolated onto the truth times).
    """
    truth, _ = read_csv(Path(log_dir) / "truth.csv")
    est, events = read_csv(Path(log_dir) / "flight.csv")
    done = [t for t, text in events if "takeoff complete" in text]
    if not done:
        raise ValueError(f"no takeoff completed in {log_dir}; events: {events}")
    t0 = done[0] + round(settle_s * 1e6)
    t1 = t0 + round(window_s * 1e6)
    if truth["time_us"][-1] < t1:
        raise ValueError(f"{log_dir}: the run ends before the {window_s:g} s hover window does")
    w = (truth["time_us"] >= t0) & (truth["time_us"] <= t1)
    h = -truth["pos_d"][w]
    xy = np.stack([truth["pos_n"][w], truth["pos_e"][w]], axis=1)
    tt = truth["time_us"][w]
    drift = np.linalg.norm(xy[tt > t1 - 1_000_000].mean(axis=0) - xy[tt < t0 + 1_000_000].mean(axis=0))
    er, ep, ey = euler(est["q_w"], est["q_x"], est["q_y"], est["q_z"])
    tr, tp, ty = euler(truth["q_w"][w], truth["q_x"][w], truth["q_y"][w], truth["q_z"][w])
    att = [float(np.degrees(np.sqrt((wrap(np.interp(tt, est["time_us"], np.unwrap(e)) - t) ** 2).mean())))
           for e, t in ((er, tr), (ep, tp), (ey, ty))]
    return {"alt_mean_err_m": float(h.mean() - alt_m), "alt_std_m": float(h.std()), "drift_m": float(drift),
            "hold_radius_m": float(np.linalg.norm(xy - xy.mean(axis=0), axis=1).max()), "att_rms_deg": att}
