"""Smooth reference trajectories for the autonomous modes (PX4's flight-task trajectories: jerk-limited setpoints
with velocity and acceleration feed-forward), local NED, on plain floats (one step per 4 ms control cycle).

**Velocity plan.** The minimum-time change from (v0, a0) to (v_t, 0) with |jerk| ≤ J, |a| ≤ A (PX4's
VelocitySmoothing T1, T2, T3): ramp the acceleration at ±J to a hold value σ a_p, hold it for t2, ramp it back to 0.
A ramp from a_s to a_e lasts |a_e − a_s|/J and changes the velocity by |a_e − a_s| (a_e + a_s) / (2J). Unwinding a0
at once reaches v_z = v0 + a0|a0|/(2J), so σ = sign(v_t − v_z), and the velocity balance

    v_t − v0 = |σ a_p − a0| (σ a_p + a0)/(2J) + σ a_p t2 + σ a_p²/(2J)

gives with t2 = 0 the triangular peak a_p² = a0²/2 + σ J (v_t − v0); above A², a_p = A and t2 follows from the
balance. A step integrates the piecewise-cubic motion exactly, across phase boundaries that fall inside it.

**Stopping distance.** The braking plan is the velocity plan to the exit speed v_e (0 for a stop); its length
D(v, a) is the jerk-limited stopping distance. From a = 0 the acceleration profile is symmetric, so v(t) is
point-symmetric about its midpoint, the mean speed is (v + v_e)/2 and D = (v + v_e) T / 2, with Δv = v − v_e:

    Δv ≥ A²/J (trapezoid):  T = Δv/A + A/J    D = (v² − v_e²)/(2A) + (v + v_e) A/(2J)
    Δv < A²/J (triangle):   T = 2 √(Δv/J)     D = (v + v_e) √(Δv/J)

(with a ≠ 0 the code sums the plan's three phases, which adds the unwinding ramp).

**Position steps: the braking-distance test.** With d ≥ 0 the distance to the target along the direction toward it:
(1) if D(now) ≥ d − ε the state is on (or past) the braking surface: follow the braking plan for dt; (2) otherwise
take one dt of the *go plan* (the velocity plan to v_max toward the target) if the braking plan from where it
ends still fits, D ≤ d there; (3) otherwise the switch falls inside this step: find τ with D = d after τ of the
go plan (Illinois regula falsi), go for τ and brake for dt − τ. Re-planning from a state on the plan reproduces
the plan, so a fixed target gives the time-optimal profile (the switch placed inside its step), and a target that
moves every step, dt jitter or any (v, a) go through the same test (moving away: the go plan brakes, reverses and
comes back; beyond a limit, the plan returns within it at the jerk limit). The last step of a stop lands on the
end of the braking plan, where the state is snapped to (x_t, 0, 0): it then stays put exactly, with no chatter.

Inputs are finite numbers: a NaN (or infinite) state, limit, target or dt raises ValueError; dt ≤ 0 is a no-op.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final, NamedTuple, Sequence

from autopilot.core.rotation import wrap_pi
from autopilot.core.topics import TrajectoryPoint
from autopilot.core.types import ZERO3, Vec3

EPS_X: Final = 1e-9  # [m] a state this close to the braking surface is on it (rounding is ~1e-13 m)
SNAP_X, SNAP_V, SNAP_A = 1e-6, 1e-9, 1e-9  # [m, m/s, m/s²] at rest this close to the target: snap onto it
C_MIN: Final = 1e-3  # [-] floor of an axis's share of the horizontal limits (VelocityTrajectory)
_INF = math.inf


class Limits(NamedTuple):
    """Kinematic limits of a trajectory (PX4 defaults); all finite and > 0."""

    v_xy: float = 5.0  # [m/s] horizontal speed (MPC_XY_CRUISE)
    v_up: float = 3.0  # [m/s] climb rate (MPC_Z_V_AUTO_UP)
    v_down: float = 1.5  # [m/s] descent rate (MPC_Z_V_AUTO_DN)
    a_xy: float = 3.0  # [m/s²] horizontal acceleration (MPC_ACC_HOR)
    a_z: float = 3.0  # [m/s²] vertical acceleration (MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX)
    j: float = 4.0  # [m/s³] jerk (MPC_JERK_AUTO)

    def along(self, u_n: float, u_e: float, u_d: float) -> tuple[float, float]:
        """(v_max [m/s], a_max [m/s²]) along the unit NED direction u: the largest whose horizontal part is within
        v_xy / a_xy and whose vertical part within v_down (u_d > 0) or v_up, and a_z."""
        h, z = math.hypot(u_n, u_e), abs(u_d)
        v = self.v_xy / h if h > 1e-12 else _INF
        a = self.a_xy / h if h > 1e-12 else _INF
        if z > 1e-12:
            v = min(v, (self.v_down if u_d > 0.0 else self.v_up) / z)
            a = min(a, self.a_z / z)
        return v, a


def _check_limits(lim: Limits) -> Limits:
    if not all(0.0 < x < _INF for x in lim):
        raise ValueError(f"limits must be finite and > 0: {lim}")
    return lim


def _num(name: str, x: float) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def _vec(name: str, v: Sequence[float]) -> Vec3:
    if len(v) != 3:
        raise ValueError(f"{name} must have 3 components")
    return (_num(name, v[0]), _num(name, v[1]), _num(name, v[2]))


# ---------------------------------------------------------------------------------------------------- 1-D core
def _plan(v0: float, a0: float, vt: float, a_max: float, j: float) -> tuple[float, ...]:
    """The velocity plan (v0, a0) → (vt, 0): (j1, t1, a_hold, t2, j3, t3, vt) [m/s³, s, m/s², s, m/s³, s, m/s]."""
    dv = vt - v0 - a0 * abs(a0) / (2.0 * j)  # vt − v_z
    if dv == 0.0:  # unwinding the acceleration is the whole plan
        return 0.0, 0.0, a0, 0.0, (-j if a0 > 0.0 else j), abs(a0) / j, vt
    sg = 1.0 if dv > 0.0 else -1.0
    ap2 = 0.5 * a0 * a0 + sg * j * (vt - v0)
    if ap2 <= a_max * a_max:
        ah, t2 = sg * math.sqrt(max(ap2, 0.0)), 0.0
    else:
        ah = sg * a_max
        t2 = max((vt - v0 - abs(ah - a0) * (ah + a0) / (2.0 * j) - ah * a_max / (2.0 * j)) / ah, 0.0)
    return (j if ah > a0 else -j), abs(ah - a0) / j, ah, t2, -sg * j, abs(ah) / j, vt


def _advance(x: float, v: float, a: float, p: tuple[float, ...], tau: float) -> tuple[float, float, float]:
    """The state after tau [s] of plan p from (x, v, a); past the plan's end it coasts at (vt, 0)."""
    j1, t1, ah, t2, j3, t3, vt = p
    t = tau if tau < t1 else t1
    x += t * (v + t * (0.5 * a + t * j1 / 6.0))
    v += t * (a + 0.5 * t * j1)
    if tau <= t1:
        return x, v, a + j1 * t
    tau -= t1
    t = tau if tau < t2 else t2
    x += t * (v + 0.5 * ah * t)
    v += ah * t
    if tau <= t2:
        return x, v, ah
    tau -= t2
    t = tau if tau < t3 else t3
    x += t * (v + t * (0.5 * ah + t * j3 / 6.0))
    if tau < t3:
        return x, v + t * (ah + 0.5 * t * j3), ah + j3 * t
    return x + vt * (tau - t3), vt, 0.0


