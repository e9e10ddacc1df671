"""ULog (PX4 log format v1) writing, shared by both processes: ``ulogio.format`` builds messages (pure) and
``ulogio.writer.ULogWriter`` is the I/O shell that streams them to a file from a background thread. Imports
neither process's packages."""
from __future__ import annotations

from ulogio.format import FormatError, Topic

__all__ = ["FormatError", "Topic"]
