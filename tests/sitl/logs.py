"""Readers for the truth log (simulator) and the flight log (autopilot), for SITL tests and plots."""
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