def _length(v: float, a: float, p: tuple[float, ...]) -> float:
    """[m] the distance plan p covers from (v, a) to its end."""
    j1, t1, ah, t2, j3, t3, _ = p
    x = t1 * (v + t1 * (0.5 * a + t1 * j1 / 6.0))
    v += t1 * (a + 0.5 * t1 * j1)
    x += t2 * (v + 0.5 * ah * t2)
    v += ah * t2
    return x + t3 * (v + t3 * (0.5 * ah + t3 * j3 / 6.0))


def stopping_distance(v: float, a: float, a_max: float, j_max: float, v_end: float = 0.0) -> float:
    """[m] the jerk-limited distance from (v [m/s], a [m/s²]) to (v_end, 0) (module docstring; signed along v)."""
    return _length(v, a, _plan(v, a, v_end, a_max, j_max))


class JerkLimited1D:
    """A 1-D third-order profile: position x [m], velocity v [m/s], acceleration a [m/s²] driven by a piecewise-
    constant jerk within ±j_max (the module docstring gives the algorithm)."""

    __slots__ = ("x", "v", "a", "_ck", "_cp", "_cd")

    def __init__(self, x: float = 0.0, v: float = 0.0, a: float = 0.0) -> None:
        self.reset(x, v, a)

    def reset(self, x: float, v: float = 0.0, a: float = 0.0) -> None:
        """Set the state (finite, else ValueError)."""
        self.x, self.v, self.a = _num("x", x), _num("v", v), _num("a", a)
        self._ck: tuple[float, ...] = ()  # cache: (v, a, v_exit, a_max, j_max) → its braking plan and length
        self._cp: tuple[float, ...] = ()  # the cached braking plan
        self._cd = 0.0

    def step_to_velocity(self, dt: float, v_target: float, a_max: float, j_max: float) -> bool:
        """Advance dt [s] along the time-optimal jerk-limited change to v_target [m/s] (PX4 VelocitySmoothing);
        True once at v_target with a = 0. dt ≤ 0 is a no-op; NaN or infinite arguments raise ValueError."""
        if not (0.0 < a_max < _INF and 0.0 < j_max < _INF and -_INF < v_target < _INF):
            raise ValueError("step_to_velocity: non-finite or non-positive argument")
        if not 0.0 < dt < _INF:
            if not dt <= 0.0:
                raise ValueError(f"dt must be finite, got {dt}")
            return self.v == v_target and self.a == 0.0
        v, a = self.v, self.a
        if v == v_target and a == 0.0:
            self.x += v * dt
            return True
        self.x, self.v, self.a = _advance(self.x, v, a, _plan(v, a, v_target, a_max, j_max), dt)
        return self.v == v_target and self.a == 0.0

    def step_to_position(self, dt: float, x_target: float, v_max: float, a_max: float, j_max: float,
                         v_exit: float = 0.0) -> bool:
        """Advance dt [s] toward x_target [m] as fast as |v| ≤ v_max [m/s], |a| ≤ a_max [m/s²], |jerk| ≤ j_max
        [m/s³] allow, arriving at rest, or passing x_target at the signed velocity v_exit [m/s] when that points
        away from here through the target (else it stops there). True on arrival: at rest on the target (snapped
        exactly), or at/past it for a fly-through; a caller that keeps the same target after a fly-through sees
        the profile come back. dt ≤ 0 is a no-op; NaN or infinite arguments raise ValueError."""
        if not (0.0 < v_max < _INF and 0.0 < a_max < _INF and 0.0 < j_max < _INF and -_INF < v_exit < _INF
                and -_INF < x_target < _INF):
            raise ValueError("step_to_position: non-finite or non-positive argument")
        x0, e = self.x, x_target - self.x
        if not 0.0 < dt < _INF:
            if not dt <= 0.0:
                raise ValueError(f"dt must be finite, got {dt}")
            return e == 0.0 and self.v == v_exit and self.a == 0.0
        s = 1.0 if (e > 0.0 or (e == 0.0 and self.v <= 0.0)) else -1.0  # toward the target
        d, u, b = s * e, s * self.v, s * self.a
        ue = s * v_exit
        ue = 0.0 if ue < 0.0 else (ue if ue < v_max else v_max)
        key = (u, b, ue, a_max, j_max)
        if key == self._ck:  # the braking plan the last go step already computed
            pb, db = self._cp, self._cd
        else:
            pb = _plan(u, b, ue, a_max, j_max)
            db = _length(u, b, pb)
        eps = EPS_X + 1e-15 * d
        if db >= d - eps:  # (1) on or past the braking surface
            x, v, a = _advance(0.0, u, b, pb, dt)
        else:
            pg: tuple[float, ...] = _plan(u, b, v_max, a_max, j_max) if u != v_max or b != 0.0 else ()
            if pg:
                x, v, a = _advance(0.0, u, b, pg, dt)
                pn = _plan(v, a, ue, a_max, j_max)
                dn = _length(v, a, pn)
            else:  # cruising: the go plan coasts, the braking plan stays the same
                x, v, a, pn, dn = u * dt, u, 0.0, pb, db
            f1 = d - x - dn
            if f1 < 0.0:  # (3) the switch to braking falls inside this step
                pg = pg or (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, u)
                x, v, a = _switch(d - db, f1, d, u, b, pg, ue, a_max, j_max, dt, eps)
            else:  # (2) go, and keep the braking plan from the new state for the next step
                self._ck, self._cp, self._cd = (v, a, ue, a_max, j_max), pn, dn
        if ue == 0.0 and abs(d - x) <= SNAP_X and abs(v) <= SNAP_V and abs(a) <= SNAP_A:
            self.x, self.v, self.a = x_target, 0.0, 0.0
            return True
        self.x, self.v, self.a = x0 + s * x, s * v, s * a
        return ue > 0.0 and d - x <= SNAP_X


