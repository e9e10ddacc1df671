"""The vehicle side of the MAVLink log-download protocol (LOG_REQUEST_LIST 117, LOG_ENTRY 118, LOG_REQUEST_DATA 119,
LOG_DATA 120, LOG_ERASE 121, LOG_REQUEST_END 122) over a :class:`LogStore`. Pure: :meth:`LogTransfer.handle` and
:meth:`LogTransfer.tick` return the messages to send.

As PX4 serves it (``mavlink_log_handler.cpp``) and MAVSDK's LogFiles plugin expects it:

* **List.** LOG_REQUEST_LIST rescans the store (unless it was scanned less than :data:`RESCAN_S` ago, as when
  MAVSDK re-asks missing entries) and streams one LOG_ENTRY per log in [start, end] (both clamped to the last id,
  as PX4), back to back: 0-based ids, num_logs, last_log_num = the last id sent,
  time_utc [s] and the exact size [bytes]. No logs: one LOG_ENTRY with id 0 and num_logs 0 (spec). A range with
  start > end (after clamping) sends nothing.
* **Data.** LOG_REQUEST_DATA(id, ofs, count) streams LOG_DATA of 90 bytes with ``ofs`` = byte offset, covering
  [ofs, ofs + count) clamped to the listed size; the last one short. A request starting at or past the end, or
  with count 0, gets one LOG_DATA with count 0 at ``ofs``; streaming stops after a short packet (PX4). MAVSDK asks
  in chunks of 128 × 90 bytes and needs ``ofs`` to be multiples of 90 from the chunk start: they are whenever the
  request's ofs is. Sizes are those of the last scan (what LOG_ENTRY said), so a log still growing is served as
  listed. An id that is not in the list is answered with nothing (PX4; counted in ``counts``). A data request
  before any list scans first (PX4 answers nothing then).
* **One activity at a time.** A new list or data request replaces whatever was streaming (only the latest
  request is served, so a flood costs nothing but the replaced state). LOG_REQUEST_END stops streaming; LOG_ERASE
  stops, erases every log through the store and drops the scan (nothing is sent back, as PX4).
* **Pacing.** Streams go out through a packet budget: at most ``packets_per_tick`` per call, refilled at
  ``packets_per_s``. With the defaults (20, 1000/s) a 1 MB log takes ≈ 12 s of LOG_DATA (90 kB/s) plus one round
  trip per 11 520-byte MAVSDK chunk, whether the loop ticks every 4 ms (4 packets) or every 20 ms (20).

Only requests addressed to ``target`` (sysid, compid; 0 = any) are handled when it is given; PX4 does not check.
LOG_ENTRY and LOG_DATA have no target field: they go to the link's every listener.
"""
from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass
from typing import Any, Protocol

from pymavlink.dialects.v20 import development as m

log = logging.getLogger(__name__)

DATA_LEN = 90  # [bytes] LOG_DATA.data
RESCAN_S = 1.0  # [s] a list request within this long of the last scan reuses it (a flood costs one scan a second)


class LogStore(Protocol):
    """The vehicle's logs. Ids are 0-based and contiguous. Methods never raise (a failed read returns b"")."""

    def entries(self) -> list[tuple[int, int, int]]:
        """Rescan; (id, size [bytes], time_utc [s since 1970, 0 unknown]) of every log."""
        ...

    def read(self, log_id: int, ofs: int, count: int) -> bytes:
        """Up to ``count`` bytes of log ``log_id`` at byte offset ``ofs`` (fewer at its end)."""
        ...

    def erase_all(self) -> None:
        """Delete every log."""
        ...


@dataclass
class _Send:
    log_id: int
    ofs: int  # [bytes] offset of the next LOG_DATA
    remaining: int  # [bytes] still to send of the request


