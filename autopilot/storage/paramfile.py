"""Parameter persistence (I/O shell): the values set over MAVLink survive a restart; command-line overrides apply
to the run only.

The file holds the persisted values that differ from their defaults, as JSON. It is written atomically (a temp
file, fsync, rename), so a crash leaves the old file or the new one, never a torn one. An unreadable file or an
invalid entry is reported and skipped: a bad file never stops the vehicle. Writes happen on a writer thread, never
in the control loop: a PARAM_SET only records the value and wakes the writer, which coalesces a burst of sets into
one write; ``flush()`` (at exit and before a reboot) waits for the file to hold the latest values.
"""
from __future__ import annotations

import json
import logging
import os
import threading
from pathlib import Path

from autopilot.core.params import ParamStore

log = logging.getLogger(__name__)


class ParamFile:
    """Loads a ParamStore from ``path`` and writes the persisted values back whenever one is set."""

    def __init__(self, store: ParamStore, path: Path) -> None:
        self.store = store
        self.path = path
        self._persisted: dict[str, float] = {}  # name → value, as the file should hold it
        self.writes = 0
        self.error = ""  # the last write error ("" = none)
        self._lock = threading.Lock()
        self._dirty = threading.Event()  # the file is older than _persisted
        self._idle = threading.Event()  # the writer has written everything asked so far
        self._idle.set()
        self._stop = False
        self._thread: threading.Thread | None = None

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
        """Record one set value (a ParamStore listener) and have the writer thread save the file."""
        d = self.store.defs[name]
        with self._lock:
            if value == d.default:
                self._persisted.pop(name, None)
            else:
                self._persisted[name] = value
            self._idle.clear()
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="paramfile", daemon=True)
            self._thread.start()
        self._dirty.set()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until the file holds every value recorded so far (True) or timeout_s passed (False)."""
        return self._idle.wait(timeout_s)

    def close(self) -> None:
        """Flush, then stop the writer thread."""
        self.flush()
        self._stop = True
        self._dirty.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while True:
            self._dirty.wait()
            if self._stop:
                return
            self._dirty.clear()
            with self._lock:
                data = dict(self._persisted)
            try:
                self.save(data)
                self.error = ""
            except OSError as e:  # a full or read-only disk: the values still apply, the file is stale
                self.error = f"{self.path}: cannot save parameters: {e}"
                log.error("%s", self.error)
            if not self._dirty.is_set():
                self._idle.set()

    def save(self, data: dict[str, float] | None = None) -> None:
        """Write ``data`` (default: the persisted values) atomically."""
        tmp = Path(str(self.path) + ".tmp")
        with open(tmp, "w") as f:
            json.dump(self._persisted if data is None else data, f, indent=1, sort_keys=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        self.writes += 1