def _switch(f0: float, f1: float, d: float, u: float, b: float, pg: tuple[float, ...], ue: float, a_max: float,
            j: float, dt: float, eps: float) -> tuple[float, float, float]:
    """Go for τ, brake for dt − τ, with τ the root of f(τ) = d − x_go(τ) − D(go(τ)); f(0) = f0 > 0 > f1 = f(dt)."""
    lo, hi, side = 0.0, dt, 0
    xs = vs = as_ = 0.0
    for _ in range(40):
        tau = (lo * f1 - hi * f0) / (f1 - f0)
        xs, vs, as_ = _advance(0.0, u, b, pg, tau)
        f = d - xs - _length(vs, as_, _plan(vs, as_, ue, a_max, j))
        if abs(f) <= 0.01 * eps or hi - lo <= 1e-12 * dt:
            break
        if f > 0.0:  # Illinois: halve the end that stayed twice
            lo, f0, f1, side = tau, f, (0.5 * f1 if side > 0 else f1), 1
        else:
            hi, f1, f0, side = tau, f, (0.5 * f0 if side < 0 else f0), -1
    xr, v, a = _advance(0.0, vs, as_, _plan(vs, as_, ue, a_max, j), dt - tau)
    return xs + xr, v, a


# ---------------------------------------------------------------------------------------------------- 3-D shapes
def _unit(v: Vec3) -> tuple[Vec3, float]:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return ((v[0] / n, v[1] / n, v[2] / n), n) if n > 1e-9 else ((1.0, 0.0, 0.0), 0.0)


