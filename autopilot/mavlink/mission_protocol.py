"""The vehicle side of the MAVLink mission protocol (pure), for mission, fence and rally plans, as PX4 does it.

One transfer at a time, with one partner (link, sysid, compid):

* **Upload.** MISSION_COUNT → MISSION_REQUEST_INT seq 0 (MISSION_REQUEST in float mode), re-sent every
  :data:`RETRY_S` until the item arrives; each MISSION_ITEM_INT / MISSION_ITEM in sequence is validated
  (``navigation.plan.validate_item``; a failure is answered with its MISSION_ACK code and ends the transfer); an item
  out of sequence is dropped (the retry asks again). After the last one the whole plan goes to ``commit``, which
  validates it (once, in the vehicle: the same check for an upload, a stored plan and a plan file); MISSION_ACK
  ACCEPTED follows (with the plan id where the dialect has ``opaque_id``), or the vehicle's MAV_MISSION_RESULT and
  reason. COUNT 0 clears; COUNT above the type's capacity is NO_SPACE; a COUNT from anyone else during a
  transfer is ERROR (the transfer goes on). :data:`TIMEOUT_S` without a message from the partner, a cancel
  (MISSION_ACK from the partner) or any error ends the transfer and the committed plan is never touched.
* **Download.** MISSION_REQUEST_LIST → MISSION_COUNT; each MISSION_REQUEST_INT / MISSION_REQUEST for the next seq or
  the previous one (a repeat) is answered with the stored item, unchanged; any other seq is ERROR. The partner's
  MISSION_ACK ends it. The vehicle does not retry (the ground station does).
* **Clear.** MISSION_CLEAR_ALL (0, 1, 2 or 255 = all) commits empty plans, MISSION_ACK ACCEPTED echoes the type.
* **Set current.** MISSION_SET_CURRENT goes to ``set_current``; nothing is sent (the vehicle's MISSION_CURRENT is
  the answer), a refusal becomes a text in :attr:`MissionProtocol.events`.

Only messages whose target is this system and this component, MAV_COMP_ID_MISSIONPLANNER (190) or 0 are handled.
Times are wall-clock seconds passed in (``now_s``); replies go back on the link the request came from.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import MissionItem, Plan
from autopilot.navigation import plan as pl

RETRY_S = 0.25  # [s] a pending MISSION_REQUEST(_INT) is re-sent this often (PX4 MAVLINK_MISSION_RETRY_TIMEOUT)
TIMEOUT_S = 5.0  # [s] a transfer ends after this long without a message from its partner (PX4 PROTOCOL_TIMEOUT)
MISSIONPLANNER_COMPID = 190
_INT32_MIN, _INT32_HIGH = -(2**31), 2**31 - 2  # the finite int32 range (INT32_MAX is "no value")


class Outgoing(NamedTuple):
    """A message to send on one link."""

    link: int
    msg: Any  # a pymavlink MAVLink_message


class _Partner(NamedTuple):
    link: int
    sysid: int
    compid: int


@dataclass
class _Upload:
    partner: _Partner
    mission_type: int
    count: int
    int_mode: bool
    last_rx_s: float  # [s] the partner's last mission message
    last_tx_s: float  # [s] our last request
    items: list[MissionItem] = field(default_factory=list)

    @property
    def next_seq(self) -> int:
        return len(self.items)


@dataclass
class _Download:
    partner: _Partner
    plan: Plan  # a snapshot taken at MISSION_REQUEST_LIST: a commit meanwhile does not mix plans
    last_rx_s: float  # [s]
    next_seq: int = 0


def _build(cls, **fields):
    """A message of ``cls`` with the fields that its installed definition has (extensions may be missing)."""
    return cls(**{k: v for k, v in fields.items() if k in cls.fieldnames})


def _to_int(v: float, scale: float) -> int:
    """A float x/y from MISSION_ITEM as MissionItem stores it: NaN → UNSET_INT, others clamped to the int32 range."""
    if math.isnan(v):
        return pl.UNSET_INT
    if math.isinf(v):
        return _INT32_MIN if v < 0 else _INT32_HIGH
    return min(max(round(v * scale), _INT32_MIN), _INT32_HIGH)


def _to_float(v: int, scale: float) -> float:
    return math.nan if v == pl.UNSET_INT else v / scale


def item_from_msg(msg, is_int: bool) -> MissionItem:
    """The MissionItem a MISSION_ITEM_INT (``is_int``) or MISSION_ITEM carries. Float x/y are degrees in the global
    frames (stored as degE7), raw param5/param6 otherwise."""
    if is_int:
        x, y = msg.x, msg.y
    else:
        scale = 1e7 if msg.frame in pl.GLOBAL_FRAMES else 1.0
        x, y = _to_int(msg.x, scale), _to_int(msg.y, scale)
    return MissionItem(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1, msg.param2,
                       msg.param3, msg.param4, x, y, msg.z, getattr(msg, "mission_type", 0))


def item_msg(item: MissionItem, target: tuple[int, int], is_int: bool):
    """MISSION_ITEM_INT (``is_int``) or MISSION_ITEM for ``item``, to (sysid, compid) ``target``."""
    if is_int:
        cls, x, y = m.MAVLink_mission_item_int_message, item.x, item.y
    else:
        scale = 1e7 if item.frame in pl.GLOBAL_FRAMES else 1.0
        cls, x, y = m.MAVLink_mission_item_message, _to_float(item.x, scale), _to_float(item.y, scale)
    return _build(cls, target_system=target[0], target_component=target[1], seq=item.seq, frame=item.frame,
                  command=item.command, current=item.current, autocontinue=item.autocontinue, param1=item.param1,
                  param2=item.param2, param3=item.param3, param4=item.param4, x=x, y=y, z=item.z,
                  mission_type=item.mission_type)


class MissionProtocol:
    """The mission microservice of one vehicle, over any number of links.

    ``get_plan(mission_type)`` returns the committed plan; ``commit(plan)`` validates a new one and makes it the
    vehicle's, returning (MAV_MISSION_RESULT, reason): ACCEPTED, or the code and the reason of its refusal (→
    MISSION_ACK); ``set_current(seq)`` returns "" or a refusal reason.
    :meth:`handle` and :meth:`tick` return the messages to send; :attr:`events` collects texts for people
    (timeouts, refusals), which the caller drains (e.g. into STATUSTEXT)."""

    def __init__(self, sysid: int, compid: int, get_plan: Callable[[int], Plan],
                 commit: Callable[[Plan], tuple[int, str]],
                 set_current: Callable[[int], str]) -> None:
        self.sysid, self.compid = sysid, compid
        self.get_plan, self.commit, self.set_current = get_plan, commit, set_current
        self.events: list[str] = []
        self._upload: _Upload | None = None
        self._download: _Download | None = None
        self._done: tuple[_Partner, int, int, int] | None = None  # last upload: partner, type, last seq, plan id
        self._int_mode: dict[_Partner, bool] = {}  # False once a partner used the float messages
        self._handlers = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": lambda msg, p, now: self._on_item(msg, p, now, True),
            "MISSION_ITEM": lambda msg, p, now: self._on_item(msg, p, now, False),
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": lambda msg, p, now: self._on_request(msg, p, now, True),
            "MISSION_REQUEST": lambda msg, p, now: self._on_request(msg, p, now, False),
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_SET_CURRENT": self._on_set_current,
        }

    @property
    def state(self) -> str:
        """The transfer state: "idle", "receiving" (an upload) or "sending" (a download)."""
        return "receiving" if self._upload else "sending" if self._download else "idle"

    # ------------------------------------------------------------------------------------------------- entry points
    def handle(self, msg, link: int, now_s: float) -> list[Outgoing]:
        """React to one message from ``link`` at wall-clock time ``now_s`` [s]; other message types are ignored."""
        handler = self._handlers.get(msg.get_type())
        if handler is None or msg.target_system != self.sysid or \
                msg.target_component not in (self.compid, MISSIONPLANNER_COMPID, 0):
            return []
        return handler(msg, _Partner(link, msg.get_srcSystem(), msg.get_srcComponent()), now_s)

    def tick(self, now_s: float) -> list[Outgoing]:
        """Retries and timeouts at wall-clock time ``now_s`` [s]; call it a few times per RETRY_S."""
        u, d = self._upload, self._download
        if u is not None:
            if now_s - u.last_rx_s >= TIMEOUT_S:
                self._upload = None
                name = pl.TYPE_NAMES[u.mission_type]
                self.events.append(f"{name} upload timed out, the old {name} plan is kept")
            elif now_s - u.last_tx_s >= RETRY_S:
                return [self._request(u, now_s)]
        if d is not None and now_s - d.last_rx_s >= TIMEOUT_S:
            self._download = None
            if d.next_seq < len(d.plan.items):  # every item sent and no ACK (MAVProxy's fence module): done
                self.events.append(f"{pl.TYPE_NAMES[d.plan.mission_type]} download timed out")
        return []

    # ------------------------------------------------------------------------------------------------- messages out
    def _ack(self, p: _Partner, code: int, mission_type: int, opaque_id: int = 0) -> Outgoing:
        return Outgoing(p.link, _build(m.MAVLink_mission_ack_message, target_system=p.sysid,
                                       target_component=p.compid, type=code, mission_type=mission_type,
                                       opaque_id=opaque_id))

    def _request(self, u: _Upload, now_s: float) -> Outgoing:
        u.last_tx_s = now_s
        cls = m.MAVLink_mission_request_int_message if u.int_mode else m.MAVLink_mission_request_message
        p = u.partner
        return Outgoing(p.link, _build(cls, target_system=p.sysid, target_component=p.compid, seq=u.next_seq,
                                       mission_type=u.mission_type))

    def _refuse(self, p: _Partner, code: int, mission_type: int, text: str) -> list[Outgoing]:
        self.events.append(text)
        return [self._ack(p, code, mission_type)]

    def _abort(self, u: _Upload, code: int, text: str) -> list[Outgoing]:
        """End upload ``u`` with MISSION_ACK ``code``; the committed plan is untouched."""
        self._upload = None
        return self._refuse(u.partner, code, u.mission_type, f"{text}; the old {pl.TYPE_NAMES[u.mission_type]} "
                                                             f"plan is kept")

    # ---------------------------------------------------------------------------------------------------- upload
    def _on_count(self, msg, p: _Partner, now_s: float) -> list[Outgoing]:
        t, count = getattr(msg, "mission_type", 0), msg.count
        u = self._upload
        if u is not None:
            if p != u.partner:
                return self._refuse(p, pl.ERROR, t, "plan upload refused: another transfer is in progress")
            if u.items:
                return self._refuse(p, pl.ERROR, t, "plan upload refused: busy receiving items")
            self._upload = None  # a repeated COUNT before item 0: our request was lost; start over
        if self._download is not None:
            if p != self._download.partner:
                return self._refuse(p, pl.ERROR, t, "plan upload refused: a download is in progress")
            self._download = None  # the downloading station has moved on
        if t not in pl.MAX_ITEMS:
            return self._refuse(p, pl.INVALID, t, f"plan upload refused: unknown mission type {t}")
        name = pl.TYPE_NAMES[t]
        if count > pl.MAX_ITEMS[t]:
            return self._refuse(p, pl.NO_SPACE, t, f"{name} upload refused: {count} items, at most "
                                                   f"{pl.MAX_ITEMS[t]}")
        self._done = None
        if count == 0:
            return self._commit(p, pl.make_plan(t, ()))
        self._upload = _Upload(p, t, count, self._int_mode.get(p, True), now_s, now_s)
        return [self._request(self._upload, now_s)]

    def _on_item(self, msg, p: _Partner, now_s: float, is_int: bool) -> list[Outgoing]:
        u, t = self._upload, getattr(msg, "mission_type", 0)
        if u is None or p != u.partner:
            if u is None and self._done is not None and self._done[:3] == (p, t, msg.seq):
                return [self._ack(p, pl.ACCEPTED, t, self._done[3])]  # the last item again: our ACK was lost
            return self._refuse(p, pl.ERROR, t, f"mission item {msg.seq} refused: no upload in progress"
                                if u is None else f"mission item {msg.seq} refused: another upload is in progress")
        u.last_rx_s = now_s
        if t != u.mission_type:
            return self._abort(u, pl.ERROR, f"{pl.TYPE_NAMES[u.mission_type]} upload failed: item {msg.seq} has "
                                         f"mission type {t}")
        if msg.seq != u.next_seq:
            return []  # out of sequence: dropped; the retry asks for the expected one again
        u.int_mode = self._int_mode[p] = is_int
        item = item_from_msg(msg, is_int)
        code, why = pl.validate_item(item)
        if code != pl.ACCEPTED:
            return self._abort(u, code, f"upload refused: {why}")
        u.items.append(item)
        if u.next_seq < u.count:
            return [self._request(u, now_s)]
        self._upload = None
        # the plan as the vehicle keeps it (vertex counts rounded, fence levels set), so that the ACK's id is the
        # one a later download reports and the same upload again is recognised as the plan in force
        return self._commit(p, pl.normalised(pl.make_plan(u.mission_type, u.items)))

    def _commit(self, p: _Partner, plan: Plan) -> list[Outgoing]:
        """Make ``plan`` the vehicle's (unless it is the one it has, as PX4 compares plan ids) and ACK."""
        t, name = plan.mission_type, pl.TYPE_NAMES[plan.mission_type]
        if not plan.items or self.get_plan(t).opaque_id != plan.opaque_id:
            code, reason = self.commit(plan)
            if code != pl.ACCEPTED:
                return self._refuse(p, code, t, f"{name} upload refused: {reason}; the old {name} plan is kept")
        if plan.items:
            self._done = (p, t, len(plan.items) - 1, plan.opaque_id)
        return [self._ack(p, pl.ACCEPTED, t, plan.opaque_id)]

    # -------------------------------------------------------------------------------------------------- download
    def _on_request_list(self, msg, p: _Partner, now_s: float) -> list[Outgoing]:
        t = getattr(msg, "mission_type", 0)
        if self._upload is not None:
            self.events.append("plan download ignored: an upload is in progress")
            return []
        if self._download is not None and p != self._download.partner:
            self.events.append("plan download ignored: another download is already active")
            return []
        self._download = None
        if t not in pl.MAX_ITEMS:
            return self._refuse(p, pl.INVALID, t, f"plan download refused: unknown mission type {t}")
        plan = self.get_plan(t)
        if plan.items:
            self._download = _Download(p, plan, now_s)
        return [Outgoing(p.link, _build(m.MAVLink_mission_count_message, target_system=p.sysid,
                                        target_component=p.compid, count=len(plan.items), mission_type=t,
                                        opaque_id=plan.opaque_id))]

    def _on_request(self, msg, p: _Partner, now_s: float, is_int: bool) -> list[Outgoing]:
        d, t = self._download, getattr(msg, "mission_type", 0)
        if d is None or p != d.partner:
            return []  # no download with this partner: ignored, as PX4 does
        d.last_rx_s = now_s
        self._int_mode[p] = is_int
        n, seq = len(d.plan.items), msg.seq
        if t != d.plan.mission_type or not (seq == d.next_seq or seq == d.next_seq - 1) or seq >= n:
            self._download = None
            return self._refuse(p, pl.ERROR, t, f"plan download failed: request for {pl.TYPE_NAMES.get(t, t)} "
                                                f"item {seq}, expected {d.next_seq} of {n}")
        d.next_seq = max(d.next_seq, seq + 1)
        return [Outgoing(p.link, item_msg(d.plan.items[seq], (p.sysid, p.compid), is_int))]

    # ------------------------------------------------------------------------------------------- ack, clear, current
    def _on_ack(self, msg, p: _Partner, now_s: float) -> list[Outgoing]:
        d, u = self._download, self._upload
        if d is not None and p == d.partner:
            self._download = None  # the end of a download (or its cancel)
        elif u is not None and p == u.partner:
            u.last_rx_s = now_s
            if msg.type == pl.UNSUPPORTED and not u.int_mode:  # MAVSDK's answer to the float request
                u.int_mode = self._int_mode[p] = True
                return [self._request(u, now_s)]
            if msg.type != pl.ACCEPTED:
                self._upload = None
                name = pl.TYPE_NAMES[u.mission_type]
                what = "cancelled" if msg.type == pl.OPERATION_CANCELLED else f"ended (result {msg.type})"
                self.events.append(f"{name} upload {what} by the ground station, the old {name} plan is kept")
        return []

    def _on_clear(self, msg, p: _Partner, now_s: float) -> list[Outgoing]:
        t = getattr(msg, "mission_type", 0)
        if self._download is not None and p == self._download.partner:
            self._download = None  # the downloading station has moved on
        if self._upload is not None or self._download is not None:
            self.events.append("plan clear ignored: a transfer is in progress")
            return []
        types = tuple(pl.MAX_ITEMS) if t == m.MAV_MISSION_TYPE_ALL else (t,) if t in pl.MAX_ITEMS else ()
        if not types:
            return self._refuse(p, pl.INVALID, t, f"plan clear refused: unknown mission type {t}")
        refusals = [f"{pl.TYPE_NAMES[k]} clear refused: {r}" for k in types
                    for code, r in [self.commit(pl.make_plan(k, ()))] if code != pl.ACCEPTED]
        if self._done is not None and self._done[1] in types:
            self._done = None
        if refusals:
            self.events.extend(refusals)
            return [self._ack(p, pl.ERROR, t)]
        return [self._ack(p, pl.ACCEPTED, t)]

    def _on_set_current(self, msg, p: _Partner, now_s: float) -> list[Outgoing]:
        if self._upload is not None or self._download is not None:
            self.events.append("MISSION_SET_CURRENT ignored: a transfer is in progress")
            return []
        n = len(self.get_plan(pl.MISSION).items)
        if msg.seq >= n:
            self.events.append(f"MISSION_SET_CURRENT {msg.seq} refused: the mission has {n} items")
            return []
        reason = self.set_current(msg.seq)
        if reason:
            self.events.append(f"MISSION_SET_CURRENT {msg.seq} refused: {reason}")
        return []
