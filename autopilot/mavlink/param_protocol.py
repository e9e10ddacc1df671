"""The MAVLink parameter protocol over a ParamStore. Pure: returns the messages to send.

PARAM_REQUEST_LIST streams every parameter (paced by the caller through :meth:`pending`); PARAM_REQUEST_READ by
name or index; PARAM_SET is always answered with PARAM_VALUE (the new value, or the old one with a STATUSTEXT
reason when refused: unknown name, wrong type, NaN, out of range, unstable gains, not while armed); an accepted one
is announced once more on every link with the next queued values, as PX4 does.

Encoding (docs/mavlink.md §7): REAL32 values as floats; INT32 values **bytewise**, as PX4 sends them and MAVSDK and
QGroundControl expect of a PX4 vehicle (the integer's four bytes in the float field; AUTOPILOT_VERSION says
PARAM_ENCODE_BYTEWISE). A PARAM_SET of an INT32 in the older C-cast form (the integer as a float, as some ground
stations send it) is understood too: this vehicle's integer parameters are small, so of the two readings at most
one is a valid value, and the answer is encoded the way the request was.

``_HASH_CHECK`` (PX4's mavlink_parameters.cpp; QGroundControl's parameter cache): a PARAM_REQUEST_LIST that starts
a dump first sends PARAM_VALUE ``_HASH_CHECK`` (type UINT32, index 65535 (−1), the count of parameters, the hash's
four bytes in the float field), then every parameter. The hash is PX4's ``param_hash_check``: crc32part (the
reflected 0xEDB88320 CRC with no inversions, from 0) over the parameters in name order, each name's bytes then the
four bytes of its value as sent. QGroundControl computes the same over its cache and, when they match, answers
PARAM_SET ``_HASH_CHECK``, which stops the dump (it loads the cache instead); nothing is sent back. A
PARAM_REQUEST_READ of ``_HASH_CHECK`` by name answers the hash alone. With MAV_HASH_CHK_EN 0 the dump is not
stopped.
"""
from __future__ import annotations

import struct
from collections import deque
from typing import Callable

from pymavlink.dialects.v20 import common as m

from autopilot.core.params import INT32, ParamError, ParamStore
from autopilot.mavlink import param_pack

TYPE_OF = {"REAL32": m.MAV_PARAM_TYPE_REAL32, "INT32": m.MAV_PARAM_TYPE_INT32}
HASH_NAME = "_HASH_CHECK"
HASH_INDEX = -1  # in the dump queue: the hash goes first
NO_INDEX = 65535  # param_index −1 on the wire (uint16)


_F, _I = struct.Struct("<f"), struct.Struct("<i")


def int_to_wire(v: int) -> float:
    """An INT32 parameter in the float field, bytewise (PX4)."""
    return _F.unpack(_I.pack(int(v)))[0]


def wire_to_int(f: float) -> int:
    """The INT32 a bytewise-encoded float field carries."""
    return _I.unpack(_F.pack(f))[0]


def crc32_part(data: bytes, crc: int = 0) -> int:
    """PX4's crc32part (QGroundControl's QGC::crc32): the reflected 0xEDB88320 CRC, no pre- or post-inversion."""
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]


