"""Outer loops: altitude PD with gravity and tilt feed-forward (docs/model.md §6.3) and the position →
attitude-reference loop with trim-roll feed-forward (docs/model.md §6.2, the paper's eqs. 32–33 corrected:
docs/model.md §8, #11, #15, #22, #23)."""
from __future__ import annotations

import math

from autopilot.control.gains import AltitudeGains, PositionGains
from autopilot.core.rotation import clamp_abs as _sat


class AltitudePd:
    """T = m (g + a_up) cos β / max(cos θ cos(φ + β), 0.5),  a_up = sat(K_pz (h_r − h) − K_dz ḣ, ±a_max).

    β = atan(Y/T) is the side-force angle of the allocation at zero moment (φ* = −β), so the upward force
    (T / cos β) cos θ cos(φ + β) is exactly m (g + a_up) when Y/T = tan β.
    """

    def __init__(self, mass: float, gravity: float, beta: float, gains: AltitudeGains = AltitudeGains()) -> None:
        self._mass, self._g, self._beta, self._cb = mass, gravity, beta, math.cos(beta)
        self.set_gains(gains)

    def set_gains(self, gains: AltitudeGains) -> None:
        """New gains (the law is static: nothing to carry over)."""
        self.gains = gains
        self._a_lim = gains.accel_limit_g * self._g

    def update(self, h_ref: float, h: float, h_dot: float, roll: float, pitch: float) -> float:
        """Collective thrust T [N] for altitude reference h_ref [m], altitude h = −z [m], climb rate ḣ [m/s]."""
        g = self.gains
        a_up = _sat(g.kp * (h_ref - h) - g.kd * h_dot, self._a_lim)
        tilt = max(math.cos(pitch) * math.cos(roll + self._beta), 0.5)
        return self._mass * (self._g + a_up) * self._cb / tilt


class PositionLoop:
    """Horizontal position → velocity (P, limited) → acceleration (PD) → (φ_r, θ_r).

    v_d = sat_{|v| <= v_max}(K_pos (p_r − p)),  e_v^h = R_ψᵀ (v_d − v),  a^h = R_ψᵀ v̇_f,
    a_c = K_Pv e_v^h − K_Dv a^h,  θ_r = sat(−a_c,x / g),  φ_r = sat(a_c,y / g) + φ*.
    v̇_f: backward difference of the NED velocity, first-order low-pass with τ = accel_filter_tau. No integral.
    """

    def __init__(self, gravity: float, trim_roll: float, gains: PositionGains = PositionGains()) -> None:
        self.gains = gains
        self._g, self._trim_roll = gravity, trim_roll
        self.reset()

    def set_gains(self, gains: PositionGains) -> None:
        """New gains, in flight too: the filtered acceleration carries over."""
        self.gains = gains

    def reset(self) -> None:
        self._prev_v: tuple[float, float] | None = None
        self._acc = [0.0, 0.0]

    def update(self, pos_ref_ne: tuple[float, float], pos_ne: tuple[float, float], vel_ne: tuple[float, float],
               yaw: float, dt_s: float, vel_ff_ne: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
        """(φ_r, θ_r) [rad] from the N/E position reference and estimate [m], velocity [m/s], yaw [rad]."""
        g = self.gains
        vdn = g.k_pos * (pos_ref_ne[0] - pos_ne[0]) + vel_ff_ne[0]
        vde = g.k_pos * (pos_ref_ne[1] - pos_ne[1]) + vel_ff_ne[1]
        n = math.hypot(vdn, vde)
        if n > g.v_max:
            vdn, vde = vdn * g.v_max / n, vde * g.v_max / n
        if self._prev_v is not None and dt_s > 0.0:
            k = dt_s / (g.accel_filter_tau + dt_s)
            a = self._acc
            a[0] += k * ((vel_ne[0] - self._prev_v[0]) / dt_s - a[0])
            a[1] += k * ((vel_ne[1] - self._prev_v[1]) / dt_s - a[1])
        self._prev_v = vel_ne
        c, s = math.cos(yaw), math.sin(yaw)
        en, ee = vdn - vel_ne[0], vde - vel_ne[1]
        ex, ey = c * en + s * ee, -s * en + c * ee  # heading frame
        ax, ay = c * self._acc[0] + s * self._acc[1], -s * self._acc[0] + c * self._acc[1]
        acx = g.kp_vel * ex - g.kd_vel * ax
        acy = g.kp_vel * ey - g.kd_vel * ay
        return (_sat(acy / self._g, g.tilt_max) + self._trim_roll, _sat(-acx / self._g, g.tilt_max))
