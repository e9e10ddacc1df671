"""Control allocation: virtual input (T, M_x, M_y, M_z) → rotor speeds (ω1, ω2, ω3) and tail tilt α.

Exact inverse of the corrected eq. 03 (docs/model.md §3.2, §5). The map (X, Y, f2, f3) → (T, M) is linear
and invertible, with den = (3/2) l² + 2c²::

    D = f2 − f3 = M_x / ((√3/2) l)
    S = f2 + f3 = [l (M_y + l T) + c (M_z + c T)] / den
    Y =           [2c (M_y + l T) − (3/2) l (M_z + c T)] / den
    X = T − S,   f2 = (S + D)/2,   f3 = (S − D)/2
    f1 = √(X² + Y²),   α = atan2(Y, X),   ω_i = √(f_i / K_t)

Constraints (docs/model.md §5.2), all convex in (X, Y, f2, f3), so the feasible wrench set is convex and
bisection along a ray from a feasible point is exact: X ≥ f_min, |Y| ≤ X tan α_max, X² + Y² ≤ f_max², f_min ≤
f2, f3 ≤ f_max. (X ≥ f_min is the convex, slightly conservative form of f1 ≥ f_min; it is X ≥ 0 for the
shipped models, where ω_min = 0.)

Saturation priority (docs/model.md §5.3, PX4-like): 1. the full demand if feasible; 2. else, if (T, M_x, M_y,
0) is feasible, M_z scaled by the largest feasible λ ∈ [0, 1] (yaw shed first); 3. else T clamped to [T_min0,
T_max0] and (M_x, M_y) scaled by the largest feasible k ∈ [0, 1], M_z = 0; 4. commands clipped to the hardware
limits and the *achieved* wrench recomputed from the clipped commands (the NDO is fed the achieved wrench).

Plain float arithmetic on scalars: the unsaturated path runs every 2 ms and numpy's per-call overhead would dominate.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.control.model import VehicleModel
from autopilot.core.cycle import AllocationResult
from autopilot.core.rotation import finite

Vec3 = tuple[float, float, float]

__all__ = ["AllocationResult", "Allocator", "wrench_from_actuators"]

BISECT_ITERS: Final = 36  # bisection steps on λ or k: resolution 2^-36 ≈ 1.5e-11
_EDGE: Final = 1e-12  # relative margin that keeps the zero-moment thrust range strictly inside the limits despite rounding


def _forward(kt: float, l: float, c: float, w1: float, w2: float, w3: float,
             tilt: float) -> tuple[float, float, Vec3]:
    """Corrected eq. 03 (docs/model.md §3.2): (T [N], Y [N], M_frd [N m]) from rotor speeds [rad/s] and
    tilt [rad]."""
    f1, f2, f3 = kt * w1 * abs(w1), kt * w2 * abs(w2), kt * w3 * abs(w3)
    x, y = f1 * math.cos(tilt), f1 * math.sin(tilt)
    s = f2 + f3
    return (x + s, y, (0.5 * math.sqrt(3.0) * l * (f2 - f3), 0.5 * l * s - l * x + c * y, -l * y - c * x + c * s))


def wrench_from_actuators(model: VehicleModel, rotor_speed: Vec3, tilt: float) -> tuple[float, float, Vec3]:
    """Forward map of docs/model.md §3.2: (thrust T [N], side force Y [N], moment_frd [N m]) from ω_i [rad/s]
    and α [rad]."""
    return _forward(model.k_thrust, model.arm_length, model.c, rotor_speed[0], rotor_speed[1], rotor_speed[2], tilt)


class Allocator:
    """Wrench → actuator allocation for one vehicle model, with its saturation priorities
    (docs/model.md §5)."""

    __slots__ = ("model", "t_min0", "t_max0", "t_auth", "_kt", "_l", "_c", "_inv_kt", "_kx", "_a_s", "_b_s", "_a_y", "_b_y",
                 "_yr", "_f_min", "_f_max", "_f_max2", "_tan", "_tilt_max", "_w_min", "_w_max")

    def __init__(self, model: VehicleModel) -> None:
        m = model.validate()
        self.model = m
        l, c = m.arm_length, m.c
        den = 1.5 * l * l + 2.0 * c * c  # [m²] docs/model.md §5.1
        self._kt, self._l, self._c, self._inv_kt = m.k_thrust, l, c, 1.0 / m.k_thrust
        self._kx = 1.0 / (0.5 * math.sqrt(3.0) * l)  # D = M_x · _kx
        self._a_s, self._b_s = l / den, c / den  # S = _a_s (M_y + l T) + _b_s (M_z + c T)
        self._a_y, self._b_y = 2.0 * c / den, 1.5 * l / den  # Y = _a_y (M_y + l T) − _b_y (M_z + c T)
        self._f_min, self._f_max = m.f_min, m.f_max
        self._f_max2 = m.f_max * m.f_max
        self._tan, self._tilt_max = math.tan(m.tilt_max), m.tilt_max
        self._w_min, self._w_max = m.omega_min, m.omega_max
        # At M = 0 the allocation is linear in T: S = s_r T, X = x_r T, Y = y_r T, f2 = f3 = S/2.
        s_r = (l * l + c * c) / den
        x_r = 1.0 - s_r
        y_r = 0.5 * c * l / den
        self._yr = y_r
        if y_r > x_r * self._tan:  # the zero-moment tilt α* = atan(y_r/x_r) exceeds the servo range: only T = 0
            t_max = 0.0
        else:
            t_max = min(m.f_max / math.hypot(x_r, y_r), 2.0 * m.f_max / s_r)
        self.t_max0 = t_max * (1.0 - _EDGE)  # [N] largest zero-moment thrust (15.89 N for table1, docs/model.md §3.4)
        self.t_min0 = max(2.0 * m.f_min / s_r, m.f_min / x_r) * (1.0 + _EDGE)  # [N] smallest (0 when ω_min = 0)
        self.t_auth = 0.5 * (self.t_min0 + self.t_max0)  # [N] the thrust kept when roll/pitch cannot fit otherwise

    def hover_side_force_ratio(self) -> float:
        """Y/T at M = 0 (0.125 for table1, docs/model.md §5.1); the trim roll is φ* = −atan(Y/T)
        (docs/model.md §4)."""
        return self._yr

    def _feasible(self, t: float, mx: float, my: float, mz: float) -> bool:
        """True when the inverse (docs/model.md §5.1) of (T [N], M [N m]) satisfies every actuator
        constraint."""
        p, q = my + self._l * t, mz + self._c * t
        s = self._a_s * p + self._b_s * q
        y = self._a_y * p - self._b_y * q
        x = t - s
        d = mx * self._kx
        f2, f3 = 0.5 * (s + d), 0.5 * (s - d)
        lo, hi = self._f_min, self._f_max
        return (x >= lo and abs(y) <= x * self._tan and x * x + y * y <= self._f_max2
                and lo <= f2 <= hi and lo <= f3 <= hi)

    def is_feasible(self, thrust: float, moment_frd: Vec3) -> bool:
        """True when (T [N], M_frd [N m]) is achievable without saturation; False for non-finite input."""
        mx, my, mz = moment_frd
        if not (finite(thrust) and finite(mx) and finite(my) and finite(mz)):
            return False
        return self._feasible(thrust, mx, my, mz)

    def allocate(self, thrust: float, moment_frd: Vec3) -> AllocationResult:
        """Actuator commands for a demanded thrust T [N] (body −z) and moment M [N m] (body FRD),
        docs/model.md §5.

        Never raises and never returns NaN: a non-finite moment component is taken as 0 and a non-finite thrust
        as T_min0, with saturated=True (callers should still guard their own NaNs).
        """
        mx, my, mz = moment_frd
        forced = False
        if not (finite(thrust) and finite(mx) and finite(my) and finite(mz)):
            forced = True
            thrust = thrust if finite(thrust) else self.t_min0
            mx, my, mz = (v if finite(v) else 0.0 for v in (mx, my, mz))
        # Step 1: the full demand (the docs/model.md §5.1 inverse and the feasibility test inlined: this is
        # the 500 Hz hot path).
        p, q = my + self._l * thrust, mz + self._c * thrust
        s = self._a_s * p + self._b_s * q
        y = self._a_y * p - self._b_y * q
        x = thrust - s
        d = mx * self._kx
        f2, f3 = 0.5 * (s + d), 0.5 * (s - d)
        lo, hi = self._f_min, self._f_max
        if (x >= lo and abs(y) <= x * self._tan and x * x + y * y <= self._f_max2
                and lo <= f2 <= hi and lo <= f3 <= hi):
            return self._commands(x, y, f2, f3, forced, 1.0, 1.0, False)
        # Step 2: shed yaw first.
        if self._feasible(thrust, mx, my, 0.0):
            lam = self._bisect_yaw(thrust, mx, my, mz)
            return self._result(thrust, mx, my, lam * mz, True, lam, 1.0, False)
        # Step 3: drop yaw, clamp the thrust, and keep roll/pitch before thrust (PX4's mixer priority: attitude
        # authority first): above mid-range, the thrust nearest the demand at which the full roll/pitch moment
        # fits; only when none does, roll/pitch scaled at the demanded or the mid-range thrust, whichever keeps
        # more; below mid-range roll/pitch scaled at the demanded thrust, never raised (PX4 without airmode).
        # Keeping the thrust and scaling roll/pitch instead leaves no moment at full thrust: a steep brake then
        # pitches on past the tilt limit.
        t = min(max(thrust, self.t_min0), self.t_max0)
        k = 1.0
        if not self._feasible(t, mx, my, 0.0):
            if t <= self.t_auth:  # low thrust is never raised for authority (PX4 without MC_AIRMODE)
                k = self._bisect_rp(t, mx, my)
            elif self._feasible(self.t_auth, mx, my, 0.0):
                t = self._bisect_thrust(t, self.t_auth, mx, my)
            else:  # the larger roll/pitch share of the demanded and the mid-range thrust (the demand on a tie)
                k = self._bisect_rp(t, mx, my)
                k_auth = self._bisect_rp(self.t_auth, mx, my)
                if k_auth > k:
                    t, k = self.t_auth, k_auth
        return self._result(t, k * mx, k * my, 0.0, True, 0.0 if mz != 0.0 else 1.0, k, t != thrust)

    def _bisect_thrust(self, t_bad: float, t_ok: float, mx: float, my: float) -> float:
        """The feasible thrust [N] nearest t_bad on the way to t_ok (the feasible thrusts of one moment form an
        interval: every constraint is convex in (T, M))."""
        for _ in range(BISECT_ITERS):
            mid = 0.5 * (t_bad + t_ok)
            if self._feasible(mid, mx, my, 0.0):
                t_ok = mid
            else:
                t_bad = mid
        return t_ok

    def _bisect_yaw(self, t: float, mx: float, my: float, mz: float) -> float:
        """Largest λ ∈ [0, 1] with (T, M_x, M_y, λ M_z) feasible; λ = 0 is feasible, λ = 1 is not."""
        lo, hi = 0.0, 1.0
        for _ in range(BISECT_ITERS):
            mid = 0.5 * (lo + hi)
            if self._feasible(t, mx, my, mid * mz):
                lo = mid
            else:
                hi = mid
        return lo

    def _bisect_rp(self, t: float, mx: float, my: float) -> float:
        """Largest k ∈ [0, 1] with (T, k M_x, k M_y, 0) feasible; k = 0 is feasible for T in [T_min0, T_max0]."""
        lo, hi = 0.0, 1.0
        for _ in range(BISECT_ITERS):
            mid = 0.5 * (lo + hi)
            if self._feasible(t, mid * mx, mid * my, 0.0):
                lo = mid
            else:
                hi = mid
        return lo

    def _result(self, t: float, mx: float, my: float, mz: float, saturated: bool, yaw_scale: float,
                rp_scale: float, clamped: bool) -> AllocationResult:
        """Invert (T [N], M [N m]) by docs/model.md §5.1, then finish as `_commands`."""
        p, q = my + self._l * t, mz + self._c * t
        s = self._a_s * p + self._b_s * q
        d = mx * self._kx
        return self._commands(t - s, self._a_y * p - self._b_y * q, 0.5 * (s + d), 0.5 * (s - d), saturated,
                              yaw_scale, rp_scale, clamped)

    def _commands(self, x: float, y: float, f2: float, f3: float, saturated: bool, yaw_scale: float,
                  rp_scale: float, clamped: bool) -> AllocationResult:
        """Step 4: (X, Y, f2, f3) [N] → clipped ω [rad/s], α [rad], and the achieved wrench of those commands."""
        lo, hi = self._f_min, self._f_max
        f1 = math.sqrt(x * x + y * y)
        f1 = lo if f1 < lo else (hi if f1 > hi else f1)
        f2 = lo if f2 < lo else (hi if f2 > hi else f2)
        f3 = lo if f3 < lo else (hi if f3 > hi else f3)
        am = self._tilt_max
        al = math.atan2(y, x)
        al = -am if al < -am else (am if al > am else al)
        ik, wl, wh = self._inv_kt, self._w_min, self._w_max
        w1, w2, w3 = math.sqrt(f1 * ik), math.sqrt(f2 * ik), math.sqrt(f3 * ik)
        w1 = wl if w1 < wl else (wh if w1 > wh else w1)
        w2 = wl if w2 < wl else (wh if w2 > wh else w2)
        w3 = wl if w3 < wl else (wh if w3 > wh else w3)
        thrust, side, moment = _forward(self._kt, self._l, self._c, w1, w2, w3, al)
        # positional arguments: measurably cheaper than keywords on the hot path (field order of AllocationResult)
        return AllocationResult((w1, w2, w3), al, thrust, moment, side, saturated, yaw_scale, rp_scale, clamped)
