"""The packed parameter file ``@PARAM/param.pck`` served over MAVLink FTP (docs/mavlink.md §7), pure.

PX4 (2026) serves every parameter in ArduPilot's packed format: a client downloads the whole set in one FTP
transfer instead of one PARAM_VALUE per parameter, and uploads a packed file into ``@PARAM`` to set many at once.
The layout, little-endian:

* header: magic ``u16`` (0x671B; 0x671C when defaults are included), the count of entries ``u16``, the count of
  parameters the vehicle has ``u16`` (a full download: equal; an upload's third field is not read);
* per entry: one byte ``type | flags << 4`` (type 1 int8, 2 int16, 3 int32, 4 float; flag bit 0: a default
  follows the value), one byte ``common | (suffix_len - 1) << 4`` (the first ``common`` characters are the
  previous entry's, then ``suffix_len`` new ones: names up to 16 characters), the suffix, the value, and the
  default when flagged;
* zero bytes between entries are padding (a type byte is never 0).

PX4's parameters are int32 or float, so a download has types 3 and 4 only; with defaults asked for
(``?withdefaults=1``) an entry carries its default only where it differs from the value, as ArduPilot does.
``_HASH_CHECK`` is not a parameter and is not in the file.
"""
from __future__ import annotations

import math
import struct
from typing import Iterable, NamedTuple

MAGIC, MAGIC_DEFAULTS = 0x671B, 0x671C
INT8, INT16, INT32, FLOAT = 1, 2, 3, 4
_VALUE = {INT8: struct.Struct("<b"), INT16: struct.Struct("<h"), INT32: struct.Struct("<i"),
          FLOAT: struct.Struct("<f")}
_HEADER = struct.Struct("<HHH")
FLAG_DEFAULT = 0x1
MAX_NAME = 16


class PackError(ValueError):
    """A packed file that cannot be read; the message says where and why."""


class PackedParam(NamedTuple):
    """One entry: ``value`` (and ``default``, None when not carried) as the number its type holds."""

    name: str
    type: int  # INT8, INT16, INT32 or FLOAT
    value: float
    default: float | None = None


def _same(a: float, b: float, type_: int) -> bool:
    if type_ == FLOAT:
        return _VALUE[FLOAT].pack(a) == _VALUE[FLOAT].pack(b)  # float32 bits (NaN-safe)
    return int(a) == int(b)


def pack(params: Iterable[PackedParam], total: int | None = None, with_defaults: bool = False) -> bytes:
    """The packed file of ``params`` in the order given; ``total``: the header's parameter count (default: the
    number of entries). With ``with_defaults`` an entry carries its ``default`` where it differs from the value.

    Raises ValueError for a name that is empty, longer than 16 characters or not ASCII, or an unknown type."""
    out = bytearray()
    prev = b""
    count = 0
    for p in params:
        name = p.name.encode("ascii")
        if not 1 <= len(name) <= MAX_NAME:
            raise ValueError(f"parameter name {p.name!r}: 1..{MAX_NAME} characters")
        if p.type not in _VALUE:
            raise ValueError(f"{p.name}: unknown type {p.type}")
        common = 0
        while common < min(len(prev), len(name) - 1, 15) and prev[common] == name[common]:
            common += 1
        suffix = name[common:]
        has_default = with_defaults and p.default is not None and not _same(p.value, p.default, p.type)
        out.append(p.type | ((FLAG_DEFAULT if has_default else 0) << 4))
        out.append(common | ((len(suffix) - 1) << 4))
        out += suffix
        out += _pack_value(p.type, p.value, p.name)
        if has_default:
            assert p.default is not None
            out += _pack_value(p.type, p.default, p.name)
        prev = name
        count += 1
    if count > 0xFFFF:
        raise ValueError(f"{count} parameters do not fit the header's 16-bit count")
    header = _HEADER.pack(MAGIC_DEFAULTS if with_defaults else MAGIC, count, count if total is None else total)
    return header + bytes(out)


def _pack_value(type_: int, value: float, name: str) -> bytes:
    s = _VALUE[type_]
    if type_ == FLOAT:
        return s.pack(value)
    if not math.isfinite(value) or value != int(value):
        raise ValueError(f"{name}: integer parameter with value {value}")
    return s.pack(int(value))


def unpack(data: bytes) -> list[PackedParam]:
    """The entries of a packed file, in file order. Raises :class:`PackError` naming the byte offset and the
    problem (a wrong magic, a truncated entry, a name that does not fit, an unknown type, a count that does not
    match the header, a name given twice)."""
    if len(data) < _HEADER.size:
        raise PackError(f"{len(data)} bytes: shorter than the 6-byte header")
    magic, count, _ = _HEADER.unpack_from(data)
    if magic not in (MAGIC, MAGIC_DEFAULTS):
        raise PackError(f"magic {magic:#06x} is not {MAGIC:#06x} or {MAGIC_DEFAULTS:#06x}")
    out: list[PackedParam] = []
    seen: set[str] = set()
    prev = ""
    i = _HEADER.size
    while i < len(data):
        if data[i] == 0:  # padding
            i += 1
            continue
        if i + 2 > len(data):
            raise PackError(f"byte {i}: entry header cut off")
        type_, flags = data[i] & 0x0F, data[i] >> 4
        common, suffix_len = data[i + 1] & 0x0F, (data[i + 1] >> 4) + 1
        if type_ not in _VALUE:
            raise PackError(f"byte {i}: unknown type {type_}")
        if common > len(prev) or common + suffix_len > MAX_NAME:
            raise PackError(f"byte {i}: name of {common} + {suffix_len} characters does not fit "
                            f"(previous name {prev!r})")
        s = _VALUE[type_]
        end = i + 2 + suffix_len + s.size * (2 if flags & FLAG_DEFAULT else 1)
        if end > len(data):
            raise PackError(f"byte {i}: entry cut off ({end - len(data)} bytes missing)")
        raw = data[i + 2:i + 2 + suffix_len]
        try:
            name = prev[:common] + raw.decode("ascii")
        except UnicodeDecodeError:
            raise PackError(f"byte {i}: name is not ASCII") from None
        if name in seen:
            raise PackError(f"byte {i}: {name} given twice")
        j = i + 2 + suffix_len
        value = float(s.unpack_from(data, j)[0])
        default = float(s.unpack_from(data, j + s.size)[0]) if flags & FLAG_DEFAULT else None
        out.append(PackedParam(name, type_, value, default))
        seen.add(name)
        prev, i = name, end
    if len(out) != count:
        raise PackError(f"the header counts {count} entries, the file has {len(out)}")
    return out
