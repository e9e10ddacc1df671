"""ULog file writer (I/O shell): the definitions at open, then records through a bounded queue to a daemon
thread.

The caller never blocks and never sees an exception from the file: :meth:`ULogWriter.write` only queues (a
full queue counts a dropped sample, and the file gets a ULog ``O`` dropout when the queue takes records
again). The thread packs the records, adds each topic's ``A`` subscription before its first ``D`` (multi_id 0,
msg ids from 0 in order of first use) and a ``S`` sync every second of *log* time (before the first record
stamped ``sync_interval_s`` after the last sync: the file's bytes follow its content, never the thread's
timing, so that identical runs write identical files), and writes whole messages in one
``write()`` at least every ``flush_interval_s``. A killed process therefore leaves a file that parses up to
the last flush. A write error (a full disk, ENOSPC, or any OSError) stops the logging: ``error`` holds the
reason for the caller to announce, and further records are discarded.

Counters (read from any thread): ``written`` records in the file, ``dropped`` records lost to a full queue,
``rejected`` records whose values did not fit their topic, ``error`` (None while healthy).
"""
from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ulogio import format as fmt
from ulogio.format import Topic

log = logging.getLogger(__name__)

_STOP = object()
_TEXT, _PARAM, _DROPOUT, _MANY = object(), object(), object(), object()  # queue item kinds besides a Topic
CHUNK = 512  # records packed between two yields of the GIL to the control loop
_BAD_RECORD = (fmt.FormatError, ValueError, TypeError, AttributeError, IndexError, KeyError)
IDLE_S = 0.02  # [s] pause after a drain, so the thread wakes at most ~50 times a second


