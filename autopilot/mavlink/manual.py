"""MANUAL_CONTROL (69) → ``ManualInput`` (pure), the choice of one pilot among several senders, and the RC_CHANNELS
telemetry of the sticks.

Axes (MANUAL_CONTROL spec; PX4 and MAVSDK): x = pitch / forward (+ forward stick), y = roll / right, z = throttle
(0..1000 as PX4, QGroundControl and MAVSDK send it; 500 = centre), r = yaw, clockwise positive. Each axis is divided
by 1000 (z → 0..1). INT16_MAX on an axis means "axis invalid": it is read as centred (0, or 0.5 for z) and the
decoder says so. A value outside ±1000 (z outside 0..1000) refuses the whole message: a sender with another
convention must not be flown half-understood. ``target`` must be our system id or 0 (broadcast).

``ManualArbiter`` keeps one current pilot: the last sender wins (PX4 reads any MANUAL_CONTROL on the link), and when a
different (sysid, compid) starts sending while the current one is still fresh (< 0.5 s of vehicle time, PX4's
COM_RC_LOSS_T) the takeover is announced once ("manual control taken over by sys N comp M"). Two sources that keep
sending alternately flap without repeating the announcement.
"""
from __future__ import annotations

from typing import NamedTuple

from pymavlink.dialects.v20 import development as m

from autopilot.commander.radio import RcFrame
from autopilot.core.topics import ManualInput
from autopilot.core.types import Event, Severity

INT16_MAX = 32767  # MANUAL_CONTROL: axis invalid
AXIS_MAX = 1000
FRESH_S = 0.5  # [s] an input younger than this is a live pilot (COM_RC_LOSS_T)
UINT16_MAX = 65535  # RC_CHANNELS: channel unused
RSSI_UNKNOWN = 255


class ManualDecoded(NamedTuple):
    input: ManualInput | None  # None when refused
    reason: str  # why it was refused ("" when accepted)
    notes: tuple[str, ...] = ()  # accepted with remarks (an invalid axis read as centred)


def decode_manual_control(msg, time_us: int, our_sysid: int) -> ManualDecoded:
    """One MANUAL_CONTROL → normalised sticks stamped with the vehicle time of arrival ``time_us`` [µs].

    The source is the sender's (sysid, compid) from the MAVLink header. Buttons 0-15 come from ``buttons``, 16-31
    from the MAVLink 2 extension ``buttons2``.
    """
    if msg.target not in (0, our_sysid):
        return ManualDecoded(None, f"MANUAL_CONTROL: target {msg.target} is not this vehicle ({our_sysid})")
    notes: list[str] = []
    vals: dict[str, float] = {}
    for axis, lo, centre in (("x", -AXIS_MAX, 0), ("y", -AXIS_MAX, 0), ("z", 0, AXIS_MAX // 2), ("r", -AXIS_MAX, 0)):
        raw = int(getattr(msg, axis))
        if raw == INT16_MAX:
            notes.append(f"MANUAL_CONTROL: axis {axis} invalid (INT16_MAX): read as centred")
            raw = centre
        elif not lo <= raw <= AXIS_MAX:
            return ManualDecoded(None, f"MANUAL_CONTROL: axis {axis} outside {lo}..{AXIS_MAX}")
        vals[axis] = raw / AXIS_MAX
    buttons = (int(msg.buttons) & 0xFFFF) | ((int(getattr(msg, "buttons2", 0) or 0) & 0xFFFF) << 16)
    inp = ManualInput(time_us=time_us, pitch=vals["x"], roll=vals["y"], throttle=vals["z"], yaw=vals["r"],
                      buttons=buttons, source=(msg.get_srcSystem(), msg.get_srcComponent()))
    return ManualDecoded(inp, "", tuple(notes))


class ManualArbiter:
    """The current pilot among MANUAL_CONTROL senders (last sender wins; takeovers announced once)."""

    def __init__(self, fresh_s: float = FRESH_S) -> None:
        self._fresh_us = round(fresh_s * 1e6)
        self._latest: ManualInput | None = None
        self._seen_us: dict[tuple[int, int], int] = {}  # [µs] last arrival per source (fresh ones only kept)

    @property
    def source(self) -> tuple[int, int] | None:
        """(sysid, compid) of the current pilot (None before any input)."""
        return self._latest.source if self._latest is not None else None

    @property
    def latest(self) -> ManualInput | None:
        """The last accepted input, however old."""
        return self._latest

    def current(self, now_us: int) -> ManualInput | None:
        """The last input if it is fresh at vehicle time ``now_us`` [µs], else None (manual control lost)."""
        if self._latest is None or now_us - self._latest.time_us >= self._fresh_us:
            return None
        return self._latest

    def age_s(self, now_us: int) -> float | None:
        """[s] since the last input (None: never)."""
        return None if self._latest is None else (now_us - self._latest.time_us) * 1e-6

    def update(self, inp: ManualInput) -> tuple[Event, ...]:
        """Take one decoded input (it becomes the current one); the takeover event, if this is one."""
        prev, now = self._latest, inp.time_us
        events: tuple[Event, ...] = ()
        if prev is not None and inp.source != prev.source and now - prev.time_us < self._fresh_us:
            last_new = self._seen_us.get(inp.source)
            if last_new is None or now - last_new >= self._fresh_us:  # a new pilot, not two flapping senders
                events = (Event(now, int(Severity.NOTICE),
                                f"manual control taken over by sys {inp.source[0]} comp {inp.source[1]}"),)
        self._seen_us[inp.source] = now
        self._seen_us = {s: t for s, t in self._seen_us.items() if now - t < self._fresh_us}
        self._latest = inp
        return events


def _pwm_centred(v: float) -> int:
    return round(1500 + 500 * max(-1.0, min(1.0, v)))


def rc_frame_message(f: RcFrame, time_boot_ms: int) -> m.MAVLink_rc_channels_message:
    """RC_CHANNELS (65) of a receiver frame: its pulses [µs] (0, no pulse, and channels beyond chancount are
    UINT16_MAX), its chancount and rssi."""
    chans = [p if p else UINT16_MAX for p in f.channels_us[:18]] + [UINT16_MAX] * (18 - min(18, len(f.channels_us)))
    return m.MAVLink_rc_channels_message(time_boot_ms & 0xFFFFFFFF, len(f.channels_us), *chans, f.rssi & 0xFF)


def rc_channels(inp: ManualInput, time_boot_ms: int) -> m.MAVLink_rc_channels_message:
    """RC_CHANNELS (65) for telemetry: PWM [µs] 1000..2000 on channels 1-4 = roll, pitch, throttle, yaw (PX4's
    default RC_MAP_ROLL/PITCH/THROTTLE/YAW = 1/2/3/4, no reversal: + stick = higher PWM); chancount 4, the other
    channels UINT16_MAX (unused), rssi 255 (unknown)."""
    thr = round(1000 + 1000 * max(0.0, min(1.0, inp.throttle)))
    chans = [_pwm_centred(inp.roll), _pwm_centred(inp.pitch), thr, _pwm_centred(inp.yaw)] + [UINT16_MAX] * 14
    return m.MAVLink_rc_channels_message(time_boot_ms & 0xFFFFFFFF, 4, *chans, RSSI_UNKNOWN)
