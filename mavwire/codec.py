"""MAVLink 2 frames for the per-step HIL path, without pymavlink's byte-by-byte parser. Pure: no I/O, no clock.

pymavlink parses a frame one byte at a time in Python (~7-16 µs a frame here) and builds two objects per packed
message; at 250 Hz in lockstep that is a large share of the step. This module packs and unpacks whole frames
with one ``struct`` call and a C CRC (``fastcrc``, which pymavlink itself uses), for a short list of message types
whose layout it reads from pymavlink's generated classes (field order, array lengths, CRC_EXTRA), so the wire
format is pymavlink's by construction; ``tests/contract/test_mavwire.py`` checks it byte for byte both ways.

It is the *fast path only*. ``Reader.parse`` accepts a datagram only when it is, from its first byte to its last,
a run of unsigned MAVLink 2 frames of known types with correct lengths and CRCs; anything else (garbage, a
truncated or signed frame, MAVLink 1, an unknown message) returns ``None`` and the caller hands the datagram to
pymavlink's robust parser, which counts the bad bytes as before. Decoded messages are light read-only views that
answer the pymavlink calls the callers use (``get_msgId``, ``get_srcSystem``, ``get_srcComponent``, ``get_type``,
field attributes in pymavlink's units and declared order; arrays as tuples). Message types with text (char
array) fields are refused when a Spec is built: they are not per-step traffic, and pymavlink handles them.

Both processes use it the way both use pymavlink: it is a MAVLink library, not code of either side.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import inspect
import operator
import struct
from typing import Any, Final, Iterable

from fastcrc.crc16 import mcrf4xx

from mavwire.views import view_class

MAGIC_V2: Final = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid low 16, high 8
HEADER_LEN = HEADER.size  # 10
CRC = struct.Struct("<H")

__all__ = ["CRC", "HEADER", "HEADER_LEN", "MAGIC_V2", "Reader", "Spec", "Writer", "specs"]


class Spec:
    """The wire layout of one message type, read from its pymavlink class (``MAVLink_<name>_message``)."""

    def __init__(self, cls: Any) -> None:  # a pymavlink message class
        self.id: int = cls.id
        self.name: str = cls.msgname
        self.crc_extra = bytes([cls.crc_extra])
        self.struct: struct.Struct = cls.unpacker
        self.size = self.struct.size
        names = list(cls.fieldnames)  # declared order; the wire order is cls.ordered_fieldnames
        if "char" in cls.fieldtypes:  # pymavlink turns char[N] into NUL-cut text; not needed on the hot path
            raise ValueError(f"{self.name}: has a char array field; mavwire handles numeric messages only "
                             f"(use pymavlink)")
        for extra in ("src_system_", "src_component_"):
            if extra in names:
                raise ValueError(f"{self.name}: field {extra!r} collides with the view's source fields")
        lengths: list[int] = list(cls.lengths)  # per wire field: values it takes in the flat struct tuple
        starts = [sum(lengths[:k]) for k in range(len(lengths))]
        wire_of: list[int] = list(cls.orders)  # declared index -> wire index
        self._pack_plan: list[tuple[int, int]] = [(cls.fieldnames.index(n), lengths[k])
                                                  for k, n in enumerate(cls.ordered_fieldnames)]
        # per declared field: (first flat index, length)
        self._unpack_plan: list[tuple[int, int]] = [(starts[wire_of[i]], lengths[wire_of[i]])
                                                    for i in range(len(names))]
        # trailing fields with defaults in pymavlink's constructor (MAVLink 2 extensions) may be left out
        params = list(inspect.signature(cls.__init__).parameters.values())[1:]
        self._n_required: int = sum(1 for p in params if p.default is inspect.Parameter.empty)
        self._defaults: tuple[Any, ...] = tuple(p.default for p in params)
        self._scalar_only: bool = all(n == 1 for _, n in self._unpack_plan)
        perm = [s for s, _ in self._unpack_plan]
        wire_index = [i for i, _ in self._pack_plan]  # per wire field: its declared index
        # C-level reorderings (declared <-> wire order) for messages of two or more scalar fields, the common
        # case; itemgetter returns a tuple only for two or more indices
        self._reorder: bool = self._scalar_only and len(names) >= 2
        self._to_wire: Any = operator.itemgetter(*wire_index) if self._reorder else None
        self._to_view: Any = operator.itemgetter(*perm) if self._reorder else None
        # the wire order is the declared order (HIL_SENSOR, for one): nothing to reorder at all
        self._identity: bool = self._reorder and wire_index == list(range(len(names)))
        self.view = view_class(self.id, self.name, names)
        self._tuple_new: Any = tuple.__new__  # builds a view without its interpreted namedtuple __new__ (same tuple)

    def _flat(self, values: tuple[Any, ...] | list[Any]) -> tuple[Any, ...]:
        """Field values in declared order (arrays as sequences) → the struct's flat wire-order tuple."""
        if self._reorder and len(values) == len(self._defaults):
            return tuple(values) if self._identity else self._to_wire(values)
        if len(values) != len(self._defaults):
            if not self._n_required <= len(values) <= len(self._defaults):
                raise ValueError(f"{self.name}: {len(values)} field values, expected {self._n_required}"
                                 f"..{len(self._defaults)}")
            values = (*values, *self._defaults[len(values):])
        flat: list[Any] = []
        for i, n in self._pack_plan:
            v = values[i]
            if n == 1:
                flat.append(v)
            else:
                if len(v) != n:
                    raise ValueError(f"{self.name}: array field {i} needs {n} values, got {len(v)}")
                flat.extend(v)
        return tuple(flat)

    def payload(self, values: tuple[Any, ...] | list[Any]) -> bytes:
        """Payload bytes for field values in declared order (arrays as sequences), trailing zeros cut as MAVLink 2
        requires (at least one byte stays)."""
        return self.struct.pack(*self._flat(values)).rstrip(b"\x00") or b"\x00"

    def through(self, values: tuple[Any, ...] | list[Any], sysid: int, compid: int) -> Any:
        """The view a receiver decodes from a frame of these field values, without the frame: the payload
        struct's packing and unpacking (float32 rounding, integer widths and range checks) and nothing else, so
        the values are bit for bit those of ``Reader.parse(Writer.pack(...))`` (tests/contract/test_mavwire.py).
        For exchanges inside one process (the in-process SITL), where framing and CRC only cost time."""
        return self._view_of(self.struct.unpack(self.struct.pack(*self._flat(values))), sysid, compid)

    def decode(self, payload: bytes, sysid: int, compid: int) -> Any:
        """The view of a payload (zero-padded to full length first, as MAVLink 2 truncation requires)."""
        if len(payload) < self.size:
            payload = payload + bytes(self.size - len(payload))
        return self._view_of(self.struct.unpack(payload[:self.size]), sysid, compid)

    def _view_of(self, t: tuple[Any, ...], sysid: int, compid: int) -> Any:
        """The view of one unpacked flat wire-order tuple."""
        if self._reorder:
            return self._tuple_new(self.view, (t if self._identity else self._to_view(t)) + (sysid, compid))
        vals: list[Any] = []
        for s, n in self._unpack_plan:
            vals.append(t[s] if n == 1 else t[s:s + n])
        vals.append(sysid)
        vals.append(compid)
        return self._tuple_new(self.view, vals)


