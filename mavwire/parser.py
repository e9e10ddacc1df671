"""MAVLink messages from received chunks, for both processes. Pure: no I/O, no clock.

A datagram is parsed with fresh parser state (garbage costs at most its own datagram, docs/mavlink.md §9); a
byte stream with one persistent parser (frames may span reads). With ``fast`` (mavwire specs) a datagram
made only of clean frames of those types is decoded by :class:`mavwire.codec.Reader` in one pass; any other
datagram goes to pymavlink's robust parser exactly as without it.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import logging
from typing import Any, Iterable

from pymavlink.dialects.v20 import common as mavlink2

from mavwire.codec import Reader, Spec

log = logging.getLogger(__name__)

__all__ = ["FrameParser"]


class FrameParser:
    """Parses chunks from one transport (``is_stream`` as the transport's); never raises. ``exceptions``
    counts chunks a parser raised on (dropped; a stream's parser is then replaced by a fresh one)."""

    def __init__(self, is_stream: bool, fast: Iterable[Spec] | None = None) -> None:
        self.is_stream = is_stream
        self._stream = self._fresh()
        self.exceptions = 0
        self._fast_failed = False
        specs = list(fast) if fast else []
        self.fast: Reader | None = Reader(specs) if specs and not is_stream else None

    @staticmethod
    def _fresh() -> Any:
        p = mavlink2.MAVLink(None)
        p.robust_parsing = True
        return p

    def parse(self, data: bytes) -> list:
        """Messages in ``data``, BAD_DATA included (msgId < 0); never raises."""
        if self.fast is not None:
            try:
                msgs = self.fast.parse(data)
            except Exception:  # the fast path should not raise; if it does, pymavlink gets the datagram
                self.exceptions += 1
                if not self._fast_failed:  # a bug, not traffic: say it once, not once per datagram
                    log.exception("mavwire fast path raised on a %d-byte datagram", len(data))
                    self._fast_failed = True
                msgs = None
            if msgs is not None:
                return msgs
        parser = self._stream if self.is_stream else self._fresh()
        try:
            return parser.parse_buffer(data) or []
        except Exception:  # robust parsing should not raise; never let a chunk take the loop down
            self.exceptions += 1
            if self.is_stream:
                self._stream = self._fresh()
            return []
