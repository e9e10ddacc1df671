"""Flown track against a plan: cross-track error along straight legs, closest approach to waypoints, speed on the
legs. Horizontal, local north/east [m] around home (the truth log's frame). For tests, benchmarks and plots."""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

Point = tuple[float, float]


class LegStats(NamedTuple):
    start: Point
    end: Point
    cross_track_rms_m: float  # [m] over the leg's middle part (its ends excluded by ``end_margin_m``)
    cross_track_max_m: float  # [m]
    speed_mean_m_s: float  # [m/s] horizontal ground speed over the same part
    samples: int


def cross_track(track_ne: np.ndarray, a: Point, b: Point) -> tuple[np.ndarray, np.ndarray]:
    """(signed cross-track distance [m], along-track distance from a [m]) of every track point to the line a→b."""
    d = np.array([b[0] - a[0], b[1] - a[1]], dtype=float)
    length = float(np.hypot(*d))
    u = d / length
    rel = track_ne - np.array(a, dtype=float)
    along = rel @ u
    across = rel[:, 0] * u[1] - rel[:, 1] * u[0]
    return across, along


def leg_stats(track_ne: np.ndarray, vel_ne: np.ndarray, legs: Sequence[tuple[Point, Point]],
              end_margin_m: float = 2.0, corridor_m: float = 5.0) -> list[LegStats]:
    """Per leg: the track points within the leg's length (minus ``end_margin_m`` at each end) and within
    ``corridor_m`` of its line (so the other legs' points are not counted)."""
    out = []
    for a, b in legs:
        across, along = cross_track(track_ne, a, b)
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        on = (along > end_margin_m) & (along < length - end_margin_m) & (np.abs(across) < corridor_m)
        x = np.abs(across[on])
        v = np.hypot(vel_ne[on, 0], vel_ne[on, 1]) if len(vel_ne) else np.zeros(0)
        out.append(LegStats(a, b, float(np.sqrt((x ** 2).mean())) if len(x) else math.nan,
                            float(x.max()) if len(x) else math.nan, float(v.mean()) if len(v) else math.nan,
                            int(on.sum())))
    return out


def closest_approach(track_ne: np.ndarray, point: Point) -> float:
    """[m] the nearest the track came to a point horizontally."""
    return float(np.hypot(track_ne[:, 0] - point[0], track_ne[:, 1] - point[1]).min())


def overall(stats: Sequence[LegStats]) -> tuple[float, float]:
    """(cross-track RMS over all legs' samples, max) [m]."""
    n = sum(s.samples for s in stats)
    if n == 0:
        return math.nan, math.nan
    ms = sum(s.cross_track_rms_m ** 2 * s.samples for s in stats if s.samples) / n
    return math.sqrt(ms), max(s.cross_track_max_m for s in stats if s.samples)
