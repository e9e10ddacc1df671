"""ULog (PX4 log format, file version 1) building blocks (pure: bytes in, bytes out; no I/O, clock, state).

Layout (``PX4-Autopilot:docs/en/dev_log/ulog_file_format.md``; reader ``PX4/pyulog:pyulog/core.py``),
little-endian:

* a 16-byte file header: magic ``ULog`` 01 12 35, version 1, uint64 start timestamp [µs];
* then messages ``uint16 msg_size`` (payload bytes, header excluded), ``uint8 msg_type``, payload;
* the definitions section: ``B`` flag bits (first), ``I`` info, ``M`` multi-info, ``P`` parameters,
  ``F`` formats;
* the data section, which starts at the first ``A`` or ``L``: ``A`` subscriptions, ``D`` data, ``L`` logged
  strings, ``P`` parameter changes, ``S`` sync, ``O`` dropouts.

Every function returns one complete message (header included) as ``bytes``. A :class:`Topic` declares one
logged record type once and packs its ``D`` messages through a precompiled ``struct.Struct`` (no implicit
padding). Typed keys follow ULog: ``"<type> <name>"`` such as ``"char[13] sys_name"`` or
``"uint32_t ver_sw_release"``; a bare name takes its type from the Python value (str → char[N],
int → int32_t, float → float).
"""
from __future__ import annotations

import math
import re
import struct
from collections.abc import Mapping, Sequence
from typing import Any

MAGIC = b"ULog\x01\x12\x35"
FILE_VERSION = 1
SYNC_MAGIC = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
MAX_PAYLOAD = 0xFFFF  # [bytes] largest msg_size

# message types
MSG_FLAG_BITS, MSG_FORMAT, MSG_INFO, MSG_INFO_MULTIPLE = ord("B"), ord("F"), ord("I"), ord("M")
MSG_PARAMETER, MSG_SUBSCRIPTION, MSG_DATA, MSG_LOGGING = ord("P"), ord("A"), ord("D"), ord("L")
MSG_SYNC, MSG_DROPOUT = ord("S"), ord("O")

# ULog type name → struct code (bool and char are one byte each)
TYPE_CODES: dict[str, str] = {
    "int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i", "uint32_t": "I",
    "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d", "bool": "?", "char": "s",
}
_FLOAT_TYPES = {"float", "double"}
_TYPE_RE = re.compile(r"^([a-z0-9_]+)(?:\[(\d+)\])?$")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_HEADER = struct.Struct("<HB")
_INT32_MIN, _INT32_MAX = -(2 ** 31), 2 ** 31 - 1

# log levels of ``L`` messages (ASCII digits on the wire, as syslog / MAV_SEVERITY)
EMERGENCY, ALERT, CRITICAL, ERROR, WARNING, NOTICE, INFO, DEBUG = range(8)


class FormatError(ValueError):
    """A message that ULog cannot carry (bad type, name, size or value); the text says which."""


def message(msg_type: int, payload: bytes) -> bytes:
    """One message: uint16 size, uint8 type, payload (FormatError when the payload exceeds 65535 bytes)."""
    if len(payload) > MAX_PAYLOAD:
        raise FormatError(f"ULog message {chr(msg_type)!r}: payload of {len(payload)} bytes "
                          f"exceeds {MAX_PAYLOAD}")
    return _HEADER.pack(len(payload), msg_type) + payload


def parse_type(type_str: str) -> tuple[str, int]:
    """``"float[4]"`` → ("float", 4); a scalar has count 0 (FormatError for an unknown type)."""
    m = _TYPE_RE.match(type_str.strip())
    if m is None or m.group(1) not in TYPE_CODES:
        raise FormatError(f"unknown ULog type {type_str!r} (known: {', '.join(TYPE_CODES)})")
    count = int(m.group(2)) if m.group(2) is not None else 0
    if m.group(2) is not None and count < 1:
        raise FormatError(f"ULog type {type_str!r}: array size must be at least 1")
    return m.group(1), count


# ---------------------------------------------------------------------------------------------- header
def file_header(start_us: int) -> bytes:
    """The 16-byte file header: magic, version 1, uint64 start timestamp [µs]."""
    return MAGIC + bytes((FILE_VERSION,)) + struct.pack("<Q", start_us)


def flag_bits() -> bytes:
    """``B`` with every flag clear: no appended data, no ``Q`` defaults (must follow the header)."""
    return message(MSG_FLAG_BITS, bytes(40))