class ULogWriter:
    """One ULog file. ``topics`` are all the topics that may be written (their ``F`` go into the
    definitions); ``info`` are ``I`` entries (typed keys or bare names, see ``ulogio.format``); ``params`` the
    initial ``P`` (int → int32_t, float → float); ``start_us`` [µs] the header's start timestamp (the vehicle
    clock).

    A file that cannot be created leaves an inert writer whose ``error`` says why (definitions that ULog
    cannot carry are programming errors and raise ``FormatError``). Feed it from one thread.
    """

    def __init__(self, path: str | Path, topics: Sequence[Topic], info: Mapping[str, Any] | None = None,
                 params: Mapping[str, int | float] | None = None, start_us: int = 0, *,
                 queue_size: int = 10_000, flush_interval_s: float = 0.5,
                 sync_interval_s: float = 1.0) -> None:
        self.path = Path(path)
        self.written = 0
        self.dropped = 0
        self.rejected = 0
        self.bytes = 0  # [bytes] in the file
        self.error: str | None = None
        self._topics: dict[str, Topic] = {}
        for t in topics:
            if t.name in self._topics:
                raise fmt.FormatError(f"topic {t.name} given twice")
            self._topics[t.name] = t
        self._param_types = {n: int if isinstance(v, (bool, int)) else float
                             for n, v in (params or {}).items()}
        head = bytearray(fmt.file_header(start_us) + fmt.flag_bits())
        for k, v in (info or {}).items():
            head += fmt.info(k, v)
        for n, v in (params or {}).items():
            head += fmt.parameter(n, v)
        for t in topics:
            head += t.format_message()
        self._msg_ids: dict[Topic, int] = {}  # msg_id of each subscribed topic (by identity)
        self._flush_interval_s = flush_interval_s
        self._sync_interval_us = max(int(sync_interval_s * 1e6), 1)
        self._next_sync_us: int | None = None  # [µs] log time at or after which the next record gets a sync
        self._q: queue.Queue[Any] = queue.Queue(maxsize=queue_size)
        self._drop_start_us: int | None = None  # timestamp of the first sample lost in the current gap
        self._closed = False
        self._file: Any = None
        try:
            self._file = open(self.path, "wb", buffering=0)
            self._write_all(head)
        except OSError as e:
            self._fail(f"cannot write {self.path}: {e}")
            self._close_file()
        self._thread = threading.Thread(target=self._run, name=f"ulog:{self.path.name}", daemon=True)
        if self.error is None:
            self._thread.start()

    @property
    def queued(self) -> int:
        """Queue items (records or batches) not yet taken by the writer thread."""
        return self._q.qsize()

    # ------------------------------------------------------------------ caller side (never blocks or raises)
    def write(self, topic: Topic, timestamp_us: int, values: Sequence[Any] | Mapping[str, Any]) -> bool:
        """Queue one record: values without the timestamp, as ``Topic.pack`` takes them (an immutable tuple
        or a mapping the caller no longer changes: it is packed later, in the writer thread). False when
        dropped."""
        return self._put((topic, timestamp_us, values), timestamp_us, 1)

    def write_many(self, records: Sequence[tuple[Topic, int, Any]]) -> bool:
        """Queue several (topic, timestamp_us, values) records as one queue item (cheaper per record)."""
        if not records:
            return True
        try:
            ts = int(records[0][1])
        except (TypeError, ValueError, IndexError, KeyError):
            ts = 0  # the thread rejects the malformed record
        return self._put((_MANY, ts, records), ts, len(records))

    def log_text(self, level: int, timestamp_us: int, text: str) -> bool:
        """Queue a logged string (``L``): level 0 emergency … 6 info, 7 debug (MAV_SEVERITY numbers)."""
        return self._put((_TEXT, timestamp_us, (level, text)), timestamp_us, 1)

    def param_changed(self, name: str, value: int | float, timestamp_us: int) -> bool:
        """Queue a parameter change (``P`` in the data section; a parameter declared int32_t stays int32_t).
        ULog carries no time in ``P``: readers stamp it with the last data timestamp before it."""
        return self._put((_PARAM, timestamp_us, (name, value)), timestamp_us, 1)

    def _put(self, item: Any, timestamp_us: int, n: int) -> bool:
        if self.error is not None or self._closed:
            return False
        try:
            if self._drop_start_us is not None:
                gap_ms = max(1, (timestamp_us - self._drop_start_us + 999) // 1000)
                self._q.put_nowait((_DROPOUT, timestamp_us, gap_ms))
                self._drop_start_us = None
            self._q.put_nowait(item)
            return True
        except queue.Full:
            self.dropped += n
            if self._drop_start_us is None:
                self._drop_start_us = timestamp_us
            return False
        except TypeError as e:  # a timestamp that is no number: refused, never raised
            self._reject(e)
            return False

    def close(self, timeout_s: float = 10.0) -> None:
        """Drain the queue, flush, fsync and close the file, join the thread (idempotent; never raises)."""
        if self._closed:
            return
        self._closed = True
        if self._thread.is_alive():
            try:
                self._q.put(_STOP, timeout=timeout_s)
            except queue.Full:
                self._fail("writer thread stuck: queue not drained at close")
            self._thread.join(timeout_s)
        self._close_file()

    def __enter__(self) -> "ULogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ writer thread
    def _run(self) -> None:
        buf = bytearray()
        now = time.monotonic()
        next_flush = now + self._flush_interval_s
        stop = False
        while not stop:
            try:
                item = self._q.get(timeout=max(next_flush - time.monotonic(), 0.0))
            except queue.Empty:
                item = None
            n = 0
            while item is not None:
                if item is _STOP:
                    stop = True
                    break
                try:
                    self._sync_before(item[1], buf)
                    self._encode(item, buf)
                except Exception as e:  # noqa: BLE001 - a malformed queue item must not end the thread
                    self._reject(e)
                n += 1
                if n % CHUNK == 0:
                    time.sleep(0)  # let the control loop have the GIL
                try:
                    item = self._q.get_nowait()
                except queue.Empty:
                    item = None
            now = time.monotonic()
            if buf and (stop or now >= next_flush or len(buf) >= 1 << 20):
                try:
                    self._write_all(buf)
                except Exception as e:  # noqa: BLE001 - any failure stops the log, never the caller
                    self._fail(f"write to {self.path} failed: {e}")
                    return
                buf = bytearray()
            if now >= next_flush:
                next_flush = now + self._flush_interval_s
            if n and not stop:
                time.sleep(IDLE_S)  # batch the next records instead of waking for each one
        try:
            if self._file is not None:
                os.fsync(self._file.fileno())
        except OSError as e:
            self._fail(f"fsync of {self.path} failed: {e}")

    def _sync_before(self, ts: Any, buf: bytearray) -> None:
        """A sync message in front of the item stamped ts [µs] once the interval of log time has passed."""
        if not isinstance(ts, int):
            return
        if self._next_sync_us is None:
            self._next_sync_us = ts + self._sync_interval_us
        elif ts >= self._next_sync_us:
            buf += fmt.sync()
            self._next_sync_us = ts + self._sync_interval_us

    def _encode(self, item: Any, buf: bytearray) -> None:
        """Append the messages of one queue item (records, text, parameter change or dropout) to buf."""
        kind, ts, values = item
        if kind is _MANY:
            ids = self._msg_ids
            for rec in values:  # the hot path: a known topic, packed straight into the buffer
                try:
                    msg_id = ids.get(rec[0])
                    if msg_id is None:
                        self._encode(rec, buf)
                    else:
                        buf += rec[0].data_message(msg_id, rec[1], rec[2])
                        self.written += 1
                except Exception as e:  # noqa: BLE001 - one malformed record, not the batch
                    self._reject(e)
            return
        try:
            if kind is _TEXT:
                buf += fmt.logged_string(values[0], ts, values[1])
            elif kind is _PARAM:
                name, value = values
                value = int(value) if self._param_types.setdefault(name, type(value)) is int else float(value)
                buf += fmt.parameter(name, value)
            elif kind is _DROPOUT:
                buf += fmt.dropout(values)
            else:
                msg_id = self._msg_ids.get(kind)
                if msg_id is None:
                    if self._topics.get(kind.name) is not kind:
                        raise fmt.FormatError(f"topic {kind.name} was not declared when the file was opened")
                    msg_id = len(self._msg_ids)
                    out = kind.data_message(msg_id, ts, values)  # fails before subscribing on bad values
                    self._msg_ids[kind] = msg_id
                    buf += fmt.subscription(msg_id, kind.name)
                    buf += out
                else:
                    buf += kind.data_message(msg_id, ts, values)
                self.written += 1
        except _BAD_RECORD as e:
            self._reject(e)

    def _reject(self, e: Exception) -> None:
        self.rejected += 1
        if self.rejected <= 10:
            log.warning("ulog %s: record rejected: %s", self.path.name, e)

    def _write_all(self, data: bytes | bytearray) -> None:
        view = memoryview(data)
        while view:
            n = self._file.write(view)
            if not n:
                raise OSError("short write (0 bytes)")
            self.bytes += n
            view = view[n:]

    def _fail(self, reason: str) -> None:
        if self.error is None:
            self.error = reason
            log.error("ulog logging stopped: %s", reason)

    def _close_file(self) -> None:
        f, self._file = self._file, None
        if f is not None:
            try:
                f.close()
            except OSError as e:
                self._fail(f"close of {self.path} failed: {e}")

