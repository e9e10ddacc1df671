"""The commander (pure): arming, the flight mode (PX4's nav state), failsafe actions and flight termination,
auto-disarm. It reads no clock; it is stepped once per control cycle.

The mode is what the pilot or a ground station asked for (PX4's user intention), changed by requests
(``request_mode``), by the failsafe monitor's decisions and by the flight tasks (a takeoff that is complete asks
for HOLD, a mission's return item for RTL); every change goes through the mode requirements
(``commander/modes.py``). The setpoints of each mode are the navigator's (``autopilot/navigation``); whether the
vehicle is on the ground is the land detector's. What it has to tell people goes to the vehicle's event queue
(``core/events.py``), in order with everything else the vehicle says. Nothing outside assigns its fields: the
vehicle changes it only through the named calls below.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from dataclasses import dataclass

from mypy_extensions import mypyc_attr

from autopilot.commander.modes import ModeInputs, cannot_run, refusal
from autopilot.core.events import EventQueue
from autopilot.core.cycle import FailsafeDecision
from autopilot.core.topics import Mode
from autopilot.core.types import FailsafeAction, Severity

FAILSAFE_MODES = {FailsafeAction.HOLD: Mode.HOLD, FailsafeAction.RTL: Mode.RTL, FailsafeAction.LAND: Mode.LAND}


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class CommanderParams:
    disarm_after_land_s: float = 2.0  # [s] COM_DISARM_LAND: auto-disarm this long after touchdown
    disarm_no_takeoff_s: float = 10.0  # [s] COM_DISARM_PRFLT: auto-disarm if armed and no takeoff within this
    idle_fraction: float = 0.15  # rotor idle speed when armed on the ground, fraction of ω_max


class Commander:
    def __init__(self, params: CommanderParams = CommanderParams(), events: EventQueue | None = None) -> None:
        """events: the vehicle's queue of texts for people (a queue of its own if none is given)."""
        self.p = params
        self.armed = False
        self.mode = Mode.HOLD  # PX4 starts in Hold when no RC selects a mode
        self.terminated = False  # flight termination happened: final until a reboot
        self.events = events if events is not None else EventQueue()
        self._failsafe = FailsafeAction.NONE  # the action applied for the current failsafe condition
        self._armed_at_us = 0
        self._flew = False  # airborne since arming

    @property
    def failsafe(self) -> FailsafeAction:
        return self._failsafe

    def _event(self, text: str, severity: int = Severity.INFO) -> None:
        self.events.say(text, severity)

    def configure(self, params: CommanderParams) -> None:
        """New parameter values (COM_DISARM_*, COM_IDLE_FRAC), in force from the next cycle."""
        self.p = params

    def reset(self) -> None:
        """The world was reset under the vehicle (the simulator's reset): disarmed, in HOLD, without a word (the
        vehicle says what happened)."""
        self.armed = False
        self.mode = Mode.HOLD

    def cut_motors(self) -> None:
        """Disarm at once, whatever the state (the sensor stream that clocks the loop is lost; the vehicle says
        so)."""
        self.armed = False

    # --------------------------------------------------------------- requests (return "" or a refusal reason)
    def arm(self, now_us: int, checks_failed: list[str], force: bool = False) -> str:
        if self.armed:
            return ""
        if self.terminated:
            return "Arming denied: flight terminated (reboot required)"
        if checks_failed and not force:
            return "Arming denied: " + "; ".join(checks_failed)
        self.armed, self._armed_at_us, self._flew = True, now_us, False
        self._event(f"armed in {self.mode.value}")
        return ""

    def disarm(self, landed: bool, force: bool = False) -> str:
        if not self.armed:
            return ""
        if not landed and not force:
            return "disarm refused: vehicle is in the air (use force to kill the motors)"
        self.armed = False
        self._event("disarmed")
        return ""

    def request_mode(self, mode: Mode, inputs: ModeInputs, why: str = "") -> str:
        """Enter ``mode`` if its requirements are met; ``why`` is said in the event ("" for a person's request)."""
        if mode is self.mode:
            return ""
        refused = refusal(self.mode, mode, inputs)
        if refused:
            return refused
        lacking = [] if self.armed else cannot_run(mode, inputs)
        note = f" (not ready to arm: {', '.join(lacking)})" if lacking else ""
        self._event(f"mode {self.mode.value} -> {mode.value}" + (f" ({why})" if why else "") + note)
        self.mode = mode
        return ""

    def terminate(self, why: str) -> None:
        """Flight termination (MAV_CMD_DO_FLIGHTTERMINATION or a failsafe): motors off, final."""
        self.terminated = True
        self.mode = Mode.TERMINATION
        if self.armed:
            self.armed = False
            self._event(f"flight terminated ({why}): motors cut", Severity.CRITICAL)

    # --------------------------------------------------------------- the cycle
    def update(self, now_us: int, inputs: ModeInputs, failsafe: FailsafeDecision | None = None,
               task_request: tuple[Mode, str] | None = None, touchdown_us: int | None = None) -> None:
        """One cycle: a failsafe decision (when the monitor ran), a mode a flight task asked for, auto-disarm."""
        if failsafe is not None:
            self._apply_failsafe(failsafe, inputs)
        if task_request is not None and self._failsafe < FailsafeAction.HOLD:
            mode, why = task_request
            r = self.request_mode(mode, inputs, why)
            if r and mode is not Mode.HOLD:  # e.g. RTL without a home: hold instead, and say why
                self._event(r, Severity.WARNING)
                self.request_mode(Mode.HOLD, inputs, "fallback")
        if not inputs.landed:
            self._flew = True
        if self.armed and inputs.landed:
            if touchdown_us is not None and self._flew and now_us - touchdown_us >= self.p.disarm_after_land_s * 1e6:
                self.armed = False
                self._event("auto-disarmed after landing")
            elif not self._flew and now_us - self._armed_at_us >= self.p.disarm_no_takeoff_s * 1e6:
                self.armed = False
                self._event("auto-disarmed: no takeoff")

    def _apply_failsafe(self, d: FailsafeDecision, inputs: ModeInputs) -> None:
        """Announce the monitor's events and apply a new, more severe action once (termination is final). The
        condition that ranks first applies its action again when it has just begun at the severity already in
        force (as PX4, where each breach acts as it begins): a pilot who took over from a contingency geofence
        Hold is held again at the geofence itself, while a lasting condition never takes the vehicle back."""
        for ev in d.events:
            self._event(ev, Severity.NOTICE if "cleared" in ev else Severity.CRITICAL)
        began = bool(d.reasons) and f"failsafe: {d.reasons[0]}" in d.events
        again = d.action == self._failsafe and began
        if d.action is FailsafeAction.NONE or (d.action <= self._failsafe and not again):
            if d.action is FailsafeAction.NONE:
                self._failsafe = FailsafeAction.NONE
            return
        self._failsafe = d.action
        why = d.reasons[0] if d.reasons else ""
        if d.action is FailsafeAction.TERMINATE:
            self.terminate(why)
        elif d.action in FAILSAFE_MODES and self.armed and not inputs.landed:
            mode = FAILSAFE_MODES[d.action]
            if self.request_mode(mode, inputs, f"failsafe: {why}") and mode is not Mode.LAND:
                mode = Mode.LAND
                self.request_mode(mode, inputs, f"failsafe: {why}")
            self._event(f"failsafe action: {mode.value} ({why})", Severity.CRITICAL)