# ---------------------------------------------------------------------------------------------- typed values
def _typed(key: str, value: Any) -> tuple[str, bytes]:
    """The ULog key ``"<type> <name>"`` and the value bytes of one info or parameter entry."""
    parts = key.split(" ")
    if len(parts) == 1:
        name = key
        if isinstance(value, str):
            type_str = "char"
        elif isinstance(value, (bool, int)):
            type_str = "int32_t"
        elif isinstance(value, float):
            type_str = "float"
        else:
            raise FormatError(f"ULog key {key!r}: cannot infer a type for {type(value).__name__}")
    elif len(parts) == 2:
        type_str, name = parts
    else:
        raise FormatError(f"ULog key {key!r} must be '<type> <name>' or a bare name")
    if not _NAME_RE.match(name):
        raise FormatError(f"ULog key {key!r}: {name!r} is not a valid name")
    base, count = ("char", 0) if type_str in ("char", "char[N]") else parse_type(type_str)
    if base == "char":  # char[N]: N is the value's length
        if not isinstance(value, str):
            raise FormatError(f"ULog key {key!r}: a char[] value must be a str")
        data = value.encode("utf-8")
        return f"char[{len(data)}] {name}", data
    if count:
        raise FormatError(f"ULog key {key!r}: array values other than char[] are not supported")
    try:
        data = struct.pack("<" + TYPE_CODES[base], value)
    except struct.error as e:
        raise FormatError(f"ULog key {key!r}: {value!r} does not fit {base} ({e})") from None
    return f"{base} {name}", data


def _key_value(key: str, value: Any) -> bytes:
    typed_key, data = _typed(key, value)
    k = typed_key.encode("ascii")
    if len(k) > 255:
        raise FormatError(f"ULog key {typed_key!r} is longer than 255 bytes")
    return bytes((len(k),)) + k + data


def info(key: str, value: Any) -> bytes:
    """``I``: one information entry, e.g. ``info("sys_name", "trirotor-sitl")``,
    ``info("uint32_t ver_sw_release", 0x00010000)``, ``info("int32_t time_ref_utc", 0)``."""
    return message(MSG_INFO, _key_value(key, value))


def multi_info(key: str, value: Any, is_continued: bool = False) -> bytes:
    """``M``: one part of a long or repeated information entry (is_continued: it extends the previous one)."""
    return message(MSG_INFO_MULTIPLE, bytes((int(is_continued),)) + _key_value(key, value))


def parameter(name: str, value: int | float) -> bytes:
    """``P``: a parameter value; int (and bool) → int32_t, float → float. In the definitions section it is
    the initial value, in the data section a change (readers stamp it with the last data timestamp)."""
    if isinstance(value, bool) or isinstance(value, int):
        v = int(value)
        if not _INT32_MIN <= v <= _INT32_MAX:
            raise FormatError(f"parameter {name}: {v} does not fit int32_t")
        return message(MSG_PARAMETER, _key_value(f"int32_t {name}", v))
    if isinstance(value, float):
        return message(MSG_PARAMETER, _key_value(f"float {name}", value))
    raise FormatError(f"parameter {name}: {type(value).__name__} is neither int nor float")


# ---------------------------------------------------------------------------------------------- data section
def format_message(name: str, fields: Sequence[tuple[str, str]]) -> bytes:
    """``F``: ``name:type field;type[N] field;…`` for (type, field) pairs."""
    body = name + ":" + "".join(f"{t} {n};" for t, n in fields)
    return message(MSG_FORMAT, body.encode("ascii"))


def subscription(msg_id: int, name: str, multi_id: int = 0) -> bytes:
    """``A``: data with ``msg_id`` are instance ``multi_id`` of format ``name`` (before its first ``D``)."""
    return message(MSG_SUBSCRIPTION, struct.pack("<BH", multi_id, msg_id) + name.encode("ascii"))


def data(msg_id: int, payload: bytes) -> bytes:
    """``D``: one record of subscription ``msg_id``, laid out exactly as its format (Topic.data_message)."""
    return message(MSG_DATA, struct.pack("<H", msg_id) + payload)


def logged_string(level: int, timestamp_us: int, text: str) -> bytes:
    """``L``: a logged text with its level 0 (emergency) … 7 (debug) as an ASCII digit and its timestamp
    [µs]. Text too long for one message is cut (on a character boundary)."""
    lvl = min(max(int(level), 0), 7)
    raw = text.encode("utf-8")
    room = MAX_PAYLOAD - 9
    if len(raw) > room:
        raw = raw[:room].decode("utf-8", "ignore").encode("utf-8")
    return message(MSG_LOGGING, struct.pack("<BQ", ord("0") + lvl, timestamp_us) + raw)


def sync() -> bytes:
    """``S``: the sync magic that lets a reader resynchronise after corrupt bytes."""
    return message(MSG_SYNC, SYNC_MAGIC)


def dropout(duration_ms: int) -> bytes:
    """``O``: data were lost for ``duration_ms`` [ms] (clamped to 0…65535)."""
    return message(MSG_DROPOUT, struct.pack("<H", min(max(int(duration_ms), 0), 0xFFFF)))


# ---------------------------------------------------------------------------------------------- topics
_SCALAR, _ARRAY, _STRING = 0, 1, 2


