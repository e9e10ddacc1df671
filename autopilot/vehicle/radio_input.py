"""The vehicle's radio: receiver frames → the sticks (through the manual-source selection), the switch actions, the
kill switch's lockdown and its auto-disarm, RC calibration, and the radio's pre-arm failures (pure; vehicle time
[µs]). The mapping itself is commander/radio.py; docs/radio.md tells the whole path."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Mapping

from autopilot.commander.radio import (RC_SOURCE, STICKS, ManualSelector, RadioMapper, RcFrame, SwitchAction,
                                       SwitchLogic)
from autopilot.core.topics import ManualInput


class RadioInput:
    def __init__(self) -> None:
        self.mapper = RadioMapper()
        self.switches = SwitchLogic()
        self.selector = ManualSelector()
        self.calibrating = False  # RC calibration (PREFLIGHT_CALIBRATION param4 = 1) in progress
        self._killed_since_us: int | None = None
        self._values: Mapping[str, float] = {}

    def configure(self, values: Mapping[str, float]) -> None:
        self._values = values
        self.mapper.configure(values)
        self.selector.mode = int(values["COM_RC_IN_MODE"])
        self.selector.timeout_us = round(values["COM_RC_LOSS_T"] * 1e6)

    @property
    def killed(self) -> bool:
        """The kill switch is engaged: every output at its disarmed value (PX4's manual lockdown)."""
        return self.switches.killed

    @property
    def last(self) -> RcFrame | None:
        return self.mapper.last

    def select(self, inp: ManualInput) -> bool:
        """Whether these sticks (RC or a MAVLink sender) are the ones that fly (COM_RC_IN_MODE)."""
        return self.selector.offer("rc" if inp.source == RC_SOURCE else "mavlink", inp.time_us)

    def frame(self, f: RcFrame) -> tuple[ManualInput | None, list[SwitchAction]]:
        """One receiver frame: the sticks it carries (None: no signal, unmapped, or RC calibration running) and the
        switch actions. While the radio is calibrated every stick and switch is moved on purpose, so only the kill
        switch acts."""
        inp = self.mapper.update(f)
        acts = self.switches.update(self.mapper.switches, self._values) if self.mapper.last_good_us == f.time_us \
            else []
        if self.calibrating:
            return None, [a for a in acts if a.kind in ("kill", "unkill")]
        return inp, acts

    def kill_disarm_due(self, now_us: int, armed: bool) -> bool:
        """True once the kill switch has been engaged for COM_KILL_DISARM while armed (then disarm)."""
        if not (self.killed and armed):
            self._killed_since_us = None
            return False
        if self._killed_since_us is None:
            self._killed_since_us = now_us
        return now_us - self._killed_since_us >= self._values["COM_KILL_DISARM"] * 1e6

    def prearm_failures(self) -> list[str]:
        out = []
        if self.killed:
            out.append("kill switch engaged")
        if self.calibrating:
            out.append("RC calibration in progress")
        mode = int(self._values["COM_RC_IN_MODE"])
        uses_rc = mode not in (1, 4)
        if uses_rc:
            out += ["RC: " + m for m in self.mapper.missing()]
            if self.mapper.last is not None and not self.mapper.sticks_mapped():
                out.append("RC: sticks not mapped (" + ", ".join(n for n in STICKS if not int(self._values[n])) +
                           " 0): calibrate the radio")
        if mode == 0 and self.mapper.last_good_us is None:
            out.append("RC: no signal (COM_RC_IN_MODE 0, RC only)")
        return out