def _on_line(p: Vec3, u: Vec3, g: JerkLimited1D, done: bool) -> TrajectoryPoint:
    """The point s = g.x [m] along the unit u from p, with g's velocity and acceleration along u."""
    s, v, a = g.x, g.v, g.a
    return TrajectoryPoint((p[0] + s * u[0], p[1] + s * u[1], p[2] + s * u[2]), (v * u[0], v * u[1], v * u[2]),
                           (a * u[0], a * u[1], a * u[2]), done)


class LineTrajectory:
    """The straight leg start_ned → end_ned [m, NED], its along-track distance s [m] driven by a JerkLimited1D so
    the reference stays exactly on the line (zero cross-track), with speed and acceleration along the line from
    Limits.along (horizontal part ≤ v_xy / a_xy, vertical ≤ v_up or v_down / a_z) and jerk ≤ j. It starts from the
    along-track speed v0_along [m/s] and acceleration a0_along [m/s²] (the vehicle's motion projected on the line,
    see from_motion), so a leg begun while moving does not jump; moving backwards it brakes, reverses and comes
    back. exit_speed [m/s] ≥ 0 (capped at the line's speed) flies through the end: done is then True and the
    reference coasts on along the line at the exit speed until the caller switches legs.

    A leg can also begin off its line (``s0_along`` [m] along it, ``lateral`` = (unit n ⟂ the line, offset d0 [m],
    its rate [m/s] and acceleration [m/s²] along n)): the reference then starts at start + s0 u + d0 n, exactly where
    it was, and the offset goes to zero on its own jerk-limited profile with the horizontal limits while the
    along-track part runs as usual. A mission's next leg after a fly-through waypoint is so a leg from that
    waypoint, merged onto from where the reference turned (PX4 flies the line between the waypoints). done waits
    for both."""

    def __init__(self, start_ned: Sequence[float], end_ned: Sequence[float], limits: Limits = Limits(),
                 v0_along: float = 0.0, a0_along: float = 0.0, exit_speed: float = 0.0,
                 _unit_ned: Vec3 | None = None, s0_along: float = 0.0,
                 lateral: tuple[Vec3, float, float, float] | None = None) -> None:
        self.start_ned, self.end_ned = _vec("start_ned", start_ned), _vec("end_ned", end_ned)
        self.limits = _check_limits(limits)
        s, e = self.start_ned, self.end_ned
        self.unit_ned, self.length_m = _unit((e[0] - s[0], e[1] - s[1], e[2] - s[2]))
        if self.length_m == 0.0 and _unit_ned is not None:
            self.unit_ned = _unit_ned
        self._v_max, self._a_max = limits.along(*self.unit_ned)
        x = _num("exit_speed", exit_speed)
        if x < 0.0:
            raise ValueError("exit_speed must be ≥ 0")
        self.exit_speed = min(x, self._v_max)
        self._gen = JerkLimited1D(s0_along, v0_along, a0_along)
        self._lat: JerkLimited1D | None = None  # the offset from the line along _lat_unit, None once on it
        self._lat_unit: Vec3 = ZERO3
        self._lat_v = self._lat_a = 0.0  # [m/s], [m/s²] its limits
        if lateral is not None and lateral[1] != 0.0:
            n = self._lat_unit = lateral[0]
            self._lat = JerkLimited1D(lateral[1], lateral[2], lateral[3])
            self._lat_v, self._lat_a = limits.along(*n)
        self._along_done = False
        self.done = False

    @classmethod
    def from_motion(cls, start_ned: Sequence[float], end_ned: Sequence[float], limits: Limits = Limits(),
                    vel_ned: Sequence[float] = ZERO3, accel_ned: Sequence[float] = ZERO3,
                    exit_speed: float = 0.0, from_ned: Sequence[float] | None = None) -> LineTrajectory:
        """The leg starting from the vehicle's velocity [m/s] and acceleration [m/s²] (NED) projected on it; with
        ``from_ned`` [m] the reference begins there (off the line: it merges onto it, the class docstring says how)."""
        s, e = _vec("start_ned", start_ned), _vec("end_ned", end_ned)
        v, a = _vec("vel_ned", vel_ned), _vec("accel_ned", accel_ned)
        u, n = _unit((e[0] - s[0], e[1] - s[1], e[2] - s[2]))
        if n == 0.0:  # a zero-length leg: along the motion (it brakes and comes back)
            u, n = _unit(v)
            u = u if n > 0.0 else _unit(a)[0]
        s0, lateral = 0.0, None
        if from_ned is not None:
            f = _vec("from_ned", from_ned)
            r = (f[0] - s[0], f[1] - s[1], f[2] - s[2])
            s0 = r[0] * u[0] + r[1] * u[1] + r[2] * u[2]
            w, d0 = _unit((r[0] - s0 * u[0], r[1] - s0 * u[1], r[2] - s0 * u[2]))
            if d0 > 1e-6:
                lateral = (w, d0, v[0] * w[0] + v[1] * w[1] + v[2] * w[2], a[0] * w[0] + a[1] * w[1] + a[2] * w[2])
        return cls(s, e, limits, v[0] * u[0] + v[1] * u[1] + v[2] * u[2], a[0] * u[0] + a[1] * u[1] + a[2] * u[2],
                   exit_speed, _unit_ned=u, s0_along=s0, lateral=lateral)

    @property
    def remaining_m(self) -> float:
        """[m] along-track distance still to go (0 once past the end)."""
        return max(self.length_m - self._gen.x, 0.0)

    @property
    def speed(self) -> float:
        """[m/s] along-track speed of the reference (negative: moving back toward the start)."""
        return self._gen.v

    def step(self, dt: float) -> TrajectoryPoint:
        """Advance dt [s] (≤ 0: no-op; NaN or ∞: ValueError) and return the reference."""
        g = self._gen
        if not self._along_done:
            self._along_done = g.step_to_position(dt, self.length_m, self._v_max, self._a_max, self.limits.j,
                                                  self.exit_speed)
        elif self.exit_speed > 0.0:
            g.step_to_velocity(dt, self.exit_speed, self._a_max, self.limits.j)
        elif not dt < _INF:
            raise ValueError(f"dt must be finite, got {dt}")
        lat = self._lat
        if lat is not None and lat.step_to_position(dt, 0.0, self._lat_v, self._lat_a, self.limits.j):
            self._lat = None  # on the line (snapped exactly)
        self.done = self._along_done and self._lat is None
        return self.point()

    def point(self) -> TrajectoryPoint:
        """The current reference (pos_ned [m], vel_ned [m/s], accel_ned [m/s²], done)."""
        lat = self._lat
        if lat is None:
            if self.done and self._gen.v == 0.0:
                return TrajectoryPoint(self.end_ned, ZERO3, ZERO3, True)
            return _on_line(self.start_ned, self.unit_ned, self._gen, self.done)
        p, v, a, _ = _on_line(self.start_ned, self.unit_ned, self._gen, False)
        n, d, dv, da = self._lat_unit, lat.x, lat.v, lat.a
        return TrajectoryPoint((p[0] + d * n[0], p[1] + d * n[1], p[2] + d * n[2]),
                               (v[0] + dv * n[0], v[1] + dv * n[1], v[2] + dv * n[2]),
                               (a[0] + da * n[0], a[1] + da * n[1], a[2] + da * n[2]), False)


