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
"""
from __future__ import annotations

import struct
from collections import deque
from typing import Callable

from pymavlink.dialects.v20 import common as m

from autopilot.core.params import INT32, ParamError, ParamStore

TYPE_OF = {"REAL32": m.MAV_PARAM_TYPE_REAL32, "INT32": m.MAV_PARAM_TYPE_INT32}


_F, _I = struct.Struct("<f"), struct.Struct("<i")


def int_to_wire(v: int) -> float:
    """An INT32 parameter in the float field, bytewise (PX4)."""
    return _F.unpack(_I.pack(int(v)))[0]


def wire_to_int(f: float) -> int:
    """The INT32 a bytewise-encoded float field carries."""
    return _I.unpack(_F.pack(f))[0]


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

    def request_list(self) -> None:
        self._queue.extend(i for i in range(len(self.store)) if i not in self._queue)

    def pending(self, budget: int) -> list:
        out = []
        while self._queue and len(out) < budget:
            out.append(self.value_msg(self.store.order[self._queue.popleft()]))
        return out

    def request_read(self, msg) -> tuple[list, str]:
        if msg.param_index >= 0:
            if msg.param_index >= len(self.store):
                return [], f"param read: index {msg.param_index} out of range (0..{len(self.store) - 1})"
            return [self.value_msg(self.store.order[msg.param_index])], ""
        name = _name(msg.param_id)
        if name not in self.store.defs:
            return [], f"param read: unknown parameter {name!r}"
        return [self.value_msg(name)], ""

    def set(self, msg) -> tuple[list, str]:
        """(messages, refusal reason or "")."""
        name = _name(msg.param_id)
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
