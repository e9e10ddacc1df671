"""Parameter persistence (I/O shell): the values set over MAVLink survive a restart; command-line overrides apply
to the run only.

The file holds the persisted values that differ from their defaults, as JSON. It is written atomically (a temp
file, fsync, rename), so a crash leaves the old file or the new one, never a torn one. An unreadable file or an
invalid entry is reported and skipped: a bad file never stops the vehicle.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from autopilot.core.params import ParamStore


class ParamFile:
    """Loads a ParamStore from ``path`` and writes the persisted values back whenever one is set."""

    def __init__(self, store: ParamStore, path: Path) -> None:
        self.store = store
        self.path = path
        self._persisted: dict[str, float] = {}  # name → value, as the file should hold it
        self.writes = 0

    @property
    def persisted(self) -> dict[str, float]:
        """The values the file holds (a copy)."""
        return dict(self._persisted)

    def load(self) -> list[str]:
        """Read the file into the store; the problems found (none when the file does not exist yet)."""
        if not self.path.exists():
            return []
        try:
            data = json.loads(self.path.read_text())
        except (OSError, ValueError) as e:
            return [f"{self.path}: unreadable ({e}); defaults used"]
        if not isinstance(data, dict):
            return [f"{self.path}: not a JSON object; defaults used"]
        self._persisted, problems = self.store.load_values(data, str(self.path))
        return problems

    def persist(self, name: str, value: float) -> None:
        """Record one set value (a ParamStore listener) and write the file."""
        d = self.store.defs[name]
        if value == d.default:
            self._persisted.pop(name, None)
        else:
            self._persisted[name] = value
        self.save()

    def save(self) -> None:
        tmp = Path(str(self.path) + ".tmp")
        with open(tmp, "w") as f:
            json.dump(self._persisted, f, indent=1, sort_keys=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        self.writes += 1