class Writer:
    """Frames messages from one (sysid, compid) with one running sequence number."""

    def __init__(self, sysid: int, compid: int) -> None:
        self.sysid, self.compid = sysid, compid
        self.seq = 0

    def pack(self, spec: Spec, *values: Any) -> bytes:
        """One MAVLink 2 frame of ``spec`` with field values in declared order (as pymavlink's constructor)."""
        p = spec.payload(values)
        head = HEADER.pack(MAGIC_V2, len(p), 0, 0, self.seq, self.sysid, self.compid, spec.id & 0xFFFF, spec.id >> 16)
        self.seq = (self.seq + 1) & 0xFF
        body = head + p
        return body + CRC.pack(mcrf4xx(body[1:] + spec.crc_extra))

    def pack_message(self, msg: Any, mav: Any) -> bytes:
        """Any pymavlink message object, framed by the pymavlink ``mav`` object on this writer's sequence."""
        mav.seq = self.seq
        mav.srcSystem, mav.srcComponent = self.sysid, self.compid
        data = msg.pack(mav)  # pymavlink advances its sequence in send(), not in pack()
        self.seq = (self.seq + 1) & 0xFF
        return data


class Reader:
    """Decodes datagrams made only of clean frames of the given message types (see the module docstring)."""

    def __init__(self, specs: Iterable[Spec]) -> None:
        self.specs = {s.id: s for s in specs}
        self.fast = 0  # datagrams decoded here
        self.fallback = 0  # datagrams left to the robust parser

    def parse(self, data: bytes) -> list | None:
        """The decoded messages of ``data``, or None when any part of it is not a clean known frame."""
        out = []
        pos, end = 0, len(data)
        specs = self.specs
        while pos < end:
            if end - pos < HEADER_LEN + 2 or data[pos] != MAGIC_V2:
                self.fallback += 1
                return None
            _, n, incompat, _, _, sysid, compid, lo, hi = HEADER.unpack_from(data, pos)
            spec = specs.get(lo | (hi << 16))
            stop = pos + HEADER_LEN + n
            if spec is None or incompat != 0 or stop + 2 > end:
                self.fallback += 1
                return None
            if mcrf4xx(data[pos + 1:stop] + spec.crc_extra) != CRC.unpack_from(data, stop)[0]:
                self.fallback += 1
                return None
            out.append(spec.decode(data[pos + HEADER_LEN:stop], sysid, compid))
            pos = stop + 2
        if not out:
            self.fallback += 1
            return None
        self.fast += 1
        return out


def specs(*classes: Any) -> list[Spec]:
    """One Spec per pymavlink message class, in the given order."""
    return [Spec(c) for c in classes]