class Topic:
    """One logged record type (a uORB topic): a name and ordered (type, field) pairs, the first being
    ``("uint64_t", "timestamp")`` [µs]. Arrays are written ``("float[4]", "q")``; ``"float[4] q"`` strings
    work too.

    Values are given without the timestamp, either as a tuple in field order (arrays as sequences of exactly
    N items, char[N] as str or bytes, NUL-padded or cut to N bytes) or as a mapping by field name, where a
    missing field takes its default (NaN for float/double, 0 for integers, False for bool, "" for char). A
    topic with arrays also takes the flat form, the fastest: a tuple of ``n_flat`` values with the arrays
    spread out (char[N] as bytes), told apart from the field form by its length.
    """

    __slots__ = ("name", "fields", "size", "n_flat", "_struct", "_msg_struct", "_kinds", "_counts", "_simple",
                 "_names", "_name_set", "_defaults")

    def __init__(self, name: str, fields: Sequence[tuple[str, str] | str]) -> None:
        if not _NAME_RE.match(name):
            raise FormatError(f"topic name {name!r} is not a valid identifier")
        pairs: list[tuple[str, str]] = []
        for f in fields:
            t, n = f.split() if isinstance(f, str) else f
            pairs.append((t.strip(), n.strip()))
        if not pairs or pairs[0] != ("uint64_t", "timestamp"):
            raise FormatError(f"topic {name}: the first field must be 'uint64_t timestamp'")
        names = [n for _, n in pairs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise FormatError(f"topic {name}: fields declared twice: {dup}")
        codes, kinds, counts, defaults = [], [], [], []
        for t, n in pairs:
            if not _NAME_RE.match(n):
                raise FormatError(f"topic {name}: field name {n!r} is not a valid identifier")
            base, count = parse_type(t)
            if base == "char":
                codes.append(f"{max(count, 1)}s")
                kinds.append(_STRING)
                defaults.append("")
            else:
                codes.append(f"{count}{TYPE_CODES[base]}" if count else TYPE_CODES[base])
                kinds.append(_ARRAY if count else _SCALAR)
                d: Any = math.nan if base in _FLOAT_TYPES else (False if base == "bool" else 0)
                defaults.append((d,) * count if count else d)
            counts.append(count)
        self.name = name
        self.fields: tuple[tuple[str, str], ...] = tuple(pairs)
        body = "".join(codes)
        self._struct = struct.Struct("<" + body)
        self._msg_struct = struct.Struct("<HBH" + body)  # a whole D message: size, type, msg_id, record
        self.size = self._struct.size  # [bytes] of one record
        if self.size + 2 > MAX_PAYLOAD:
            raise FormatError(f"topic {name}: a record of {self.size} bytes does not fit a ULog message")
        self._kinds = tuple(kinds[1:])
        self._counts = tuple(counts[1:])
        self._simple = all(k == _SCALAR for k in self._kinds)
        flat = sum(max(c, 1) if k == _ARRAY else 1 for k, c in zip(self._kinds, self._counts))
        self.n_flat = flat if flat != len(self._kinds) else -1  # length of the flat form (-1: no such form)
        self._names = tuple(names[1:])
        self._name_set = frozenset(self._names)
        self._defaults = tuple(defaults[1:])

    def __repr__(self) -> str:
        return f"Topic({self.name!r}, {len(self.fields)} fields, {self.size} bytes)"

    def format_message(self) -> bytes:
        """This topic's ``F`` message."""
        return format_message(self.name, self.fields)

    def _flat(self, timestamp_us: int, values: Sequence[Any] | Mapping[str, Any]) -> Sequence[Any]:
        if type(values) is tuple and len(values) == self.n_flat:  # already flat: the fast path
            return (timestamp_us, *values)
        if isinstance(values, Mapping):
            if not values.keys() <= self._name_set:
                unknown = sorted(set(values) - self._name_set)
                raise FormatError(f"topic {self.name}: unknown fields {unknown}")
            values = [values.get(n, d) for n, d in zip(self._names, self._defaults)]
        elif len(values) != len(self._kinds):
            raise FormatError(f"topic {self.name}: {len(values)} values for {len(self._kinds)} fields "
                              "(the timestamp is passed separately)")
        if self._simple:
            return [timestamp_us, *values]
        flat = [timestamp_us]
        append, extend = flat.append, flat.extend
        for kind, count, v in zip(self._kinds, self._counts, values):
            if kind == _SCALAR:
                append(v)
            elif kind == _ARRAY:
                if len(v) != count:
                    raise FormatError(f"topic {self.name}: {len(v)} values for a [{count}] array field")
                extend(v)
            else:
                append(v.encode("utf-8") if isinstance(v, str) else v)
        return flat

    def pack(self, timestamp_us: int, values: Sequence[Any] | Mapping[str, Any]) -> bytes:
        """The raw record (the ``D`` payload after msg_id): timestamp [µs] then the values in field order."""
        try:
            return self._struct.pack(*self._flat(timestamp_us, values))
        except struct.error as e:
            raise FormatError(f"topic {self.name}: {e}") from None

    def data_message(self, msg_id: int, timestamp_us: int,
                     values: Sequence[Any] | Mapping[str, Any]) -> bytes:
        """The complete ``D`` message of one record (one struct call: header, msg_id and record)."""
        try:
            return self._msg_struct.pack(self.size + 2, MSG_DATA, msg_id, *self._flat(timestamp_us, values))
        except struct.error as e:
            raise FormatError(f"topic {self.name}: {e}") from None

    def unpack(self, record: bytes) -> tuple[Any, ...]:
        """A packed record back to (timestamp, values…) with arrays flat (for tests and tools)."""
        return self._struct.unpack(record)