class ParamProtocol:
    def __init__(self, store: ParamStore, check: Callable[[str, float], float]) -> None:
        self.store = store
        self.check = check  # validates one value against ranges and cross-parameter rules (raises ParamError)
        self._queue: deque[int] = deque()

    def value_msg(self, name: str, c_cast: bool = False):
        d = self.store.defs[name]
        v = float(self.store[name])
        if d.type == INT32 and not c_cast:
            v = int_to_wire(int(v))
        return m.MAVLink_param_value_message(name.encode(), v, TYPE_OF[d.type], len(self.store), self.store.index(name))

    def _int_value(self, name: str, f: float) -> tuple[float, bool]:
        """(the integer a PARAM_SET of an INT32 means, whether it came C-cast): the bytewise reading if it is a
        value the parameter can take, else the C-cast one."""
        d = self.store.defs[name]
        b = wire_to_int(f)
        integral = f == f and abs(f) < 2 ** 24 and f == int(f)
        if d.min <= b <= d.max:
            return float(b), False
        if integral and d.min <= f <= d.max:
            return f, True
        # neither is a valid value: judge (and report) the reading that looks like what was meant
        return (f, True) if integral and f != 0.0 else (float(b), False)

    def param_hash(self) -> int:
        """PX4's param_hash_check over the current values (see the module docstring)."""
        crc = 0
        for name in sorted(self.store.order):
            crc = crc32_part(name.encode(), crc)
            crc = crc32_part(_F.pack(self.value_msg(name).param_value), crc)
        return crc

    def hash_msg(self):
        h = _I.unpack(struct.pack("<I", self.param_hash()))[0]
        return m.MAVLink_param_value_message(HASH_NAME.encode(), int_to_wire(h), m.MAV_PARAM_TYPE_UINT32,
                                             len(self.store), NO_INDEX)

    def request_list(self) -> None:
        if not self._queue:  # a new dump starts with the hash (a restart during a dump does not: PX4)
            self._queue.append(HASH_INDEX)
        self._queue.extend(i for i in range(len(self.store)) if i not in self._queue)

    def pending(self, budget: int) -> list:
        out = []
        while self._queue and len(out) < budget:
            i = self._queue.popleft()
            out.append(self.hash_msg() if i == HASH_INDEX else self.value_msg(self.store.order[i]))
        return out

    def request_read(self, msg) -> tuple[list, str]:
        if msg.param_index < 0 and _name(msg.param_id) == HASH_NAME:
            return [self.hash_msg()], ""
        if msg.param_index >= 0:
            if msg.param_index >= len(self.store):
                return [], f"param read: index {msg.param_index} out of range (0..{len(self.store) - 1})"
            return [self.value_msg(self.store.order[msg.param_index])], ""
        name = _name(msg.param_id)
        if name not in self.store.defs:
            return [], f"param read: unknown parameter {name!r}"
        return [self.value_msg(name)], ""

    # ------------------------------------------------------------------ @PARAM/param.pck (MAVLink FTP)
    def pack(self, with_defaults: bool) -> bytes:
        """Every parameter as the packed file (mavlink/param_pack.py), in the protocol's index order."""
        entries = []
        for name in self.store.order:
            d = self.store.defs[name]
            entries.append(param_pack.PackedParam(name, param_pack.INT32 if d.type == INT32 else param_pack.FLOAT,
                                                  float(self.store[name]), float(d.default)))
        return param_pack.pack(entries, len(self.store), with_defaults)

    def load(self, data: bytes) -> str:
        """Set the parameters of an uploaded packed file: every one is checked as a PARAM_SET would be (known
        name, range and cross-parameter rules, armed-ness) before any is set; "" or the refusal (nothing set).
        The file's type need not be the parameter's: an integer type carries a float parameter's value exactly
        (MAVProxy's ``param ftpload`` packs 12.0 as an int8), and a float one an integer parameter's when it is
        integral. Each one set is announced once more to every link, as a PARAM_SET's is."""
        try:
            entries = param_pack.unpack(data)
        except param_pack.PackError as e:
            return f"param.pck refused: {e}"
        checked: list[tuple[str, float]] = []
        for e in entries:
            d = self.store.defs.get(e.name)
            if d is None:
                return f"param.pck refused: unknown parameter {e.name!r}"
            if d.type == INT32 and e.value != int(e.value):
                return f"param.pck refused: {e.name} is an integer parameter, the file has {e.value:g}"
            try:
                value = self.check(e.name, e.value)
            except ParamError as err:
                return f"param.pck refused: {err}"
            checked.append((e.name, float(int(value)) if d.type == INT32 else value))
        for name, value in checked:
            self.store.set(name, value, armed=False)  # armed-ness was checked by self.check
            i = self.store.order.index(name)
            if i not in self._queue:
                self._queue.append(i)
        return ""

    def set(self, msg) -> tuple[list, str]:
        """(messages, refusal reason or "")."""
        name = _name(msg.param_id)
        if name == HASH_NAME:  # QGroundControl's cache matched: the dump stops, nothing is answered (PX4)
            if self.store.defs.get("MAV_HASH_CHK_EN") is None or int(self.store["MAV_HASH_CHK_EN"]):
                self._queue.clear()
            return [], ""
        if name not in self.store.defs:
            return [], f"param set refused: unknown parameter {name!r}"
        d = self.store.defs[name]
        if msg.param_type != TYPE_OF[d.type]:
            return [self.value_msg(name)], f"param refused: {name} is {d.type}, got type {msg.param_type}"
        value, c_cast = (self._int_value(name, msg.param_value) if d.type == INT32 else (msg.param_value, False))
        try:
            value = self.check(name, value)
            if d.type == INT32:
                value = float(int(value))
            self.store.set(name, value, armed=False)  # armed-ness was checked by self.check
        except ParamError as e:
            return [self.value_msg(name, c_cast)], f"param refused: {e}"
        i = self.store.order.index(name)
        if i not in self._queue:  # PX4 also announces a changed parameter once more to every link (its
            self._queue.append(i)  # send_untransmitted): MAVSDK's param subscriptions (the failure plugin's
            #                        view of SYS_FAILURE_EN) hear only such unsolicited values, not the answer
        return [self.value_msg(name, c_cast)], ""
