"""MAVLink 2 message signing on the GCS links (optional; on when a key is configured). Pure: time is passed in.

Checks, in this order (mavlink-devguide message_signing; docs/mavlink.md §9):
1. MAVLink 1 frames cannot be signed: dropped unless their message is in ``allow_unsigned`` (downgrade attack).
2. Unsigned MAVLink 2 frames: dropped unless in ``allow_unsigned`` (RADIO_STATUS by default, as the spec suggests).
3. The signature, sha256(key ‖ frame up to and including the timestamp)[:6], must match. **Only then** is the
   timestamp looked at: pymavlink records it before comparing the signature, so one forged packet with a
   far-future timestamp would lock the real ground station out; here a bad signature changes nothing.
4. The timestamp must be newer than the last one accepted on its (sysid, compid, link_id) stream (replay), and a
   new stream may not start more than 60 s behind local time. The stream table is shared by all links, so a
   packet captured on one link and replayed on another is a replay too.
Signing time is in 10 µs units since 2015-01-01 00:00 UTC.
"""
from __future__ import annotations

import hashlib
import hmac
from collections import Counter

SIGNING_EPOCH_UNIX_S = 1420070400
NEW_STREAM_SLACK = 60 * 100_000  # 60 s in signing units
MAX_STREAMS = 256
RADIO_STATUS = 109


def signing_time(unix_s: float) -> int:
    """Signing timestamp [10 µs since 2015-01-01] of a Unix time [s]."""
    return int((unix_s - SIGNING_EPOCH_UNIX_S) * 100_000)


class SignatureVerifier:
    def __init__(self, key: bytes, allow_unsigned: frozenset[int] = frozenset({RADIO_STATUS})) -> None:
        if len(key) != 32:
            raise ValueError("a MAVLink signing key is 32 bytes")
        self._key = key
        self.allow_unsigned = allow_unsigned
        self._streams: dict[tuple[int, int, int], int] = {}
        self.rejected: Counter[str] = Counter()

    def accept(self, msg, now_ts: int) -> bool:
        """True when ``msg`` (a parsed pymavlink message, raw bytes kept) may be acted on."""
        buf = bytes(msg.get_msgbuf())
        mid = msg.get_msgId()
        if buf[0] != 0xFD:  # MAVLink 1
            if mid in self.allow_unsigned:
                return True
            self.rejected["mavlink1"] += 1
            return False
        if not buf[2] & 0x01:
            if mid in self.allow_unsigned:
                return True
            self.rejected["unsigned"] += 1
            return False
        if len(buf) < 12 + 13:
            self.rejected["short"] += 1
            return False
        expected = hashlib.sha256(self._key + buf[:-6]).digest()[:6]
        if not hmac.compare_digest(expected, buf[-6:]):
            self.rejected["bad_signature"] += 1  # the stream table is not touched
            return False
        link_id = buf[-13]
        ts = int.from_bytes(buf[-12:-6], "little")
        stream = (msg.get_srcSystem(), msg.get_srcComponent(), link_id)
        last = self._streams.get(stream)
        if last is None:
            if ts < now_ts - NEW_STREAM_SLACK:
                self.rejected["stale"] += 1
                return False
            if len(self._streams) >= MAX_STREAMS:  # bounded memory: forget the oldest stream
                self._streams.pop(next(iter(self._streams)))
        elif ts <= last:
            self.rejected["replay"] += 1
            return False
        self._streams[stream] = ts
        return True


def setup_outgoing(mav, key: bytes, link_id: int, now_ts: int) -> None:
    """Sign everything a pymavlink encoder sends from now on."""
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = now_ts
