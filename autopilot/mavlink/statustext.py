"""STATUSTEXT encoding (pure): a text for people as one message, or MAVLink 2 chunks sharing an id when it is
longer than the 50-character field (common.xml STATUSTEXT ``id`` / ``chunk_seq``)."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as m

TEXT_LEN = 50  # [characters] STATUSTEXT.text


class StatusTextEncoder:
    """Builds STATUSTEXT messages; chunked texts get a fresh id (1..65535, 0 means "not chunked")."""

    def __init__(self) -> None:
        self._text_id = 0

    def messages(self, severity: int, text: str) -> list:
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= TEXT_LEN:
            return [m.MAVLink_statustext_message(severity, raw)]
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + TEXT_LEN] for i in range(0, len(raw), TEXT_LEN)]
        if len(chunks[-1]) == TEXT_LEN:
            chunks.append(b"")  # a short (here empty) chunk marks the end
        return [m.MAVLink_statustext_message(severity, c, self._text_id, k) for k, c in enumerate(chunks)]