class BrakeTrajectory(LineTrajectory):
    """PX4's hold entry: from pos_ned [m], vel_ned [m/s], accel_ned [m/s²] (NED), brake to rest along the current
    direction of motion (of the acceleration when at rest) with Limits.along it and jerk ≤ j, and hold the point
    where it stops: stop_point_ned, known at construction (the stopping distance of the module docstring; the
    leg's end). The acceleration across the direction of motion is dropped."""

    def __init__(self, pos_ned: Sequence[float], vel_ned: Sequence[float] = ZERO3,
                 accel_ned: Sequence[float] = ZERO3, limits: Limits = Limits()) -> None:
        p, v, a = _vec("pos_ned", pos_ned), _vec("vel_ned", vel_ned), _vec("accel_ned", accel_ned)
        u, speed = _unit(v)
        if speed == 0.0:
            u = _unit(a)[0]
        b = a[0] * u[0] + a[1] * u[1] + a[2] * u[2]
        d = stopping_distance(speed, b, _check_limits(limits).along(*u)[1], limits.j)
        self.stop_point_ned: Vec3 = (p[0] + d * u[0], p[1] + d * u[1], p[2] + d * u[2])
        k = -1.0 if d < 0.0 else 1.0  # the leg runs from p to the stop point: along −u when that lies behind
        super().__init__(p, self.stop_point_ned, limits, k * speed, k * b, _unit_ned=u)


