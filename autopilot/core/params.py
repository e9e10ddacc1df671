"""Parameters: declared once (name ≤ 16 chars, default, min, max, unit, description), validated on set,
persisted to a JSON file, served over the MAVLink parameter protocol. A name is never reused or renamed.

Pure: persistence is the I/O shell's (``autopilot/storage/paramfile.py``), which listens to changes.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable

log = logging.getLogger(__name__)

REAL32, INT32 = "REAL32", "INT32"


@dataclass(frozen=True, slots=True)
class ParamDef:
    name: str  # ≤ 16 characters, UPPER_SNAKE with a module prefix
    default: float
    min: float
    max: float
    unit: str
    description: str
    type: str = REAL32  # REAL32 or INT32 (MAVLink param_type 9 or 6)
    in_flight: bool = True  # may be changed while armed

    def __post_init__(self) -> None:
        if not (1 <= len(self.name) <= 16) or not self.name.replace("_", "").isalnum() or self.name.upper() != self.name:
            raise ValueError(f"parameter name {self.name!r} must be 1..16 upper-case letters, digits or _")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")
        if self.type not in (REAL32, INT32):
            raise ValueError(f"{self.name}: type {self.type!r} must be REAL32 or INT32")


class ParamError(ValueError):
    """A refused parameter change; the message says why."""


class ParamStore:
    """Values of a fixed, ordered set of declared parameters."""

    def __init__(self, defs: list[ParamDef]) -> None:
        names = [d.name for d in defs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"parameters declared twice: {sorted(dup)}")
        self.defs = {d.name: d for d in defs}
        self.order = names
        self.values = {d.name: float(d.default) for d in defs}
        self._listeners: list[Callable[[str, float], None]] = []

    def __len__(self) -> int:
        return len(self.order)

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def index(self, name: str) -> int:
        return self.order.index(name)

    def on_change(self, fn: Callable[[str, float], None]) -> None:
        self._listeners.append(fn)

    def check(self, name: str, value: float, armed: bool = False) -> float:
        """The value that a set would store, or ParamError with the reason."""
        d = self.defs.get(name)
        if d is None:
            raise ParamError(f"unknown parameter {name!r}")
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParamError(f"{name}: {value!r} is not a finite number")
        if d.type == INT32 and value != int(value):
            raise ParamError(f"{name}: {value} is not an integer")
        if not d.min <= value <= d.max:
            raise ParamError(f"{name}: {value:g} outside [{d.min:g}, {d.max:g}] {d.unit}".rstrip())
        if armed and not d.in_flight:
            raise ParamError(f"{name}: cannot be changed while armed")
        return float(value)

    def set(self, name: str, value: float, armed: bool = False) -> float:
        v = self.check(name, value, armed)
        if v != self.values[name]:
            self.values[name] = v
            for fn in self._listeners:
                fn(name, v)
        return v

    def load_values(self, data: dict, source: str) -> tuple[dict[str, float], list[str]]:
        """Take stored values (a name → value mapping read by the caller): (the values taken, the problems).
        Unknown names and invalid values are skipped and reported, never fatal. No listener is told (start-up)."""
        taken: dict[str, float] = {}
        problems: list[str] = []
        for name, v in data.items():
            try:
                taken[name] = self.values[name] = self.check(name, v)
            except ParamError as e:
                problems.append(f"{source}: {e}; default kept")
        return taken, problems
