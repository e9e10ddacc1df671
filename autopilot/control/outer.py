"""Outer loops: altitude PD with gravity and tilt feed-forward (docs/model.md §6.3) and the position →
attitude-reference loop with trim-roll feed-forward (docs/model.md §6.2, the paper's eqs. 32–33 corrected:
docs/model.md §8, #11, #15, #22, #23)."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.control.gains import AltitudeGains, PositionGains
from autopilot.core.rotation import clamp_abs as _sat


class AltitudePd:
    """T = m (g + a_up) cos β / max(cos θ cos(φ + β), 0.5), with
    a_up = sat(K_dz e_v + K_iz ∫e_v dt + ḧ_r, ±a_max),  e_v = (K_pz/K_dz)(h_r − h) + ḣ_r − ḣ.

    β = atan(Y/T) is the side-force angle of the allocation at zero moment (φ* = −β), so the upward force
    (T / cos β) cos θ cos(φ + β) is exactly m (g + a_up) when Y/T = tan β. With K_iz = 0 and ḣ_r = ḧ_r = 0 this is
    the paper's PD; a trajectory supplies ḣ_r, ḧ_r as feed-forward, and a NaN h_r drops the position term
    (climb-rate control). The integral (PX4's vertical velocity integral) is held while a_up is saturated, clamped
    to ±a_max, and cleared by :meth:`reset` (on the ground).
    """

    def __init__(self, mass: float, gravity: float, beta: float, gains: AltitudeGains = AltitudeGains()) -> None:
        self._mass, self._g, self._beta, self._cb = mass, gravity, beta, math.cos(beta)
        self._int = 0.0  # [m/s²] K_iz ∫e_v dt
        self.set_gains(gains)

    @property
    def gains(self) -> AltitudeGains:
        return self._gains

    def set_gains(self, gains: AltitudeGains) -> None:
        """New gains, in flight too: the integral carries over (limited). Kept as floats too: compiled, read
        natively every step (the gains dataclass is a Python object)."""
        self._gains = gains
        self._kp_kd, self._kd, self._ki = gains.kp / gains.kd, gains.kd, gains.ki
        self._a_lim = gains.accel_limit_g * self._g
        self._int = _sat(self._int, self._a_lim) if gains.ki > 0.0 else 0.0

    def reset(self) -> None:
        self._int = 0.0

    def update(self, h_ref: float, h: float, h_dot: float, roll: float, pitch: float, h_dot_ref: float = 0.0,
               h_ddot_ref: float = 0.0, dt_s: float = 0.0) -> float:
        """Collective thrust T [N] for altitude reference h_ref [m] (NaN: none), altitude h = −z [m], climb rate ḣ
        [m/s], climb-rate and climb-acceleration feed-forward ḣ_r [m/s], ḧ_r [m/s²], over a step of dt_s [s]."""
        ki = self._ki
        e_v = h_dot_ref - h_dot
        if h_ref == h_ref:  # NaN: climb-rate control
            e_v += self._kp_kd * (h_ref - h)
        raw = self._kd * e_v + self._int + h_ddot_ref
        a_up = _sat(raw, self._a_lim)
        if ki > 0.0 and dt_s > 0.0 and (raw == a_up or (raw > a_up) != (e_v > 0.0)):
            # held while saturated (unless unwinding)
            self._int = _sat(self._int + ki * e_v * dt_s, self._a_lim)
        tilt = max(math.cos(pitch) * math.cos(roll + self._beta), 0.5)
        return self._mass * (self._g + a_up) * self._cb / tilt

    def thrust_for(self, a_up: float, roll: float, pitch: float) -> float:
        """The collective thrust [N] that gives an upward acceleration a_up [m/s²] at this attitude."""
        tilt = max(math.cos(pitch) * math.cos(roll + self._beta), 0.5)
        return self._mass * (self._g + a_up) * self._cb / tilt


class PositionLoop:
    """Horizontal position → velocity (P, limited) → acceleration (PD, + integral, + feed-forward) → (φ_r, θ_r).

    v_d = sat_{|v| <= v_max}(K_pos (p_r − p)) + v_ff, limited to |v_d| <= v_total_max;
    a_c = K_Pv (v_d − v) − K_Dv v̇_f + a_ff + K_Iv ∫(v_d − v) dt   (NED, then rotated into the heading frame),
    (θ_r, φ_r − φ*) = k·(−a_c,x / g, a_c,y / g), k ≤ 1 the largest with hypot(φ_r, θ_r) ≤ tilt_max (the whole
    tilt, ``tilt_whole``: PX4's MPC_TILTMAX_AIR) or hypot(φ_r − φ*, θ_r) ≤ tilt_max (about trim, the paper's).
    v̇_f: backward difference of the NED velocity, first-order low-pass with τ = accel_filter_tau. A NaN position
    reference on an axis makes v_ff that axis's velocity target (velocity control). The paper's law is the case
    v_ff = a_ff = 0, K_Iv = 0. The integral is held while a tilt reference is at its limit (anti-windup) and
    clamped to ±i_limit.
    """

    _int: list[float]  # declared here: set_gains (above reset) reads them
    _acc: list[float]

    def __init__(self, gravity: float, trim_roll: float, gains: PositionGains = PositionGains()) -> None:
        self._g, self._trim_roll = gravity, trim_roll
        self.reset()
        self._take_gains(gains)

    def _take_gains(self, gains: PositionGains) -> None:
        """Keep the gains, and each one as a float attribute: the gains are a plain (picklable) class whose field
        reads are generic lookups in the compiled build, and update() reads them every cycle."""
        self._gains = gains
        self._k_pos, self._v_max, self._v_total_max = gains.k_pos, gains.v_max, gains.v_total_max
        self._tau, self._ki, self._i_lim = gains.accel_filter_tau, gains.ki_vel, gains.i_limit
        self._kp, self._kd, self._tilt_max = gains.kp_vel, gains.kd_vel, gains.tilt_max
        self._tilt_trim = self._trim_roll if gains.tilt_whole else 0.0  # the roll the limit counts in

    @property
    def gains(self) -> PositionGains:
        return self._gains

    def set_gains(self, gains: PositionGains) -> None:
        """New gains, in flight too: the filtered acceleration and the integral carry over (limited)."""
        self._take_gains(gains)
        lim = gains.i_limit
        self._int = [_sat(self._int[0], lim), _sat(self._int[1], lim)]

    @property
    def integral_ned(self) -> tuple[float, float]:
        """[m/s², NED] the velocity-error integral K_Iv ∫(v_d − v) dt: what holds a steady force (wind drag) off."""
        return (self._int[0], self._int[1])

    def reset(self) -> None:
        self._prev_v: tuple[float, float] | None = None
        self._acc = [0.0, 0.0]
        self._int = [0.0, 0.0]  # [m/s²] K_Iv ∫ e_v dt, NED (a wind is fixed in NED, not in the heading frame)
        self.saturated = False

    @property
    def integral_ne(self) -> tuple[float, float]:
        """[m/s²] the integral term (what it holds against: wind, trim errors)."""
        return (self._int[0], self._int[1])

    def update(self, pos_ref_ne: tuple[float, float], pos_ne: tuple[float, float], vel_ne: tuple[float, float],
               yaw: float, dt_s: float, vel_ff_ne: tuple[float, float] = (0.0, 0.0),
               acc_ff_ne: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
        """(φ_r, θ_r) [rad] from the N/E position reference and estimate [m], velocity [m/s], yaw [rad], and the
        velocity and acceleration feed-forward [m/s, m/s²] (NED)."""
        pn = self._k_pos * (pos_ref_ne[0] - pos_ne[0]) if pos_ref_ne[0] == pos_ref_ne[0] else 0.0
        pe = self._k_pos * (pos_ref_ne[1] - pos_ne[1]) if pos_ref_ne[1] == pos_ref_ne[1] else 0.0
        n = math.hypot(pn, pe)
        if n > self._v_max:
            pn, pe = pn * self._v_max / n, pe * self._v_max / n
        vdn, vde = pn + vel_ff_ne[0], pe + vel_ff_ne[1]
        n = math.hypot(vdn, vde)
        if n > self._v_total_max:
            vdn, vde = vdn * self._v_total_max / n, vde * self._v_total_max / n
        if self._prev_v is not None and dt_s > 0.0:
            k = dt_s / (self._tau + dt_s)
            a = self._acc
            a[0] += k * ((vel_ne[0] - self._prev_v[0]) / dt_s - a[0])
            a[1] += k * ((vel_ne[1] - self._prev_v[1]) / dt_s - a[1])
        self._prev_v = vel_ne
        c, s = math.cos(yaw), math.sin(yaw)
        en, ee = vdn - vel_ne[0], vde - vel_ne[1]
        if self._ki > 0.0 and not self.saturated:
            i, lim = self._int, self._i_lim
            i[0] = _sat(i[0] + self._ki * en * dt_s, lim)
            i[1] = _sat(i[1] + self._ki * ee * dt_s, lim)
        fn, fe = acc_ff_ne[0] + self._int[0], acc_ff_ne[1] + self._int[1]
        ex, ey = c * en + s * ee, -s * en + c * ee  # heading frame
        ax, ay = c * self._acc[0] + s * self._acc[1], -s * self._acc[0] + c * self._acc[1]
        acx = self._kp * ex - self._kd * ax + (c * fn + s * fe)
        acy = self._kp * ey - self._kd * ay + (-s * fn + c * fe)
        rx, ry = -acx / self._g, acy / self._g
        # MPC_TILTMAX_AIR limits the whole tilt (PX4: the thrust vector's angle from vertical), trim included: the
        # demand about trim is scaled back, its direction kept, until hypot(roll, pitch) is the limit (the paper's
        # law: until hypot(roll − trim, pitch) is). Per axis, a demand saturating both reached ~62°, and a limit
        # about trim let the tilt reach the limit plus the trim roll (52° in MAVSDK's follow-me example, 57°
        # flown): both came near FD_FAIL_ANGLE (60°).
        k = self.tilt_scale(rx, ry)
        self.saturated = k < 1.0
        if self.saturated:
            rx, ry = rx * k, ry * k
        return (ry + self._trim_roll, rx)

    def tilt_scale(self, rx: float, ry: float) -> float:
        """The largest k in [0, 1] [-] with hypot(k·ry + t, k·rx) ≤ tilt_max: how far a tilt demand (pitch rx,
        roll ry about trim [rad]) may go, t the trim roll with ``tilt_whole`` (else 0); 0 when the trim alone is at
        the limit (MPC_TILTMAX_AIR ≥ 20°, the trim roll about 7.5°: not in practice)."""
        r2 = rx * rx + ry * ry
        t, lim = self._tilt_trim, self._tilt_max
        if (ry + t) * (ry + t) + rx * rx <= lim * lim or r2 == 0.0:
            return 1.0
        # (k·ry + t)² + (k·rx)² = lim²: the positive root (real and ≥ 0 while |t| ≤ lim)
        b = ry * t
        disc = b * b - r2 * (t * t - lim * lim)
        if t * t >= lim * lim or disc < 0.0:
            return 0.0
        return min(1.0, (-b + math.sqrt(disc)) / r2)
