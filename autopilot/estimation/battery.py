"""Onboard battery state estimate from the power monitor's voltage and current (after PX4 src/lib/battery).

Per sample: the pack voltage and current are low-passed alike (τ = 1 s, so that the load compensation below has
no transient after a current step); the per-cell voltage is corrected for the load sag,
``v_cell = V/n + R_cell·I`` (``R_cell`` = BAT1_R_INTERNAL, per cell as in PX4; the pack resistance is n·R_cell);
the voltage-based state of charge is the linear map of ``v_cell`` from BAT1_V_EMPTY (0) to BAT1_V_CHARGED (1),
clipped; the discharged charge is counted, ``discharged_mah += I·dt/3.6`` (trapezoidal, raw current).

With a capacity (BAT1_CAPACITY > 0) the reported state of charge starts at the voltage-based value, then falls by
each interval's discharged charge over the capacity and is pulled towards the voltage-based value at a rate
``K_VOLT·(1 − soc_v)`` [1/s] (the emptier the pack looks, the more the voltage is trusted: it guards against a
wrong or aged capacity); it never exceeds ``1 − discharged/capacity``. That is PX4's fusion, with PX4's fixed
per-sample weight turned into a rate so that it does not depend on the sample rate, and two additions: while
disarmed the estimate is the voltage-based value (at rest the voltage is the best measure, and a pack swapped or
reported late at start-up is read at once), and it never exceeds the voltage-based value by more than
VOLT_CEILING: a pack whose load-compensated voltage collapses (a damaged cell, a wrong capacity) is reported
nearly empty at once, not after PX4's minute-long pull. Without a capacity the
voltage-based value is reported. With BAT1_R_INTERNAL < 0 the per-cell resistance is estimated online by a
two-parameter recursive least squares (open-circuit voltage, resistance) with forgetting, as newer PX4 does.

The warning level (0 none, 1 low, 2 critical, 3 emergency: PX4's battery_status warning, MAV_BATTERY_CHARGE_STATE
minus 1) latches: it only gets worse until ``reset()`` (a new pack or flight), so noise cannot clear a failsafe.
Rejected samples (non-finite or absurd voltage or current, non-increasing time) are counted in ``rejected`` and
change nothing. Pure: no I/O, no clock, no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Final, Mapping, NamedTuple

from mypy_extensions import mypyc_attr

from autopilot.core.params import INT32, ParamDef
from autopilot.core.rotation import finite

PARAMS = [
    ParamDef("BAT1_N_CELLS", 3, 1, 16, "", "Number of cells in series (PX4's default is 0, unknown; 3 here, this "
             "airframe's 3S pack)", INT32, in_flight=False),
    ParamDef("BAT1_V_EMPTY", 3.6, 2.5, 4.0, "V", "Empty cell voltage, at rest after load compensation (PX4 "
             "default); about 10 % true charge on a LiPo, a reserve before the steep drop", in_flight=False),
    ParamDef("BAT1_V_CHARGED", 4.05, 3.5, 4.4, "V", "Full cell voltage (PX4 default; not the 4.2 V of a fresh "
             "charge, which reads as full anyway)", in_flight=False),
    ParamDef("BAT1_CAPACITY", 2200.0, -1.0, 100000.0, "mAh", "Pack capacity; <= 0 means unknown: voltage-only "
             "estimate and no time remaining (PX4's default is -1; this airframe's pack is 2200 mAh)",
             in_flight=False),
    ParamDef("BAT1_R_INTERNAL", 0.015, -1.0, 0.2, "Ohm", "Internal resistance per cell for the load compensation; "
             "< 0 estimates it online (PX4's default is -1; 0.015 is this airframe's 0.045 Ohm 3S pack)",
             in_flight=False),
]

TAU_V_S: Final = 1.0  # [s] voltage low-pass (PX4: 1 s)
TAU_I_S: Final = 1.0  # [s] current low-pass for the load compensation (PX4: 0.5 s; equal to TAU_V_S here, see above)
TAU_I_AVG_S: Final = 10.0  # [s] average current for the time remaining
K_VOLT: Final = 0.03  # [1/s] pull towards the voltage-based estimate at soc_v = 0 (PX4's 3e-4 per sample at 100 Hz)
MIN_CELL_V, MAX_CELL_V = 0.5, 4.5  # [V] a per-cell reading outside this is a wiring or sensor fault: rejected
#                                   (a sagging, failing pack reads 1.5-2 V per cell under load: that is data)
VOLT_CEILING: Final = 0.05  # [-] the reported charge is at most the voltage-based charge + this
MAX_CURRENT_A: Final = 500.0  # [A] beyond this the reading is rejected; readings in [-1, 0) (PX4's -1 "not measured",
#                        sensor offset) count as 0 A
MIN_AVG_CURRENT_A: Final = 0.1  # [A] below this average current the time remaining is unknown
RLS_R0, RLS_P_OCV0, RLS_P_R0 = 0.005, 0.1, 0.1  # [Ω], [V²], [Ω²] initial per-cell resistance and covariances
RLS_TAU_S: Final = 10.0  # [s] forgetting time constant of the resistance estimate
RLS_P_MAX: Final = 1.0  # covariance trace cap (no excitation at a steady current would wind it up)
R_MAX: Final = 0.2  # [Ω] per cell, clamp of the online estimate (BAT1_R_INTERNAL's maximum)


class BatteryWarning(IntEnum):
    NONE = 0
    LOW = 1
    CRITICAL = 2
    EMERGENCY = 3


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True, kw_only=True)
class BatteryParams:
    """BAT1_* and the failsafe thresholds (BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR, declared by the commander)."""

    low_thr: float  # [-] remaining below this: LOW
    crit_thr: float  # [-] ... CRITICAL
    emergen_thr: float  # [-] ... EMERGENCY
    n_cells: int = 3
    v_empty: float = 3.6  # [V] per cell
    v_charged: float = 4.05  # [V] per cell
    capacity_mah: float = 2200.0  # [mAh]; <= 0 unknown
    r_internal_ohm: float = 0.015  # [Ω] per cell; < 0 estimated online

    def __post_init__(self) -> None:
        check_values(self.n_cells, self.v_empty, self.v_charged)


def check_values(n_cells: float, v_empty: float, v_charged: float) -> None:
    """Raise ValueError for a parameter set the estimator cannot use (for the cross-parameter PARAM_SET check)."""
    if n_cells < 1 or n_cells != int(n_cells):
        raise ValueError(f"BAT1_N_CELLS = {n_cells} must be a positive integer")
    if not v_empty < v_charged:
        raise ValueError(f"BAT1_V_EMPTY ({v_empty:g} V) must be below BAT1_V_CHARGED ({v_charged:g} V)")


def battery_params(v: Mapping[str, float]) -> BatteryParams:
    """The typed view of the parameter store's values (BAT1_* and the commander's BAT_*_THR)."""
    return BatteryParams(low_thr=v["BAT_LOW_THR"], crit_thr=v["BAT_CRIT_THR"], emergen_thr=v["BAT_EMERGEN_THR"],
                         n_cells=int(v["BAT1_N_CELLS"]), v_empty=v["BAT1_V_EMPTY"], v_charged=v["BAT1_V_CHARGED"],
                         capacity_mah=v["BAT1_CAPACITY"], r_internal_ohm=v["BAT1_R_INTERNAL"])


class BatteryEstimate(NamedTuple):
    voltage_v: float  # [V] pack voltage, low-passed (τ = 1 s)
    current_a: float  # [A] discharge current, low-passed (τ = 1 s)
    remaining: float  # [-] state of charge 0..1 (NaN before the first valid reading)
    discharged_mah: float  # [mAh] counted since the start or reset()
    cell_voltage_v: float  # [V] load-compensated per-cell voltage (the estimate of the open-circuit voltage)
    warning: BatteryWarning  # latched until reset()
    time_remaining_s: float  # [s] remaining charge at the average current (NaN when unknown)
    r_internal_ohm: float  # [Ω] per-cell resistance used for the compensation (parameter or online estimate)
    time_us: int  # [µs] time of the last accepted reading (-1 before any)


NO_ESTIMATE = BatteryEstimate(math.nan, math.nan, math.nan, 0.0, math.nan, BatteryWarning.NONE, math.nan,
                              math.nan, -1)


class _ResistanceRls:
    """Per-cell θ = (open-circuit voltage [V], resistance [Ω]) from v_cell = ocv − R·I, RLS with forgetting."""

    def __init__(self, v_cell: float, current_a: float) -> None:
        self.ocv, self.r = v_cell + RLS_R0 * current_a, RLS_R0
        self.p = [RLS_P_OCV0, 0.0, 0.0, RLS_P_R0]  # covariance [p00, p01, p10, p11]

    def update(self, v_cell: float, current_a: float, dt_s: float) -> None:
        lam = math.exp(-dt_s / RLS_TAU_S)
        h0, h1 = 1.0, -current_a  # regressor
        p00, p01, p10, p11 = self.p
        ph0, ph1 = p00 * h0 + p01 * h1, p10 * h0 + p11 * h1  # P·h
        k0, k1 = ph0 / (lam + h0 * ph0 + h1 * ph1), ph1 / (lam + h0 * ph0 + h1 * ph1)
        e = v_cell - (h0 * self.ocv + h1 * self.r)
        self.ocv += k0 * e
        self.r = min(max(self.r + k1 * e, 0.0), R_MAX)
        hp0, hp1 = h0 * p00 + h1 * p10, h0 * p01 + h1 * p11  # hᵀ·P
        p = [(p00 - k0 * hp0) / lam, (p01 - k0 * hp1) / lam, (p10 - k1 * hp0) / lam, (p11 - k1 * hp1) / lam]
        trace = p[0] + p[3]
        scale = RLS_P_MAX / trace if trace > RLS_P_MAX else 1.0
        self.p = [x * scale for x in p]


class BatteryEstimator:
    """State of charge, discharged charge, warning level and time remaining of one pack. Not thread-safe."""

    def __init__(self, params: BatteryParams) -> None:
        self.params = params
        self.rejected = {"voltage": 0, "current": 0, "time": 0}  # counts of ignored readings, by reason
        self.reset()

    def configure(self, params: BatteryParams) -> None:
        """Take new parameters and keep the state (discharged charge, filters, latched warning)."""
        self.params = params

    def reset(self) -> None:
        """Forget everything (a new pack or flight): the next valid reading initialises the estimate."""
        self._last = NO_ESTIMATE
        self._t_us: int | None = None
        self._v_f = self._i_f = self._i_avg = self._i_last = 0.0
        self._soc = math.nan
        self._discharged_mah = 0.0
        self._warning = BatteryWarning.NONE
        self._rls: _ResistanceRls | None = None

    @property
    def estimate(self) -> BatteryEstimate:
        return self._last

    def update(self, voltage_v: float, current_a: float, time_us: int, armed: bool = True) -> BatteryEstimate:
        """Fuse one power-monitor reading; return the estimate (the previous one if the reading is rejected).

        Args:
            voltage_v: [V] pack voltage at the terminals (under load).
            current_a: [A] discharge current; values in [-1, 0) mean "not measured" or offset and count as 0 A.
            time_us: [µs] autopilot time of the reading; must increase.
            armed: the vehicle is armed (disarmed: the voltage-based charge is reported, see the module doc).
        """
        p = self.params
        n = p.n_cells
        if not (finite(voltage_v) and MIN_CELL_V * n <= voltage_v <= MAX_CELL_V * n):
            self.rejected["voltage"] += 1
            return self._last
        if not (finite(current_a) and -1.0 <= current_a <= MAX_CURRENT_A):
            self.rejected["current"] += 1
            return self._last
        if self._t_us is not None and time_us <= self._t_us:
            self.rejected["time"] += 1
            return self._last
        i = max(current_a, 0.0)
        prev_us = self._t_us
        dt = 0.0 if prev_us is None else (time_us - prev_us) * 1e-6
        self._t_us = time_us
        if prev_us is None:
            self._v_f, self._i_f, self._i_avg = voltage_v, i, i
        else:
            self._v_f += (1.0 - math.exp(-dt / TAU_V_S)) * (voltage_v - self._v_f)
            self._i_f += (1.0 - math.exp(-dt / TAU_I_S)) * (i - self._i_f)
            self._i_avg += (1.0 - math.exp(-dt / TAU_I_AVG_S)) * (i - self._i_avg)
        used_mah = 0.5 * (self._i_last + i) * dt / 3.6
        self._i_last = i
        self._discharged_mah += used_mah

        r = self._resistance(voltage_v / n, i, dt)
        v_cell = self._v_f / n + r * self._i_f
        soc_v = min(max((v_cell - p.v_empty) / (p.v_charged - p.v_empty), 0.0), 1.0)
        self._soc = soc_v if not armed else min(self._fuse(soc_v, used_mah, dt), soc_v + VOLT_CEILING)
        self._warning = max(self._warning, self._level(self._soc))
        t_rem = math.nan
        if p.capacity_mah > 0.0 and self._i_avg >= MIN_AVG_CURRENT_A:
            t_rem = self._soc * p.capacity_mah * 3.6 / self._i_avg
        self._last = BatteryEstimate(self._v_f, self._i_f, self._soc, self._discharged_mah, v_cell, self._warning,
                                     t_rem, r, time_us)
        return self._last

    def _resistance(self, v_cell_raw: float, current_a: float, dt_s: float) -> float:
        """[Ω] the per-cell resistance: the parameter, or (parameter < 0) the online estimate updated now."""
        if self.params.r_internal_ohm >= 0.0:
            return self.params.r_internal_ohm
        if self._rls is None:
            self._rls = _ResistanceRls(v_cell_raw, current_a)
        elif dt_s > 0.0:
            self._rls.update(v_cell_raw, current_a, dt_s)
        return self._rls.r

    def _fuse(self, soc_v: float, used_mah: float, dt_s: float) -> float:
        """[-] the reported state of charge from the voltage-based one and this interval's charge [mAh]."""
        cap = self.params.capacity_mah
        if cap <= 0.0:
            return soc_v
        if math.isnan(self._soc):
            return soc_v
        w = 1.0 - math.exp(-K_VOLT * (1.0 - soc_v) * dt_s)
        soc = (1.0 - w) * self._soc + w * soc_v - used_mah / cap
        return min(max(soc, 0.0), max(1.0 - self._discharged_mah / cap, 0.0))

    def _level(self, remaining: float) -> BatteryWarning:
        p = self.params
        if remaining < p.emergen_thr:
            return BatteryWarning.EMERGENCY
        if remaining < p.crit_thr:
            return BatteryWarning.CRITICAL
        if remaining < p.low_thr:
            return BatteryWarning.LOW
        return BatteryWarning.NONE