class VelocityTrajectory:
    """Velocity-commanded modes (sticks, offboard velocity): each NED axis tracks its target with the time-optimal
    jerk-limited velocity change (horizontal a_xy, vertical a_z, jerk j) and the position [m] integrates the
    smoothed velocity, so a position controller with feed-forward can track it. The target [m/s] is limited to
    v_xy in horizontal norm and to −v_up..v_down vertically. The horizontal limits are shared between the axes in
    proportion to the remaining velocity change (an axis's share never below its current |a|/a_xy, the pair
    normalised, then floored at C_MIN): a change from steady motion is a straight line in velocity space with
    |a_xy| ≤ a_xy; after arbitrary changes each axis stays within a_xy (the norm within √2 a_xy)."""

    def __init__(self, limits: Limits = Limits(), pos_ned: Sequence[float] = ZERO3,
                 vel_ned: Sequence[float] = ZERO3, accel_ned: Sequence[float] = ZERO3) -> None:
        self.limits = _check_limits(limits)
        self._axes = (JerkLimited1D(), JerkLimited1D(), JerkLimited1D())
        self.reset(pos_ned, vel_ned, accel_ned)

    def reset(self, pos_ned: Sequence[float], vel_ned: Sequence[float] = ZERO3,
              accel_ned: Sequence[float] = ZERO3) -> None:
        """Restart from this state (NED, m, m/s, m/s²); the target becomes the (limited) current velocity."""
        p, v, a = _vec("pos_ned", pos_ned), _vec("vel_ned", vel_ned), _vec("accel_ned", accel_ned)
        for i, g in enumerate(self._axes):
            g.reset(p[i], v[i], a[i])
        self.set_target(v)
        self.done = False

    def set_target(self, vel_ned: Sequence[float]) -> None:
        """The velocity to reach [m/s, NED], limited as the class docstring says (NaN: ValueError)."""
        n, e, d = _vec("vel_ned", vel_ned)
        lim = self.limits
        h = math.hypot(n, e)
        k = lim.v_xy / h if h > lim.v_xy else 1.0
        self.target: Vec3 = (n * k, e * k, min(max(d, -lim.v_up), lim.v_down))

    def step(self, dt: float) -> TrajectoryPoint:
        """Advance dt [s] (≤ 0: no-op; NaN or ∞: ValueError); done once every axis is at its target with a = 0."""
        gx, gy, gz = self._axes
        tx, ty, tz = self.target
        lim = self.limits
        dx, dy = tx - gx.v, ty - gy.v
        n = math.hypot(dx, dy)
        cx = cy = 1.0
        if n > 1e-9:
            cx, cy = max(abs(dx) / n, abs(gx.a) / lim.a_xy), max(abs(dy) / n, abs(gy.a) / lim.a_xy)
            k = math.hypot(cx, cy)
            k = 1.0 if k < 1.0 else k
            cx, cy = max(cx / k, C_MIN), max(cy / k, C_MIN)
        rx = gx.step_to_velocity(dt, tx, lim.a_xy * cx, lim.j * cx)
        ry = gy.step_to_velocity(dt, ty, lim.a_xy * cy, lim.j * cy)
        rz = gz.step_to_velocity(dt, tz, lim.a_z, lim.j)
        self.done = rx and ry and rz
        return self.point()

    def point(self) -> TrajectoryPoint:
        """The current reference (pos_ned [m], vel_ned [m/s], accel_ned [m/s²], done)."""
        gx, gy, gz = self._axes
        return TrajectoryPoint((gx.x, gy.x, gz.x), (gx.v, gy.v, gz.v), (gx.a, gy.a, gz.a), self.done)


