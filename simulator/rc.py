"""The simulated radio: a transmitter's sticks and switches, a receiver that sends its channels to the autopilot as
RC_CHANNELS (PX4's simulator_mavlink reads them as the receiver's input), and the link between them, which can be
lost (pure: simulated time [µs], no I/O).

The transmitter has 16 channels of pulse widths [µs], 1000..2000. Its sticks are on channels 1-4 (roll, pitch,
throttle, yaw: the common "AETR" order): roll, pitch and yaw centred at 1500 ± 500 per unit of deflection, the
throttle 1000 + 1000 × [0, 1]. Everything else starts at 1000 (switches off).

Driven either by a script (``RcScript``: a timeline in simulated seconds, reproducible in lockstep at any speed)
or live, frame by frame, by a transmitter outside the simulator (``set_channels``, e.g. the UDP transmitter port of
simulator/app/simulation.py, ArduPilot SITL's 8 or 16 × uint16 format).

Signal loss: with the link lost the receiver sends nothing (as a PPM or SBUS receiver configured for "no pulses"
does), so the autopilot sees silence. A live transmitter that stops sending for ``TX_TIMEOUT_S`` of wall time (a
person's radio: wall-clock, whatever the speed factor) loses the link too; the shell judges that and says so to
``frame``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NamedTuple

CHANNELS = 16
STICK_CHANNEL = {"roll": 1, "pitch": 2, "throttle": 3, "yaw": 4}
PULSE_MIN_US = 800
PULSE_MAX_US = 2200
TX_TIMEOUT_S = 0.2  # [s, wall] a live transmitter silent this long has lost its link


def stick_pulse(name: str, value: float) -> int:
    """A stick deflection → its channel's pulse [µs]: roll/pitch/yaw in [−1, 1], throttle in [0, 1]."""
    if name == "throttle":
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"throttle {value:g} must be in [0, 1]")
        return round(1000 + 1000 * value)
    if not -1.0 <= value <= 1.0:
        raise ValueError(f"{name} {value:g} must be in [-1, 1]")
    return round(1500 + 500 * value)


class RcEvent(NamedTuple):
    t_us: int  # [µs] simulated time it takes effect
    channels: dict[int, int]  # 1-based channel → pulse [µs]
    link: bool | None  # True restores, False loses the link, None leaves it


def parse_event(item: Any) -> RcEvent:
    """One script entry: ``{"t": s, "sticks": {"throttle": 0.5, ...}, "ch": {"5": 2000}, "link": false}``."""
    if not isinstance(item, dict) or "t" not in item:
        raise ValueError(f"RC script entry {item!r}: an object with a time \"t\" [s]")
    unknown = set(item) - {"t", "sticks", "ch", "link"}
    if unknown:
        raise ValueError(f"RC script entry {item!r}: unknown keys {sorted(unknown)} (t, sticks, ch, link)")
    t = float(item["t"])
    if not t >= 0.0:
        raise ValueError(f"RC script entry {item!r}: t must be >= 0 s")
    chans: dict[int, int] = {}
    for name, value in dict(item.get("sticks", {})).items():
        if name not in STICK_CHANNEL:
            raise ValueError(f"RC script: stick {name!r} is not one of {sorted(STICK_CHANNEL)}")
        chans[STICK_CHANNEL[name]] = stick_pulse(name, float(value))
    for key, value in dict(item.get("ch", {})).items():
        n, pulse = int(key), int(value)
        if not 1 <= n <= CHANNELS:
            raise ValueError(f"RC script: channel {n} must be 1..{CHANNELS}")
        if not PULSE_MIN_US <= pulse <= PULSE_MAX_US:
            raise ValueError(f"RC script: channel {n} pulse {pulse} us must be {PULSE_MIN_US}..{PULSE_MAX_US}")
        chans[n] = pulse
    link = item.get("link")
    if link is not None and not isinstance(link, bool):
        raise ValueError(f"RC script entry {item!r}: link must be true or false")
    return RcEvent(round(t * 1e6), chans, link)


def load_script(path: Path) -> list[RcEvent]:
    """A JSON list of entries (``parse_event``), in time order after loading."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"RC script {path}: {e}") from None
    if not isinstance(data, list):
        raise ValueError(f"RC script {path}: a JSON list of entries")
    return sorted((parse_event(x) for x in data), key=lambda e: e.t_us)


class RcRadio:
    """Transmitter, link and receiver. ``frame(t_us)`` is what the receiver outputs now (None: nothing)."""

    def __init__(self, script: list[RcEvent] | None = None) -> None:
        self.pulses_us = [1000] * CHANNELS
        for name in ("roll", "pitch", "yaw"):
            self.pulses_us[STICK_CHANNEL[name] - 1] = 1500
        self.link = True
        self._script = list(script or [])
        self.frames_sent = 0

    def set_channels(self, pulses_us: list[int]) -> None:
        """A live transmitter frame (8 or 16 pulses [µs]; 0 leaves a channel as it is)."""
        if len(pulses_us) not in (8, CHANNELS):
            raise ValueError(f"a transmitter frame has 8 or 16 channels, not {len(pulses_us)}")
        for i, p in enumerate(pulses_us):
            if p and not PULSE_MIN_US <= p <= PULSE_MAX_US:
                raise ValueError(f"channel {i + 1} pulse {p} us outside {PULSE_MIN_US}..{PULSE_MAX_US}")
        for i, p in enumerate(pulses_us):
            if p:
                self.pulses_us[i] = int(p)

    def set_stick(self, name: str, value: float) -> None:
        """A person (or a test) moves a stick: roll, pitch, yaw in [−1, 1], throttle in [0, 1]."""
        if name not in STICK_CHANNEL:
            raise ValueError(f"stick {name!r} is not one of {sorted(STICK_CHANNEL)}")
        self.pulses_us[STICK_CHANNEL[name] - 1] = stick_pulse(name, value)

    def set_pulse(self, channel: int, pulse_us: int) -> None:
        """A person (or a test) flips a switch: channel 1..16 to a pulse [µs]."""
        if not 1 <= channel <= CHANNELS or not PULSE_MIN_US <= pulse_us <= PULSE_MAX_US:
            raise ValueError(f"channel {channel} pulse {pulse_us} us: channel 1..{CHANNELS}, pulse "
                             f"{PULSE_MIN_US}..{PULSE_MAX_US} us")
        self.pulses_us[channel - 1] = int(pulse_us)

    def frame(self, t_us: int, tx_alive: bool = True) -> tuple[int, ...] | None:
        """The receiver's output at t_us [µs] (script entries due are applied first); ``tx_alive``: a live
        transmitter is still sending (the shell's wall-clock judgement)."""
        while self._script and self._script[0].t_us <= t_us:
            e = self._script.pop(0)
            for n, p in e.channels.items():
                self.pulses_us[n - 1] = p
            if e.link is not None:
                self.link = e.link
        if not (self.link and tx_alive):
            return None
        self.frames_sent += 1
        return tuple(self.pulses_us)
