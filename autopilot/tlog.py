"""Telemetry log (I/O shell): every MAVLink frame of the ground links, sent and received, as a ``.tlog`` — the
format MAVProxy, QGroundControl and pymavlink's ``mavlogdump.py`` read and replay: each frame prefixed by its wall
time as a big-endian uint64 of microseconds since 1970.

Frames are queued (bounded; overflow counted) and written by a daemon thread with a buffered file flushed every
0.5 s, so the control loop never waits on the disk and a kill loses at most the last half second. A write error
(a full disk) stops the log and is kept in ``error`` for the caller to announce; it never raises into the caller.
"""
from __future__ import annotations

import logging
import queue
import struct
import threading
import time
from pathlib import Path

log = logging.getLogger(__name__)
_STAMP = struct.Struct(">Q")
FLUSH_S = 0.5


class TlogWriter:
    def __init__(self, path: Path, queue_size: int = 20_000) -> None:
        self.path = path
        self.dropped = 0
        self.written = 0
        self.error = ""
        self._q: queue.Queue[bytes | None] = queue.Queue(maxsize=queue_size)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._f = open(path, "ab", buffering=1 << 16)
        except OSError as e:
            self._f = None
            self.error = f"{path}: cannot open the telemetry log: {e}"
            log.error("%s", self.error)
            return
        self._thread = threading.Thread(target=self._run, name="tlog", daemon=True)
        self._thread.start()

    def frame(self, data: bytes) -> None:
        """Queue one MAVLink frame stamped now (never blocks; a full queue drops and counts it)."""
        if self._f is None or self.error:
            return
        try:
            self._q.put_nowait(_STAMP.pack(int(time.time() * 1e6)) + data)
        except queue.Full:
            self.dropped += 1

    def close(self) -> None:
        if self._f is None:
            return
        self._q.put(None)
        self._thread.join(timeout=5.0)
        try:
            self._f.close()
        except OSError:
            pass

    def _run(self) -> None:
        last_flush = time.monotonic()
        while True:
            try:
                item = self._q.get(timeout=FLUSH_S)
            except queue.Empty:
                item = b""
            if item is None:
                self._write_flush()
                return
            if item and not self.error:
                try:
                    self._f.write(item)
                    self.written += 1
                except OSError as e:
                    self.error = f"{self.path}: telemetry log stopped: {e}"
                    log.error("%s", self.error)
            if time.monotonic() - last_flush >= FLUSH_S:
                self._write_flush()
                last_flush = time.monotonic()

    def _write_flush(self) -> None:
        if self.error:
            return
        try:
            self._f.flush()
        except OSError as e:
            self.error = f"{self.path}: telemetry log stopped: {e}"
