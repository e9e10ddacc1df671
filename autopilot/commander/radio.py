"""The RC receiver's channels → sticks and switches, as PX4's rc_update and commander read them (pure: no I/O, no
clock; times are vehicle time [µs]). docs/radio.md describes the whole path.

Calibration (PX4's ``RCx_MIN/TRIM/MAX/REV/DZ``): a pulse [µs] is clamped to [MIN, MAX], then scaled on each side of
TRIM separately (outside the dead zone DZ) to [−1, 1], and negated when REV < 0. The sticks are the channels
``RC_MAP_ROLL/PITCH/YAW/THROTTLE`` name (0: unassigned, PX4's default: QGroundControl's radio setup writes them);
the throttle is scaled over its channel's whole MIN..MAX to [0, 1], whatever its TRIM (QGroundControl sets a
throttle's TRIM to MIN, newer PX4 re-centres it; both read the same here).

Switches: a two-position switch is ON when ``0.5 v + 0.5`` exceeds its threshold (``RC_KILLSWITCH_TH``,
``RC_ARMSWITCH_TH``; a negative threshold inverts the switch: ON below |threshold|). The flight-mode channel
``RC_MAP_FLTMODE`` selects one of six slots (COM_FLTMODE1..6) with PX4's slot formula. A switch change counts only
when two consecutive frames agree (PX4's protection from bad RC data).

Signal: a frame with fewer than 4 channels, or with the throttle channel beyond ``RC_FAILS_THR`` (a receiver whose
failsafe drives the throttle out of its calibrated range), is a lost signal; so is silence for COM_RC_LOSS_T, which
the vehicle judges from the last good frame's time.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Final, Mapping, NamedTuple

from autopilot.core.params import INT32, ParamDef
from autopilot.core.topics import ManualInput, Mode

MAX_CHANNELS: Final = 18  # PX4's RC_MAX_CHAN_COUNT
PWM_MIN_US: Final = 800  # PX4's RC_PWM_MIN_US / RC_PWM_MAX_US: the calibration values are clamped to this range
PWM_MAX_US: Final = 2200
MODE_SLOTS: Final = 6
RC_SOURCE: Final = (0, 0)  # ManualInput.source of the RC receiver (MAVLink senders carry their (sysid, compid))

# COM_FLTMODEn values (PX4's commander mode numbers) → this vehicle's modes; -1 unassigned. A multicopter flies
# PX4's Manual (0) as Stabilized (its attitude is always stabilised).
FLTMODE_VALUES: Final = {0: Mode.STABILIZED, 1: Mode.ALTCTL, 2: Mode.POSCTL, 3: Mode.MISSION, 4: Mode.HOLD,
                         5: Mode.RTL, 7: Mode.OFFBOARD, 8: Mode.STABILIZED, 10: Mode.TAKEOFF, 11: Mode.LAND,
                         12: Mode.FOLLOW}
FLTMODE_NOT_BUILT: Final = {6: "Acro"}

STICKS: Final = ("RC_MAP_ROLL", "RC_MAP_PITCH", "RC_MAP_YAW", "RC_MAP_THROTTLE")
SWITCHES: Final = ("RC_MAP_KILL_SW", "RC_MAP_ARM_SW", "RC_MAP_FLTMODE")


def _channel_params() -> list[ParamDef]:
    out = []
    for n in range(1, MAX_CHANNELS + 1):
        out += [ParamDef(f"RC{n}_MIN", 1000, PWM_MIN_US, PWM_MAX_US, "us", f"RC channel {n} minimum pulse"),
                ParamDef(f"RC{n}_TRIM", 1500, PWM_MIN_US, PWM_MAX_US, "us", f"RC channel {n} centre (trim) pulse"),
                ParamDef(f"RC{n}_MAX", 2000, PWM_MIN_US, PWM_MAX_US, "us", f"RC channel {n} maximum pulse"),
                ParamDef(f"RC{n}_REV", 1.0, -1.0, 1.0, "", f"RC channel {n} reversed: -1 reverses, 1 normal"),
                ParamDef(f"RC{n}_DZ", 10.0, 0.0, 100.0, "us", f"RC channel {n} dead zone around the trim")]
    return out


def _map(name: str, what: str) -> ParamDef:
    return ParamDef(name, 0, 0, MAX_CHANNELS, "", f"{what} channel (1-18; 0 unassigned)", INT32)


PARAMS: Final = [
    ParamDef("COM_RC_IN_MODE", 3, 0, 8, "", "Manual control source: 0 RC only, 1 MAVLink only, 2 RC or MAVLink "
             "with fallback, 3 RC or MAVLink keep first, 4 none, 5/7 RC priority, 6/8 MAVLink priority", INT32),
    _map("RC_MAP_ROLL", "Roll stick"), _map("RC_MAP_PITCH", "Pitch stick"), _map("RC_MAP_YAW", "Yaw stick"),
    _map("RC_MAP_THROTTLE", "Throttle stick"), _map("RC_MAP_FLTMODE", "Flight-mode (6 slots)"),
    _map("RC_MAP_KILL_SW", "Kill switch"), _map("RC_MAP_ARM_SW", "Arm switch"),
    _map("RC_MAP_FAILSAFE", "Receiver failsafe (RC_FAILS_THR) check (0: the throttle)"),
    ParamDef("RC_KILLSWITCH_TH", 0.75, -1.0, 1.0, "", "Kill switch ON above this share of the channel's range "
             "(negative: ON below its magnitude)"),
    ParamDef("RC_ARMSWITCH_TH", 0.75, -1.0, 1.0, "", "Arm switch ON above this share of the channel's range "
             "(negative: ON below its magnitude)"),
    ParamDef("RC_FAILS_THR", 0, 0, PWM_MAX_US, "us", "Receiver failsafe: a pulse beyond this on the failsafe channel, "
             "outside its MIN..MAX, means the signal is lost (0: off)", INT32),
    ParamDef("RC_CHAN_CNT", 0, 0, MAX_CHANNELS, "", "Channels seen at RC calibration (written by the ground station; "
             "0: not calibrated)", INT32),
    ParamDef("COM_ARM_SWISBTN", 0, 0, 1, "", "Arm switch is a momentary button: 0 a switch (ON arms, OFF "
             "disarms), 1 a button (press toggles)", INT32),
    ParamDef("COM_KILL_DISARM", 5.0, 0.0, 30.0, "s", "Disarm after the kill switch has been engaged this long"),
    *[ParamDef(f"COM_FLTMODE{k}", -1, -1, 12, "", f"Flight mode of slot {k} (PX4's numbers: 0 Manual, 1 Altitude, "
               "2 Position, 3 Mission, 4 Hold, 5 Return, 7 Offboard, 8 Stabilized, 10 Takeoff, 11 Land, 12 Follow; -1 none)",
               INT32) for k in range(1, MODE_SLOTS + 1)],
    *_channel_params(),
]


class RcFrame(NamedTuple):
    """One frame from the receiver (RC_CHANNELS from the simulator's radio, or the board's SBUS/PPM driver)."""

    time_us: int  # [µs] vehicle time of arrival
    channels_us: tuple[int, ...]  # pulse widths [µs] of the channels the receiver delivers (0: no pulse)
    rssi: int  # 0..254, 255 unknown (RC_CHANNELS' convention)


class Switches(NamedTuple):
    """The switch positions (None: not mapped or the channel missing)."""

    kill: bool | None
    arm: bool | None
    mode_slot: int | None  # 1..6


NO_SWITCHES: Final = Switches(None, None, None)


def calibrated(pulse_us: int, lo: float, trim: float, hi: float, rev: float, dz: float) -> float:
    """One pulse [µs] → [−1, 1] by PX4's two-sided scaling around the trim (rc_update's calibratedChannelValue)."""
    v = min(max(float(pulse_us), lo), hi)
    out = 0.0
    if v > trim + dz:
        out = (v - trim - dz) / (hi - trim - dz)
    elif v < trim - dz:
        out = (v - trim + dz) / (trim - lo - dz)
    return -out if rev < 0.0 else out


def mode_slot(value: float) -> int:
    """A calibrated flight-mode channel [−1, 1] → slot 1..6 (PX4's formula: ±0.05 margins, half a slot offset)."""
    n = MODE_SLOTS
    half = 1.0 / n
    lo, hi = -1.05, 1.05
    slot = int((((value - lo) * n) + half) / (hi - lo) + half) + 1
    return min(max(slot, 1), n)


def switch_on(value: float, threshold: float) -> bool:
    """A two-position switch: ON when 0.5 v + 0.5 is above the threshold (below |threshold| when negative)."""
    scaled = 0.5 * value + 0.5
    return scaled < -threshold if threshold < 0.0 else scaled > threshold


class RadioMapper:
    """Frames → calibrated sticks (a ManualInput from RC_SOURCE) and debounced switches."""

    def __init__(self) -> None:
        self._p: dict[str, float] = {}
        self._cal: list[tuple[float, float, float, float, float]] = []  # per channel: MIN, TRIM, MAX, REV, DZ
        self._prev: Switches = NO_SWITCHES
        self.switches: Switches = NO_SWITCHES  # the debounced positions
        self.last: RcFrame | None = None  # the last frame, good or not (telemetry)
        self.last_good_us: int | None = None  # [µs] arrival of the last frame with a signal

    def configure(self, values: Mapping[str, float]) -> None:
        self._p = {k: float(v) for k, v in values.items() if k.startswith(("RC", "COM_FLTMODE"))}
        self._cal = [tuple(self._p[f"RC{n}_{x}"] for x in ("MIN", "TRIM", "MAX", "REV", "DZ"))  # type: ignore[misc]
                     for n in range(1, MAX_CHANNELS + 1)]

    def _value(self, frame: RcFrame, channel: int) -> float | None:
        """The calibrated value of a 1-based channel (None: unassigned, or the receiver does not send it)."""
        if channel <= 0 or channel > len(frame.channels_us) or frame.channels_us[channel - 1] == 0:
            return None
        lo, trim, hi, rev, dz = self._cal[channel - 1]
        return calibrated(frame.channels_us[channel - 1], lo, trim, hi, rev, dz)

    def signal_ok(self, frame: RcFrame) -> bool:
        """At least four channels and no receiver failsafe (RC_FAILS_THR on the failsafe or throttle channel)."""
        if len(frame.channels_us) < 4:
            return False
        thr = self._p["RC_FAILS_THR"]
        ch = int(self._p["RC_MAP_FAILSAFE"]) or int(self._p["RC_MAP_THROTTLE"])
        if thr > 0 and 0 < ch <= len(frame.channels_us):
            pulse = frame.channels_us[ch - 1]
            if (thr < self._p[f"RC{ch}_MIN"] and pulse < thr) or (thr > self._p[f"RC{ch}_MAX"] and pulse > thr):
                return False
        return True

    def sticks_mapped(self) -> bool:
        return all(int(self._p[name]) > 0 for name in STICKS)

    def update(self, frame: RcFrame) -> ManualInput | None:
        """Take one frame: the sticks (None when the signal is lost or the sticks are not mapped); the switches are
        updated (two equal frames in a row change them)."""
        self.last = frame
        if not self.signal_ok(frame):
            return None
        self.last_good_us = frame.time_us
        p = self._p
        fm = self._value(frame, int(p["RC_MAP_FLTMODE"]))
        kill = self._value(frame, int(p["RC_MAP_KILL_SW"]))
        arm = self._value(frame, int(p["RC_MAP_ARM_SW"]))
        now = Switches(None if kill is None else switch_on(kill, p["RC_KILLSWITCH_TH"]),
                       None if arm is None else switch_on(arm, p["RC_ARMSWITCH_TH"]),
                       None if fm is None else mode_slot(fm))
        if now == self._prev:
            self.switches = now
        self._prev = now
        if not self.sticks_mapped():
            return None
        vals = [self._value(frame, int(p[name])) for name in STICKS]
        if any(v is None for v in vals):
            return None
        roll, pitch, yaw = (float(v) for v in vals[:3])  # type: ignore[arg-type]
        return ManualInput(frame.time_us, pitch, roll, self._throttle(frame), yaw, 0, RC_SOURCE)

    def _throttle(self, frame: RcFrame) -> float:
        n = int(self._p["RC_MAP_THROTTLE"])
        lo, _, hi, rev, _ = self._cal[n - 1]
        x = (min(max(float(frame.channels_us[n - 1]), lo), hi) - lo) / (hi - lo)
        return 1.0 - x if rev < 0.0 else x

    def missing(self) -> list[str]:
        """Mapped functions whose channel the receiver does not send (pre-arm failures, with the last frame)."""
        f = self.last
        if f is None:
            return []
        n = len(f.channels_us)
        return [f"{name} channel {int(self._p[name])} missing (the receiver sends {n})"
                for name in STICKS + SWITCHES if int(self._p[name]) > n]


def check_params(values: Mapping[str, float]) -> None:
    """Cross-parameter rules of the radio, refused at PARAM_SET (ValueError with the reason)."""
    for n in range(1, MAX_CHANNELS + 1):
        lo, trim, hi = values[f"RC{n}_MIN"], values[f"RC{n}_TRIM"], values[f"RC{n}_MAX"]
        if not lo < hi:
            raise ValueError(f"RC{n}_MIN {lo:g} us must be below RC{n}_MAX {hi:g} us")
        if not lo <= trim <= hi:
            raise ValueError(f"RC{n}_TRIM {trim:g} us must lie within RC{n}_MIN..RC{n}_MAX ({lo:g}..{hi:g} us)")
        if values[f"RC{n}_DZ"] >= (hi - lo) / 2:
            raise ValueError(f"RC{n}_DZ {values[f'RC{n}_DZ']:g} us is half the channel's range or more")
        if values[f"RC{n}_REV"] not in (-1.0, 1.0):
            raise ValueError(f"RC{n}_REV must be -1 (reversed) or 1 (normal)")
    count = int(values["RC_CHAN_CNT"])
    used: dict[int, str] = {}
    for name in STICKS + SWITCHES:
        ch = int(values[name])
        if ch == 0:
            continue
        if count > 0 and ch > count:
            raise ValueError(f"{name} {ch}: the radio was calibrated with {count} channels (RC_CHAN_CNT)")
        if ch in used:
            raise ValueError(f"{name} and {used[ch]} are both on channel {ch}: one function per channel (a kill "
                             "switch on the throttle would stop the motors with the stick)")
        used[ch] = name
    for k in range(1, MODE_SLOTS + 1):
        v = int(values[f"COM_FLTMODE{k}"])
        if v in FLTMODE_NOT_BUILT:
            raise ValueError(f"COM_FLTMODE{k} {v} ({FLTMODE_NOT_BUILT[v]}) is not a mode of this vehicle")
        if v != -1 and v not in FLTMODE_VALUES:
            raise ValueError(f"COM_FLTMODE{k} {v} is not a PX4 mode number this vehicle flies")


class ManualSelector:
    """Which manual-control source flies (COM_RC_IN_MODE, PX4's ManualControlSelector): ``offer`` says whether an
    input from "rc" or "mavlink" becomes the current one. A source is valid while its last input is younger than
    the loss time. With one MAVLink instance, modes 7 and 8 are modes 5 and 6."""

    def __init__(self) -> None:
        self.mode = 3
        self.timeout_us = 500_000
        self.current: str | None = None
        self._first: str | None = None
        self._last_us: dict[str, int] = {}

    def _valid(self, kind: str | None, now_us: int) -> bool:
        t = self._last_us.get(kind or "")
        return t is not None and now_us - t < self.timeout_us

    def offer(self, kind: str, now_us: int) -> bool:
        m = self.mode
        allowed = {0: ("rc",), 1: ("mavlink",), 4: ()}.get(m, ("rc", "mavlink"))
        if kind not in allowed:
            return False
        cur_valid = self.current is not None and self.current != kind and self._valid(self.current, now_us)
        self._last_us[kind] = now_us
        if m == 3:
            if self._first is None:
                self._first = kind
            ok = kind == self._first
        elif m in (5, 6, 7, 8):
            prio = "rc" if m in (5, 7) else "mavlink"
            ok = kind == prio or not cur_valid
        else:
            ok = not cur_valid
        if ok:
            self.current = kind
        return ok


class SwitchAction(NamedTuple):
    """What a switch change asks of the commander: "kill", "unkill", "arm", "disarm", "toggle_arm" or "mode"."""

    kind: str
    mode: Mode | None = None
    slot: int = 0


class SwitchLogic:
    """Debounced switch positions → actions on their edges (PX4's commander): the kill switch engages and releases
    the lockdown; the arm switch arms on OFF → ON and disarms on ON → OFF (a button, COM_ARM_SWISBTN 1, toggles on
    a press); a position it starts in is no edge. A new flight-mode slot asks for its COM_FLTMODEn mode (the first
    slot seen too, as PX4)."""

    def __init__(self) -> None:
        self.killed = False  # the lockdown in force (kept through a signal loss until the switch says OFF)
        self._arm: bool | None = None
        self._slot: int | None = None

    def update(self, sw: Switches, values: Mapping[str, float]) -> list[SwitchAction]:
        out: list[SwitchAction] = []
        if sw.kill is True and not self.killed:
            self.killed = True
            out.append(SwitchAction("kill"))
        elif sw.kill is False and self.killed:
            self.killed = False
            out.append(SwitchAction("unkill"))
        if sw.arm is not None:
            if self._arm is False and sw.arm:
                out.append(SwitchAction("toggle_arm" if int(values["COM_ARM_SWISBTN"]) else "arm"))
            elif self._arm is True and not sw.arm and not int(values["COM_ARM_SWISBTN"]):
                out.append(SwitchAction("disarm"))
            self._arm = sw.arm
        if sw.mode_slot is not None and sw.mode_slot != self._slot:
            self._slot = sw.mode_slot
            mode = FLTMODE_VALUES.get(int(values[f"COM_FLTMODE{sw.mode_slot}"]))
            if mode is not None:
                out.append(SwitchAction("mode", mode, sw.mode_slot))
        return out