class LogTransfer:
    """The log-download service of one link.

    Args:
        store: the logs.
        packets_per_tick: most LOG_ENTRY / LOG_DATA messages one :meth:`handle` or :meth:`tick` call emits.
        packets_per_s: [1/s] refill rate of that budget, i.e. the sustained streaming rate.
        target: (sysid, compid) of this vehicle; if given, requests addressed elsewhere are ignored.
    """

    def __init__(self, store: LogStore, packets_per_tick: int = 20, packets_per_s: float = 1000.0,
                 target: tuple[int, int] | None = None) -> None:
        self.store, self.packets_per_tick, self.packets_per_s, self.target = (store, packets_per_tick,
                                                                               packets_per_s, target)
        self.counts: Counter[str] = Counter()  # diagnostics: requests by type, unknown_id, ...
        self._entries: dict[int, tuple[int, int]] | None = None  # id → (size, time_utc), from the last scan
        self._scanned_s: float | None = None  # [s] when the store was last scanned
        self._listing: list[int] = []  # ids still to send, in reverse (pop from the end)
        self._last_listed = 0  # last_log_num of the listing under way
        self._empty_pending = False  # the one "no logs" LOG_ENTRY is still to send
        self._send: _Send | None = None
        self._tokens = float(packets_per_tick)
        self._refilled_s: float | None = None

    @property
    def state(self) -> str:
        """"idle", "listing" or "sending"."""
        if self._listing or self._empty_pending:
            return "listing"
        return "sending" if self._send is not None else "idle"

    def handle(self, msg: Any, now_s: float) -> list[Any]:
        """The messages one received message leads to (the first of a stream). ``now_s`` [s]."""
        kind = msg.get_type()
        if kind not in ("LOG_REQUEST_LIST", "LOG_REQUEST_DATA", "LOG_ERASE", "LOG_REQUEST_END"):
            return []
        if self.target is not None and (msg.target_system not in (0, self.target[0])
                                        or msg.target_component not in (0, self.target[1])):
            return []
        self.counts[kind.lower()] += 1
        self._refill(now_s)
        if kind == "LOG_REQUEST_LIST":
            self._request_list(msg.start, msg.end, now_s)
        elif kind == "LOG_REQUEST_DATA":
            self._request_data(msg.id, msg.ofs, msg.count, now_s)
        else:
            self._stop()
            if kind == "LOG_ERASE":
                self.store.erase_all()
                self._entries = self._scanned_s = None
                log.info("logs: all erased on request")
        return self._pump()

    def tick(self, now_s: float) -> list[Any]:
        """The next messages of the stream under way, within the budget. Call every loop; ``now_s`` [s]."""
        self._refill(now_s)
        return self._pump()

    # ------------------------------------------------------------------------------------------------ requests
    def _stop(self) -> None:
        self._listing, self._empty_pending, self._send = [], False, None

    def _refresh(self, now_s: float) -> dict[int, tuple[int, int]]:
        if self._entries is None or self._scanned_s is None or not 0.0 <= now_s - self._scanned_s < RESCAN_S:
            self._entries = {i: (size, t) for i, size, t in self.store.entries()}
            self._scanned_s = now_s
        return self._entries

    def _request_list(self, start: int, end: int, now_s: float) -> None:
        self._stop()
        entries = self._refresh(now_s)
        if not entries:
            self._empty_pending = True
            return
        last = max(entries)
        start, end = min(start, last), min(end, last)
        self._listing = [i for i in range(end, start - 1, -1) if i in entries]
        self._last_listed = end

    def _request_data(self, log_id: int, ofs: int, count: int, now_s: float) -> None:
        entries = self._entries if self._entries is not None else self._refresh(now_s)
        if log_id not in entries:
            self.counts["unknown_id"] += 1
            log.debug("logs: data asked of log %d, which does not exist (%d logs)", log_id, len(entries))
            return  # PX4 answers nothing; the list is untouched
        self._stop()
        size = entries[log_id][0]
        self._send = _Send(log_id, ofs, max(0, min(count, size - ofs)))

    # ------------------------------------------------------------------------------------------------ streaming
    def _refill(self, now_s: float) -> None:
        if self._refilled_s is not None and now_s > self._refilled_s:  # a clock going back adds nothing
            self._tokens = min(float(self.packets_per_tick),
                               self._tokens + (now_s - self._refilled_s) * self.packets_per_s)
        self._refilled_s = now_s

    def _pump(self) -> list[Any]:
        out: list[Any] = []
        while self._tokens >= 1.0 and self.state != "idle":
            self._tokens -= 1.0
            out.append(self._next())
        return out

    def _next(self) -> Any:
        if self._empty_pending:
            self._empty_pending = False
            return m.MAVLink_log_entry_message(0, 0, 0, 0, 0)
        if self._listing:
            assert self._entries is not None
            i = self._listing.pop()
            size, t = self._entries[i]
            return m.MAVLink_log_entry_message(i, len(self._entries), self._last_listed, min(t, 0xFFFFFFFF),
                                               min(size, 0xFFFFFFFF))
        s = self._send
        assert s is not None
        n = min(DATA_LEN, s.remaining)
        data = self.store.read(s.log_id, s.ofs, n)[:n] if n else b""
        msg = m.MAVLink_log_data_message(s.log_id, s.ofs & 0xFFFFFFFF, len(data), data.ljust(DATA_LEN, b"\0"))
        s.ofs, s.remaining = s.ofs + len(data), s.remaining - len(data)
        if len(data) < DATA_LEN or s.remaining == 0:
            self._send = None
        return msg
