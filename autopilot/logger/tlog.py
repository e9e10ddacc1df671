"""Telemetry log (I/O shell): every MAVLink frame of the ground links, sent and received, as a ``.tlog`` — the
format MAVProxy, QGroundControl and pymavlink's ``mavlogdump.py`` read and replay: each frame prefixed by its wall
time as a big-endian uint64 of microseconds since 1970.

Frames are batched per loop iteration (``commit``), queued (bounded; overflow counted) and written by a daemon
thread with a buffered file flushed every 0.5 s, so the control loop never waits on the disk and a kill loses at
most the last half second. A write error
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
MAX_BATCH = 256  # frames in one queue item at most


class TlogWriter:
    def __init__(self, path: Path, queue_size: int = 20_000) -> None:
        self.path = path
        self.dropped = 0
        self.written = 0
        self.error = ""
        self._q: queue.Queue[tuple[int, bytes] | None] = queue.Queue(maxsize=queue_size)
        self._pending: list[bytes] = []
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
        """Add one MAVLink frame, stamped now, to the batch ``commit`` queues (never blocks)."""
        if self._f is None or self.error:
            return
        self._pending.append(_STAMP.pack(int(time.time() * 1e6)))
        self._pending.append(data)
        if len(self._pending) >= 2 * MAX_BATCH:
            self.commit()

    def commit(self) -> None:
        """Queue the frames added since the last call as one item (one per loop iteration: cheaper than one per
        frame); a full queue drops and counts them."""
        if not self._pending:
            return
        n = len(self._pending) // 2
        try:
            self._q.put_nowait((n, b"".join(self._pending)))
        except queue.Full:
            self.dropped += n
        self._pending.clear()

    def close(self) -> None:
        if self._f is None:
            return
        self.commit()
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
                item = (0, b"")
            if item is None:
                self._write_flush()
                return
            n, data = item
            if data and not self.error:
                try:
                    self._f.write(data)
                    self.written += n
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
