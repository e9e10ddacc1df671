"""Hover trim of any airframe (docs/model.md §4), computed in closed form, never hard-coded.

Unknowns f1, f2, f3, α, φ with v = ω = 0, θ = 0 (F_frd has no x component), ψ free:

* M_x = 0  ⇒  f2 = f3
* M_y = 0 and M_z = 0  ⇒  tan α* = c l / (l² + 2c²),  f2/f1 = cos α − (c/l) sin α
* body y/z force balance  ⇒  tan φ* = −Y/T,  f1 = m g / √((cos α + 2 f2/f1)² + sin² α)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.airframe import Airframe


@dataclass(frozen=True, slots=True)
class HoverTrim:
    rotor_speed: tuple[float, float, float]  # [rad/s] ω1*, ω2*, ω3*
    rotor_thrust: tuple[float, float, float]  # [N] f1*, f2*, f3*
    tilt: float  # [rad] α*
    roll: float  # [rad] φ* (= −atan(Y*/T*))
    thrust: float  # [N] T* = body −z force
    side_force: float  # [N] Y* = body +y force


def hover_trim(airframe: Airframe, gravity: float) -> HoverTrim:
    """Equilibrium actuator settings and roll angle for hover of ``airframe`` under ``gravity`` [m/s²]."""
    c, l = airframe.torque_ratio, airframe.arm_length
    alpha = airframe.trim_tilt
    ratio = math.cos(alpha) - (c / l) * math.sin(alpha)  # f2 / f1
    f1 = airframe.mass * gravity / math.hypot(math.cos(alpha) + 2.0 * ratio, math.sin(alpha))
    f2 = ratio * f1
    thrust = f1 * math.cos(alpha) + 2.0 * f2
    side = f1 * math.sin(alpha)
    kt = airframe.k_thrust
    w1, w2 = math.sqrt(f1 / kt), math.sqrt(f2 / kt)
    return HoverTrim(rotor_speed=(w1, w2, w2), rotor_thrust=(f1, f2, f2), tilt=alpha,
                     roll=-math.atan2(side, thrust), thrust=thrust, side_force=side)
