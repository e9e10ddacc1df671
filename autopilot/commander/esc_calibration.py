"""ESC calibration as PX4 does it (MAV_CMD_PREFLIGHT_CALIBRATION param7 = 1; pure, vehicle time [µs]).

Props off, battery disconnected. The autopilot holds every motor output at its maximum and asks for the battery;
when the battery comes on, the ESCs power up seeing the maximum (they learn it), then the outputs go to the minimum
(they learn that), and the calibration is done. Messages are PX4's ``[cal]`` protocol:

* "[cal] calibration started: 2 esc", then "[cal] Connect battery now";
* "[cal] Battery connected", then "[cal] calibration done: esc";
* a battery already connected at the start: "[cal] calibration failed: Disconnect battery and try again";
* no battery within ``CONNECT_TIMEOUT_S``: "[cal] calibration failed: Timeout waiting for battery".
"""
from __future__ import annotations

from typing import Final

CONNECT_TIMEOUT_S: Final = 20.0  # [s] for the person to connect the battery
HIGH_S: Final = 3.0  # [s] at maximum once powered (the ESCs' "maximum learnt" beeps)
LOW_S: Final = 3.0  # [s] at minimum (the ESCs' "minimum learnt" beeps)


class EscCalibration:
    """``update`` once a cycle with whether a battery is connected: the messages to say; ``output`` the motor
    fraction to command (1 maximum, 0 minimum); ``finished`` once done or failed."""

    def __init__(self, now_us: int, battery_connected: bool) -> None:
        self.started_us = now_us
        self.finished = False
        self.ok = False
        self._connected_us: int | None = None
        self.messages = ["[cal] calibration started: 2 esc"]
        if battery_connected:
            self._fail("Disconnect battery and try again")
        else:
            self.messages.append("[cal] Connect battery now")

    def _fail(self, why: str) -> None:
        self.messages.append(f"[cal] calibration failed: {why}")
        self.finished = True

    def update(self, now_us: int, battery_connected: bool) -> list[str]:
        if not self.finished:
            if self._connected_us is None:
                if battery_connected:
                    self._connected_us = now_us
                    self.messages.append("[cal] Battery connected")
                elif now_us - self.started_us > CONNECT_TIMEOUT_S * 1e6:
                    self._fail("Timeout waiting for battery")
            elif now_us - self._connected_us >= (HIGH_S + LOW_S) * 1e6:
                self.finished = self.ok = True
                self.messages.append("[cal] calibration done: esc")
        out, self.messages = self.messages, []
        return out

    def output(self, now_us: int) -> float:
        """The motor fraction now: the maximum until HIGH_S after the battery came on, then the minimum."""
        if self.finished:
            return 0.0
        if self._connected_us is None or now_us - self._connected_us < HIGH_S * 1e6:
            return 1.0
        return 0.0
