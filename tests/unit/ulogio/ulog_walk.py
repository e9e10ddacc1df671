"""A minimal ULog message walker for the tests (independent of pyulog): where each message starts and ends."""
from __future__ import annotations

import struct
from typing import NamedTuple


class Msg(NamedTuple):
    start: int  # [byte] offset of the 3-byte header
    end: int  # [byte] offset just past the payload
    type: str
    payload: bytes


def walk(data: bytes) -> list[Msg]:
    """The complete messages after the 16-byte file header (a cut last message is left out)."""
    out, pos = [], 16
    while pos + 3 <= len(data):
        size, typ = struct.unpack_from("<HB", data, pos)
        end = pos + 3 + size
        if end > len(data):
            break
        out.append(Msg(pos, end, chr(typ), data[pos + 3:end]))
        pos = end
    return out