class CircleTrajectory:
    """ORBIT: the circle of radius_m [m] about centre_ned (its D is the orbit's, −height) at the signed tangential
    speed speed_mps [m/s] (> 0 clockwise seen from above, PX4's MAV_CMD_DO_ORBIT), capped at min(v_xy, √(a_xy r))
    so the centripetal v²/r stays ≤ a_xy. The reference is centre + r (cos θ, sin θ, 0), θ [rad] the azimuth from
    north (clockwise: θ grows), with velocity v t̂ and acceleration a_t t̂ − (v²/r) r̂, t̂ = (−sin θ, cos θ, 0); the
    speed ramps from speed0_mps jerk-limited with a_xy and j. done: the speed has reached its command."""

    def __init__(self, centre_ned: Sequence[float], radius_m: float, speed_mps: float, limits: Limits = Limits(),
                 angle_rad: float = 0.0, speed0_mps: float = 0.0) -> None:
        self.centre_ned = _vec("centre_ned", centre_ned)
        self.radius_m = _num("radius_m", radius_m)
        if not self.radius_m >= 1e-3:
            raise ValueError("radius_m must be ≥ 1 mm")
        self.limits = _check_limits(limits)
        self.angle_rad = wrap_pi(_num("angle_rad", angle_rad))
        self._gen = JerkLimited1D(0.0, speed0_mps, 0.0)
        self.set_speed(speed_mps)
        self.done = False

    def set_speed(self, speed_mps: float) -> None:
        """New signed tangential speed [m/s] (capped as the class docstring says; NaN: ValueError)."""
        v, cap = _num("speed_mps", speed_mps), min(self.limits.v_xy, math.sqrt(self.limits.a_xy * self.radius_m))
        self.speed_cmd = max(-cap, min(cap, v))

    @property
    def speed(self) -> float:
        """[m/s] the reference's signed tangential speed."""
        return self._gen.v

    @property
    def yaw_rate(self) -> float:
        """[rad/s] the rate of θ (and of the heading in yaw behaviours 0 and 3): v / r."""
        return self._gen.v / self.radius_m

    def step(self, dt: float) -> TrajectoryPoint:
        """Advance dt [s] (≤ 0: no-op; NaN or ∞: ValueError) and return the reference."""
        g = self._gen
        self.done = g.step_to_velocity(dt, self.speed_cmd, self.limits.a_xy, self.limits.j)
        self.angle_rad = wrap_pi(self.angle_rad + g.x / self.radius_m)
        g.x = 0.0
        return self.point()

    def point(self) -> TrajectoryPoint:
        """The current reference (pos_ned [m], vel_ned [m/s], accel_ned [m/s²], done)."""
        c, r, v, at = self.centre_ned, self.radius_m, self._gen.v, self._gen.a
        cn, sn = math.cos(self.angle_rad), math.sin(self.angle_rad)
        ac = v * v / r
        return TrajectoryPoint((c[0] + r * cn, c[1] + r * sn, c[2]), (-v * sn, v * cn, 0.0),
                               (-at * sn - ac * cn, at * cn - ac * sn, 0.0), self.done)

    def angle_of(self, pos_ned: Sequence[float]) -> float:
        """[rad] azimuth of pos_ned [m] seen from the centre (0 at the centre itself)."""
        p, c = _vec("pos_ned", pos_ned), self.centre_ned
        return math.atan2(p[1] - c[1], p[0] - c[0])

    def approach(self, pos_ned: Sequence[float]) -> Vec3:
        """[m, NED] the entry point on the circle (at the orbit's D) nearest to pos_ned (the north point from the
        centre itself)."""
        th, c, r = self.angle_of(pos_ned), self.centre_ned, self.radius_m
        return (c[0] + r * math.cos(th), c[1] + r * math.sin(th), c[2])

    def yaw(self, behaviour: int = 0, pos_ned: Sequence[float] | None = None) -> float:
        """[rad] heading for ORBIT_YAW_BEHAVIOUR 0 (front to the centre, seen from pos_ned, default the reference
        point) or 3 (front tangent, along the direction of flight); other behaviours raise ValueError."""
        if behaviour == 0:
            if pos_ned is not None:
                p, c = _vec("pos_ned", pos_ned), self.centre_ned
                if math.hypot(c[0] - p[0], c[1] - p[1]) > 1e-6:
                    return math.atan2(c[1] - p[1], c[0] - p[0])
            return wrap_pi(self.angle_rad + math.pi)
        if behaviour == 3:
            v = self._gen.v if self._gen.v != 0.0 else self.speed_cmd
            return wrap_pi(self.angle_rad + (math.pi / 2.0 if v >= 0.0 else -math.pi / 2.0))
        raise ValueError(f"orbit yaw behaviour {behaviour} is not computed here (0 and 3 are)")
