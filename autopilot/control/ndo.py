"""Nonlinear disturbance observer in W.-H. Chen's (2004) standard form (docs/model.md §6.6; the paper's
eqs. 21–29 once corrected, docs/model.md §8, #16–#20).

For ẋ1 = x2, ẋ2 = f(x) + g(x) u + d choose p(x) = L x2, L = diag(ℓ) > 0::

    ż = −L z − L (L x2 + f(x) + g(x) u),    d̂ = z + L x2,    z(0) = −L x2(0)  (so d̂(0) = 0)

Stability: differentiating, d̂̇ = L (d − d̂), so the error e = d − d̂ obeys ė = −L e + ḋ. For constant d,
e → 0 exponentially at rate min ℓ_i. With V = ½ eᵀe, V̇ <= −λ_min(L)|e|² + |e||ḋ|, hence
|e(t)| <= |e(0)| e^(−λ t) + sup|ḋ| / λ: the observer is input-to-state stable with respect to ḋ. With the exact
inversion u = g⁻¹(v − f − d̂) the attitude loop becomes η̈ = v + e, a Hurwitz loop driven by a decaying or
bounded input; the cascade is ISS (valid for |θ| < 90° and no actuator saturation: a regional result).

Feed ``u`` = the achieved (post-saturation) commanded moment of the same step. Discretised by forward Euler.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from autopilot.control.gains import NdoGains

Vec3 = tuple[float, float, float]


class DisturbanceObserver:
    """Three-axis NDO on the Euler-angle dynamics; d̂ is in rad/s² (the η̈ channel)."""

    __slots__ = ("gains", "_l", "_z", "_initialised", "_x2")

    def __init__(self, gains: NdoGains) -> None:
        self.gains = gains
        self._l: Vec3 = gains.l  # [rad/s] L's diagonal, read every step (a fixed-length tuple: unboxed)
        self._z: Vec3 = (0.0, 0.0, 0.0)
        self._initialised = False
        self._x2: Vec3 = (0.0, 0.0, 0.0)  # [rad/s] the last η̇ seen

    def reset(self) -> None:
        self._z = (0.0, 0.0, 0.0)
        self._initialised = False

    def set_gains(self, gains: NdoGains) -> None:
        """Change L in flight without a jump in d̂: z is re-based so that d̂ = z + L_new x2 keeps its value at the
        last η̇ (a rebuilt observer would restart from d̂ = 0, the loop would lose its disturbance rejection)."""
        if self._initialised:
            lo, ln, x2, z = self._l, gains.l, self._x2, self._z
            self._z = (z[0] + (lo[0] - ln[0]) * x2[0], z[1] + (lo[1] - ln[1]) * x2[1],
                       z[2] + (lo[2] - ln[2]) * x2[2])
        self.gains = gains
        self._l = gains.l

    def estimate(self, x2: Vec3) -> Vec3:
        """d̂ = z + L x2 [rad/s²] for the current Euler rates x2 = η̇ [rad/s]."""
        l = self._l
        self._x2 = x2
        if not self._initialised:  # z(0) = −L x2(0): start from d̂ = 0
            self._z = (-l[0] * x2[0], -l[1] * x2[1], -l[2] * x2[2])
            self._initialised = True
        z = self._z
        return (z[0] + l[0] * x2[0], z[1] + l[1] * x2[1], z[2] + l[2] * x2[2])

    def update(self, x2: Vec3, f: Vec3, gu: Vec3, dt_s: float) -> None:
        """Advance z by dt_s [s] given x2 = η̇ [rad/s], f [rad/s²] and g(x)u [rad/s²] of the applied moment."""
        if not self._initialised:
            self.estimate(x2)
        l0, l1, l2 = self._l
        z0, z1, z2 = self._z
        self._z = (z0 + dt_s * (-l0 * z0 - l0 * (l0 * x2[0] + f[0] + gu[0])),
                   z1 + dt_s * (-l1 * z1 - l1 * (l1 * x2[1] + f[1] + gu[1])),
                   z2 + dt_s * (-l2 * z2 - l2 * (l2 * x2[2] + f[2] + gu[2])))
