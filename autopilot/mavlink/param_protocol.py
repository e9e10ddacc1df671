"""The MAVLink parameter protocol over a ParamStore. Pure: returns the messages to send.

PARAM_REQUEST_LIST streams every parameter (paced by the caller through :meth:`pending`); PARAM_REQUEST_READ by
name or index; PARAM_SET is always answered with PARAM_VALUE (the new value, or the old one with a STATUSTEXT
reason when refused: unknown name, wrong type, NaN, out of range, unstable gains, not while armed). Values travel
as REAL32, or INT32 C-cast (the integer as a float; AUTOPILOT_VERSION says PARAM_ENCODE_C_CAST).
"""
from __future__ import annotations

from collections import deque
from typing import Callable

from pymavlink.dialects.v20 import common as m

from autopilot.core.params import INT32, ParamError, ParamStore

TYPE_OF = {"REAL32": m.MAV_PARAM_TYPE_REAL32, "INT32": m.MAV_PARAM_TYPE_INT32}


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]


class ParamProtocol:
    def __init__(self, store: ParamStore, check: Callable[[str, float], float]) -> None:
        self.store = store
        self.check = check  # validates one value against ranges and cross-parameter rules (raises ParamError)
        self._queue: deque[int] = deque()

    def value_msg(self, name: str):
        d = self.store.defs[name]
        return m.MAVLink_param_value_message(name.encode(), float(self.store[name]), TYPE_OF[d.type],
                                             len(self.store), self.store.index(name))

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
        try:
            value = self.check(name, msg.param_value)
            if d.type == INT32:
                value = float(int(value))
            self.store.set(name, value, armed=False)  # armed-ness was checked by self.check
        except ParamError as e:
            return [self.value_msg(name)], f"param refused: {e}"
        return [self.value_msg(name)], ""
