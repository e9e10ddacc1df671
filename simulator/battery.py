"""A LiPo battery: open-circuit voltage versus state of charge, internal resistance (sag under load), drain.

The load current follows the rotor thrusts as I = I_avionics + I_hover · Σ (f_i / f_hover,i)^1.5 / 3 (momentum
theory: rotor power ∝ thrust^1.5), scaled so that hover draws ``hover_current_a``: the Table 1 rotor constants are
not physical, so the current is anchored to a typical 0.8 kg tricopter (≈ 8 A on 3S) instead. Pure.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass

from mypy_extensions import mypyc_attr

# Open-circuit voltage of one LiPo cell against state of charge (typical discharge curve, 0 → 1).
_SOC = (0.0, 0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.00)
_VOC = (3.27, 3.50, 3.61, 3.69, 3.73, 3.77, 3.80, 3.84, 3.89, 3.96, 4.06, 4.20)


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class BatteryConfig:
    cells: int = 3
    capacity_mah: float = 2200.0
    internal_resistance_ohm: float = 0.045  # [Ω] pack
    hover_current_a: float = 8.0  # [A] at hover thrust
    avionics_current_a: float = 0.5  # [A]
    initial_soc: float = 1.0  # [-]


class Battery:
    def __init__(self, cfg: BatteryConfig, hover_thrust_n: tuple[float, float, float]) -> None:
        self.cfg = cfg
        self.soc = cfg.initial_soc
        self.current_a = cfg.avionics_current_a
        self.consumed_mah = 0.0
        self._f_hover = hover_thrust_n
        self.extra_resistance_ohm = 0.0  # fault injection: a degraded pack sags more ...
        self.drain_factor = 1.0  # ... and drains faster
        self._cells = float(cfg.cells)
        self._soc_pts: tuple[float, ...] = _SOC  # the curve, read per step as attributes (module tuples are
        self._voc_pts: tuple[float, ...] = _VOC  # dict lookups in the compiled build)
        self.voltage_v = self.open_circuit_v()

    def open_circuit_v(self) -> float:
        """[V] pack open-circuit voltage at the present state of charge (the cell curve, linearly interpolated)."""
        s = min(max(self.soc, 0.0), 1.0)
        soc, voc = self._soc_pts, self._voc_pts
        for i in range(1, len(soc)):
            if s <= soc[i]:
                k = (s - soc[i - 1]) / (soc[i] - soc[i - 1])
                return self._cells * (voc[i - 1] + k * (voc[i] - voc[i - 1]))
        return self._cells * voc[-1]

    def update(self, rotor_thrust_n: tuple[float, float, float], dt_s: float) -> None:
        """Drain for dt_s [s] at the load set by the rotor thrusts [N]."""
        c = self.cfg
        h = self._f_hover
        r0, r1, r2 = (max(rotor_thrust_n[0], 0.0) / h[0], max(rotor_thrust_n[1], 0.0) / h[1],
                      max(rotor_thrust_n[2], 0.0) / h[2])
        load = (r0 * math.sqrt(r0) + r1 * math.sqrt(r1) + r2 * math.sqrt(r2)) / 3.0  # Σ (f/f_hover)^1.5 / 3
        self.current_a = c.avionics_current_a + c.hover_current_a * load
        used = self.current_a * dt_s / 3.6 * self.drain_factor  # [mAh]
        self.consumed_mah += used
        self.soc = max(0.0, self.soc - used / c.capacity_mah)
        self.voltage_v = self.open_circuit_v() - self.current_a * (c.internal_resistance_ohm + self.extra_resistance_ohm)
