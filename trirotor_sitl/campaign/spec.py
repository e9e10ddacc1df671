"""A campaign spec (JSON or TOML) → the list of runs, validated before anything starts. No I/O but reading the
spec (``load_spec``) and its mission file. docs/testing.md §Campaigns describes the format; in short::

    name = "wind-sweep"
    mode = "sitl"                  # two-process lockstep flights, or "inprocess" (control-only, no sockets)
    seeds = { first = 1, count = 5 }   # or a list [1, 2, 3]
    [flight]                        # the scripted flight: auto-takeoff, hover, land (simulated seconds)
    takeoff_alt_m = 1.0
    hover_s = 10.0
    # or a mission: mission = "square.plan" (a QGroundControl plan, relative to the spec), duration_s = 90
    [fixed]                         # factor values every run shares
    gust_m_s = 0.5
    [grid]                          # every combination of these
    wind_n_m_s = [0.0, 2.0, 4.0]
    controller = ["ndo_pid", "pid"]
    [random]                        # and/or Monte Carlo: n samples, uniform within [lo, hi]
    n = 10
    seed = 1
    mass_scale = [0.9, 1.1]

Each run is one grid point × one random sample × one seed; its id is stable (the factor values and the seed),
so a resumed campaign recognises the runs it already has.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

MAX_RUNS = 100_000  # a bigger campaign is almost certainly a typo (10 factors × 10 values = 10^10)
MODES = ("sitl", "inprocess")
DISTURBANCES = ("off", "torque", "accel")
TOP_KEYS = {"name", "mode", "seeds", "flight", "fixed", "grid", "random"}
FLIGHT_KEYS = {"takeoff_alt_m": (0.3, 50.0), "hover_s": (1.0, 3600.0), "duration_s": (5.0, 36000.0)}
MISSION_SPEED_M_S = 5.0  # [m/s] MPC_XY_CRUISE's default, for the estimated length of a mission flight
# numeric factors: (lowest, highest) allowed; strings are checked by _check_text
NUMERIC = {"wind_n_m_s": (-20.0, 20.0), "wind_e_m_s": (-20.0, 20.0), "gust_m_s": (0.0, 10.0),
           "mass_scale": (0.5, 2.0), "inertia_scale": (0.5, 2.0), "noise_scale": (0.0, 20.0)}
TEXT = {"disturbance", "controller", "fault", "airframe"}
DEFAULTS: dict[str, Any] = {"wind_n_m_s": 0.0, "wind_e_m_s": 0.0, "gust_m_s": 0.0, "mass_scale": 1.0,
                            "inertia_scale": 1.0, "noise_scale": 1.0, "disturbance": "off", "controller": "ndo_pid",
                            "fault": "", "airframe": "table1"}


class SpecError(ValueError):
    """A spec that cannot run; the message names the field."""


@dataclass(frozen=True)
class Run:
    """One flight of the campaign: its factors (every key of DEFAULTS), seed, and the flight script."""

    run_id: str
    seed: int
    factors: dict[str, Any]
    flight: dict[str, Any]  # takeoff_alt_m, hover_s [s]; or mission (a .plan path), mission_sha1, duration_s [s]
    mode: str


@dataclass
class Campaign:
    name: str
    mode: str
    runs: list[Run] = field(default_factory=list)
    varied: list[str] = field(default_factory=list)  # the factors that differ between runs (for the summary)


def load_spec(path: Path) -> dict:
    """The spec file as a dict (TOML for .toml, else JSON); SpecError for a file that does not parse."""
    text = Path(path).read_text()
    try:
        if str(path).endswith(".toml"):
            import tomllib
            return tomllib.loads(text)
        return json.loads(text)
    except ValueError as e:
        raise SpecError(f"{path}: not valid {'TOML' if str(path).endswith('.toml') else 'JSON'}: {e}") from None


def _check_value(where: str, key: str, v: Any) -> Any:
    if key in NUMERIC:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SpecError(f"{where}.{key}: {v!r} is not a finite number")
        lo, hi = NUMERIC[key]
        if not lo <= v <= hi:
            raise SpecError(f"{where}.{key}: {v:g} outside [{lo:g}, {hi:g}]")
        return float(v)
    if key in TEXT:
        if not isinstance(v, str):
            raise SpecError(f"{where}.{key}: {v!r} is not a string")
        _check_text(f"{where}.{key}", key, v)
        return v
    raise SpecError(f"{where}: unknown factor {key!r} (known: {', '.join(sorted(DEFAULTS))})")


def _check_text(where: str, key: str, v: str) -> None:
    if key == "disturbance" and v not in DISTURBANCES:
        raise SpecError(f"{where}: {v!r} is not one of {', '.join(DISTURBANCES)}")
    if key == "controller":
        from autopilot.control.registry import NAMES
        if v not in NAMES:
            raise SpecError(f"{where}: no controller {v!r} (registered: {', '.join(NAMES)})")
    if key == "airframe":
        from simulator.airframe import ConfigError, by_name
        try:
            by_name(v)
        except ConfigError as e:
            raise SpecError(f"{where}: {e}") from None
    if key == "fault" and v:
        from simulator.faults import parse_fault_spec
        try:
            parse_fault_spec(v)
        except ValueError as e:
            raise SpecError(f"{where}: {e}") from None


def _seeds(v: Any) -> list[int]:
    if isinstance(v, dict):
        unknown = set(v) - {"first", "count"}
        if unknown:
            raise SpecError(f"seeds: unknown keys {sorted(unknown)} (first, count)")
        first, count = v.get("first", 0), v.get("count", 1)
        if not isinstance(first, int) or isinstance(first, bool) or first < 0:
            raise SpecError(f"seeds.first: {first!r} must be an integer >= 0")
        if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= MAX_RUNS:
            raise SpecError(f"seeds.count: {count!r} must be an integer in [1, {MAX_RUNS}]")
        return list(range(first, first + count))
    if isinstance(v, list) and v and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v):
        if len(set(v)) != len(v):
            raise SpecError("seeds: a seed is listed twice")
        return list(v)
    raise SpecError(f"seeds: {v!r} must be a non-empty list of integers >= 0 or {{first, count}}")


def _run_id(seed: int, factors: dict[str, Any]) -> str:
    key = json.dumps({"seed": seed, **factors}, sort_keys=True)
    return hashlib.sha1(key.encode()).hexdigest()[:12]


def _mission_flight(path: Any, fl: dict, base_dir: Path | None) -> dict[str, Any]:
    """flight.mission: the plan file (relative to the spec's folder) read and checked now, its flight length
    ``duration_s`` given or estimated (takeoff, the legs at MISSION_SPEED_M_S with half again for the turns, the
    way home and the landing)."""
    from autopilot.core.geo import FlatEarth
    from autopilot.navigation.qgc_plan import PlanFileError, parse_plan, plan_waypoints
    if not isinstance(path, str) or not path:
        raise SpecError(f"flight.mission: {path!r} must be the path of a QGroundControl .plan file")
    wrong = {"takeoff_alt_m", "hover_s"} & set(fl)
    if wrong:
        raise SpecError(f"flight: {', '.join(sorted(wrong))} do not apply to a mission flight (the plan says)")
    f = Path(path)
    if not f.is_absolute() and base_dir is not None:
        f = base_dir / f
    try:
        text = f.read_text()
        items = parse_plan(text)[0]
    except (OSError, UnicodeDecodeError, PlanFileError) as e:
        raise SpecError(f"flight.mission: {f}: {e}") from None
    wps = plan_waypoints(items)
    if not wps:
        raise SpecError(f"flight.mission: {f} has no positional mission item")
    fe = FlatEarth(wps[0][0], wps[0][1])
    ne = [fe.to_ne(lat, lon) for lat, lon, *_ in wps]
    length = sum(math.dist(a, b) for a, b in zip(ne, ne[1:])) + max(math.hypot(*p) for p in ne)
    top = max(w[2] for w in wps)
    start_s, climb_s, legs_s = 10.0, 2.0 * top, 1.5 * length / MISSION_SPEED_M_S  # to healthy; climb 2 s/m
    turns_s, descent_s, land_s = 2.0 * len(wps), 1.5 * top, 10.0  # 2 s a waypoint; descent 1.5 s/m; landing
    estimate = start_s + climb_s + legs_s + turns_s + descent_s + land_s
    return {"mission": str(f.resolve()), "mission_sha1": hashlib.sha1(text.encode()).hexdigest()[:12],
            "duration_s": round(estimate, 1)}


def build(spec: dict, base_dir: Path | None = None) -> Campaign:
    """Validate ``spec`` and expand it into runs; SpecError (naming the field) for anything wrong. ``base_dir``:
    the folder a relative ``flight.mission`` path is taken from (the spec file's)."""
    if not isinstance(spec, dict):
        raise SpecError("the spec must be a table / object")
    unknown = set(spec) - TOP_KEYS
    if unknown:
        raise SpecError(f"unknown keys {sorted(unknown)} (known: {', '.join(sorted(TOP_KEYS))})")
    name = spec.get("name", "campaign")
    if not isinstance(name, str) or not name or "/" in name:
        raise SpecError(f"name: {name!r} must be a non-empty string without '/'")
    mode = spec.get("mode", "sitl")
    if mode not in MODES:
        raise SpecError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
    flight: dict[str, Any] = {"takeoff_alt_m": 1.0, "hover_s": 10.0}
    fl = dict(spec.get("flight", {})) if isinstance(spec.get("flight", {}), dict) else None
    if fl is None:
        raise SpecError("flight: must be a table")
    if "mission" in fl:
        flight = _mission_flight(fl.pop("mission"), fl, base_dir)
    elif "duration_s" in fl:
        raise SpecError("flight.duration_s: only for a mission flight (a hover's length is takeoff + hover_s)")
    for k, v in fl.items():
        if k not in FLIGHT_KEYS:
            raise SpecError(f"flight: unknown key {k!r} (known: {', '.join(FLIGHT_KEYS)})")
        lo, hi = FLIGHT_KEYS[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            raise SpecError(f"flight.{k}: {v!r} must be a number in [{lo:g}, {hi:g}]")
        flight[k] = float(v)
    seeds = _seeds(spec.get("seeds", [0]))
    fixed = {k: _check_value("fixed", k, v) for k, v in (spec.get("fixed") or {}).items()}
    grid_in = spec.get("grid") or {}
    if not isinstance(grid_in, dict):
        raise SpecError("grid: must be a table of factor = [values]")
    grid: dict[str, list] = {}
    for k, vs in grid_in.items():
        if not isinstance(vs, list) or not vs:
            raise SpecError(f"grid.{k}: must be a non-empty list of values")
        grid[k] = [_check_value("grid", k, v) for v in vs]
    rnd = dict(spec.get("random") or {})
    n = rnd.pop("n", 0)
    rseed = rnd.pop("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_RUNS:
        raise SpecError(f"random.n: {n!r} must be an integer in [0, {MAX_RUNS}]")
    if isinstance(rseed, bool) or not isinstance(rseed, int) or rseed < 0:
        raise SpecError(f"random.seed: {rseed!r} must be an integer >= 0")
    ranges: dict[str, tuple[float, float]] = {}
    for k, r in rnd.items():
        if k not in NUMERIC:
            raise SpecError(f"random.{k}: only numeric factors can be sampled ({', '.join(sorted(NUMERIC))})")
        if not isinstance(r, list) or len(r) != 2:
            raise SpecError(f"random.{k}: must be [low, high]")
        lo, hi = (_check_value("random", k, v) for v in r)
        if lo > hi:
            raise SpecError(f"random.{k}: low {lo:g} is above high {hi:g}")
        ranges[k] = (lo, hi)
    if ranges and n == 0:
        raise SpecError("random: ranges given but n = 0")
    both = (set(fixed) & set(grid)) | (set(fixed) & set(ranges)) | (set(grid) & set(ranges))
    if both:
        raise SpecError(f"factors {sorted(both)} are given in more than one of fixed, grid, random")
    points = math.prod(len(v) for v in grid.values()) if grid else 1
    total = points * max(n, 1) * len(seeds)
    if total > MAX_RUNS:
        raise SpecError(f"{total:.3g} runs (grid {points} × random {max(n, 1)} × seeds {len(seeds)}) is above "
                        f"{MAX_RUNS}: split the campaign")
    import numpy as np
    rng = np.random.default_rng(rseed)
    samples = [{k: float(rng.uniform(lo, hi)) for k, (lo, hi) in ranges.items()} for _ in range(max(n, 1))]
    camp = Campaign(name, mode, varied=sorted(set(grid) | set(ranges) | ({"seed"} if len(seeds) > 1 else set())))
    for combo in itertools.product(*grid.values()) if grid else [()]:
        for sample in samples:
            for seed in seeds:
                factors = {**DEFAULTS, **fixed, **dict(zip(grid, combo)), **sample}
                camp.runs.append(Run(_run_id(seed, {**factors, **flight, "mode": mode}), seed, factors,
                                     dict(flight), mode))
    return camp
