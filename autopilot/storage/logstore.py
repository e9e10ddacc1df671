"""The vehicle's ULog files for the log-download protocol (I/O shell): a
:class:`~autopilot.mavlink.log_transfer.LogStore` over a directory.

Every ``*.ulg`` file under the root (recursively, symlinks not followed), sorted by its path relative to the root,
which with PX4-style names (``YYYY-MM-DD/HH_MM_SS.ulg``) is by date; the id of a log is its index in that list. Size
and time (mtime, s since 1970) are taken when :meth:`DirectoryLogStore.entries` rescans (on each LOG_REQUEST_LIST);
reads use that list and open, seek, read and close the file each time. Files of 4 GiB or more cannot be described
by LOG_ENTRY and are left out; above 65 535 logs only the newest are kept (ids are u16).
"""
from __future__ import annotations

import logging
import os
from pathlib import Path

log = logging.getLogger(__name__)

MAX_LOGS = 0xFFFF  # LOG_ENTRY ids are u16
MAX_READ = 4096  # [bytes] most one read returns


class DirectoryLogStore:
    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self._paths: list[Path] = []  # id → file, from the last scan

    def _scan(self) -> list[Path]:
        found: list[Path] = []
        if not self.root.is_dir():
            return found
        for top, dirs, files in os.walk(self.root, followlinks=False):
            dirs.sort()
            found += [Path(top) / f for f in files if f.endswith(".ulg")]
        found = [p for p in found if p.is_file() and not p.is_symlink()]
        found.sort(key=lambda p: p.relative_to(self.root).as_posix())
        return found

    def entries(self) -> list[tuple[int, int, int]]:
        """Rescan: (id, size [bytes], mtime [s since 1970]) of every log."""
        listed: list[tuple[Path, int, int]] = []
        for p in self._scan():
            try:
                st = p.stat()
            except OSError:
                continue
            if st.st_size > 0xFFFFFFFF:
                log.warning("logs: %s is too large to list (%d bytes)", p, st.st_size)
                continue
            listed.append((p, st.st_size, max(0, min(int(st.st_mtime), 0xFFFFFFFF))))
        if len(listed) > MAX_LOGS:
            log.warning("logs: %d logs, only the newest %d are listed", len(listed), MAX_LOGS)
            listed = listed[-MAX_LOGS:]
        self._paths = [p for p, _, _ in listed]
        return [(i, size, t) for i, (_, size, t) in enumerate(listed)]

    def read(self, log_id: int, ofs: int, count: int) -> bytes:
        """Up to ``count`` bytes of log ``log_id`` at byte offset ``ofs``; b"" if it is unknown or unreadable."""
        if not 0 <= log_id < len(self._paths) or ofs < 0 or count <= 0:
            return b""
        try:
            with open(self._paths[log_id], "rb") as f:
                f.seek(ofs)
                return f.read(min(count, MAX_READ))
        except OSError as e:
            log.warning("logs: cannot read %s: %s", self._paths[log_id], e)
            return b""

    def erase_all(self) -> None:
        """Delete every log, then the directories left empty under the root (never the root itself)."""
        for p in self._scan():
            try:
                p.unlink()
            except OSError as e:
                log.warning("logs: cannot delete %s: %s", p, e)
        if self.root.is_dir():
            for top, _, _ in sorted(os.walk(self.root, followlinks=False), key=lambda w: -len(w[0])):
                if Path(top) != self.root and not os.listdir(top):
                    try:
                        os.rmdir(top)
                    except OSError:
                        pass
        self._paths = []
