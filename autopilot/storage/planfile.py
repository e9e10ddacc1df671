"""Plan persistence (I/O shell): the mission, fence and rally plans survive an autopilot restart.

One JSON file per plan type in a directory (``mission.json``, ``fence.json``, ``rally.json``), holding the items
field by field exactly as uploaded. Written atomically (a temp file, fsync, rename), so a crash leaves the old file
or the new one, never a torn one. A missing file is an empty plan; an unreadable one is reported and loaded as an
empty plan: a bad file never stops the vehicle. Whether the vehicle can fly a stored plan is not this file's
question: the vehicle validates it when the plan is committed, as it validates an upload.

Floats are JSON numbers (Python's repr, which round-trips a double exactly); NaN and the infinities, which JSON
has no number for, are the strings "NaN", "Infinity" and "-Infinity", and a NaN whose float32 bit pattern is not
the default quiet NaN is kept as "NaN:0x…" so that a download after a restart is bit for bit the upload.
"""
from __future__ import annotations

import json
import logging
import math
import os
import struct
from pathlib import Path

from autopilot.core.topics import MissionItem, Plan
from autopilot.navigation.plan import MAX_ITEMS, TYPE_NAMES, make_plan

log = logging.getLogger(__name__)
FORMAT = 1  # file format version
_FLOATS = ("param1", "param2", "param3", "param4", "z")
_QUIET_NAN_BITS = 0x7FC00000  # float32 quiet NaN, what MAVSDK and C's NAN send


def _f32_bits(v: float) -> int:
    return struct.unpack("<I", struct.pack("<f", v))[0]


def _encode_float(v: float):
    if math.isfinite(v):
        return v
    if math.isinf(v):
        return "Infinity" if v > 0 else "-Infinity"
    bits = _f32_bits(v)
    return "NaN" if bits == _QUIET_NAN_BITS else f"NaN:0x{bits:08x}"


def _decode_float(v) -> float:
    if isinstance(v, bool):
        raise ValueError(f"{v!r} is not a number")
    if isinstance(v, (int, float)):
        return float(v)
    if v in ("NaN", "Infinity", "-Infinity"):
        return float(v.replace("Infinity", "inf"))
    if isinstance(v, str) and v.startswith("NaN:0x"):
        return struct.unpack("<f", struct.pack("<I", int(v[6:], 16)))[0]
    raise ValueError(f"{v!r} is not a number")


def _encode_item(it: MissionItem) -> dict:
    return {k: (_encode_float(v) if k in _FLOATS else v) for k, v in it._asdict().items()}


def _decode_item(d: dict) -> MissionItem:
    if not isinstance(d, dict) or set(d) != set(MissionItem._fields):
        raise ValueError("an item must have exactly the fields " + ", ".join(MissionItem._fields))
    values = {}
    for k in MissionItem._fields:
        if k in _FLOATS:
            values[k] = _decode_float(d[k])
        elif isinstance(d[k], int) and not isinstance(d[k], bool):
            values[k] = d[k]
        else:
            raise ValueError(f"{k} {d[k]!r} is not an integer")
    return MissionItem(**values)


class PlanFile:
    """Loads and saves the plans of every type in ``directory``."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.writes = 0

    def path(self, mission_type: int) -> Path:
        return self.directory / f"{TYPE_NAMES[mission_type]}.json"

    def load(self) -> tuple[dict[int, Plan], list[str]]:
        """The stored plan of every type (empty when missing or invalid) and the problems found."""
        plans: dict[int, Plan] = {}
        problems: list[str] = []
        for t in MAX_ITEMS:
            plan, problem = self.load_one(t)
            plans[t] = plan
            if problem:
                problems.append(problem)
                log.warning("%s", problem)
        return plans, problems

    def load_one(self, mission_type: int) -> tuple[Plan, str]:
        """(the stored plan of ``mission_type`` or an empty one, the problem found or "")."""
        path, empty = self.path(mission_type), make_plan(mission_type, ())
        if not path.exists():
            return empty, ""
        try:
            data = json.loads(path.read_text())
            if not isinstance(data, dict) or data.get("mission_type") != mission_type \
                    or not isinstance(data.get("items"), list):
                raise ValueError(f"not a {TYPE_NAMES[mission_type]} plan file")
            plan = make_plan(mission_type, (_decode_item(d) for d in data["items"]))
        except (OSError, ValueError, TypeError) as e:
            return empty, f"{path}: unreadable ({e}); empty {TYPE_NAMES[mission_type]} plan used"
        return plan, ""

    def save(self, plan: Plan) -> None:
        """Write ``plan`` atomically to its type's file (creating the directory)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.path(plan.mission_type)
        doc = {"format": FORMAT, "mission_type": plan.mission_type, "opaque_id": plan.opaque_id,
               "items": [_encode_item(it) for it in plan.items]}
        tmp = Path(str(path) + ".tmp")
        try:
            with open(tmp, "w") as f:
                json.dump(doc, f, indent=1, allow_nan=False)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)  # the old file stays as it was
            raise
        self.writes += 1
