"""Exact Euler-form attitude design model (docs/model.md §6.4, the corrected eq. 14 / 17).

With η = (φ, θ, ψ) (ZYX), x1 = η and x2 = η̇ = E(η) ω::

    η̈ = f(x) + g(x) M + d,   f = Ė(η, η̇) ω − E J⁻¹ (ω × J ω),   g = E J⁻¹

Near hover f ≈ ((I_y − I_z)/I_x q r, …) and g ≈ diag(1/I_x, 1/I_y, 1/I_z), the paper's form once corrected
(docs/model.md §8, #8, #9). Valid for |θ| < 90° (E invertible). Plain floats: this runs every control step.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

Vec3 = tuple[float, float, float]


class EulerModel:
    """f(x), g(x) and g⁻¹ of the attitude design model at one state, for inertia J = diag(ixx, iyy, izz)."""

    __slots__ = ("ixx", "iyy", "izz", "eta_dot", "f", "_sf", "_cf", "_st", "_ct")

    def __init__(self, ixx: float, iyy: float, izz: float) -> None:
        self.ixx, self.iyy, self.izz = ixx, iyy, izz
        self.eta_dot: Vec3 = (0.0, 0.0, 0.0)
        self.f: Vec3 = (0.0, 0.0, 0.0)
        self._sf = self._st = 0.0
        self._cf = self._ct = 1.0

    def evaluate(self, eta: Vec3, omega_frd: Vec3) -> None:
        """Compute η̇ = E ω [rad/s] and f [rad/s²] at attitude eta [rad] and body rate omega_frd [rad/s]."""
        phi, theta = eta[0], eta[1]
        p, q, r = omega_frd
        sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
        self._sf, self._cf, self._st, self._ct = sf, cf, st, ct
        tt, sec = st / ct, 1.0 / ct
        # η̇ = E ω
        qs_rc = sf * q + cf * r
        phid = p + tt * qs_rc
        thed = cf * q - sf * r
        psid = sec * qs_rc
        self.eta_dot = (phid, thed, psid)
        # Ė ω: derivative of E's entries times ω
        sec2 = sec * sec
        d12 = phid * cf * tt + sf * thed * sec2
        d13 = -phid * sf * tt + cf * thed * sec2
        d22, d23 = -sf * phid, -cf * phid
        d32 = phid * cf * sec + sf * st * thed * sec2
        d33 = -phid * sf * sec + cf * st * thed * sec2
        edw = (d12 * q + d13 * r, d22 * q + d23 * r, d32 * q + d33 * r)
        # E J⁻¹ (ω × J ω)
        ix, iy, iz = self.ixx, self.iyy, self.izz
        gx = ((iz - iy) * q * r) / ix
        gy = ((ix - iz) * p * r) / iy
        gz = ((iy - ix) * p * q) / iz
        egq = sf * gy + cf * gz
        self.f = (edw[0] - (gx + tt * egq), edw[1] - (cf * gy - sf * gz), edw[2] - sec * egq)

    def g_times(self, m: Vec3) -> Vec3:
        """g(x) M = E J⁻¹ M [rad/s²] for a body moment M [N m, FRD] at the last evaluated state."""
        sf, cf, st, ct = self._sf, self._cf, self._st, self._ct
        ax, ay, az = m[0] / self.ixx, m[1] / self.iyy, m[2] / self.izz
        yz = sf * ay + cf * az
        return (ax + st / ct * yz, cf * ay - sf * az, yz / ct)

    def g_inverse_times(self, a: Vec3) -> Vec3:
        """g(x)⁻¹ a = J E⁻¹ a [N m, FRD] for an Euler acceleration a [rad/s²] at the last evaluated state."""
        sf, cf, st, ct = self._sf, self._cf, self._st, self._ct
        wx = a[0] - st * a[2]
        wy = cf * a[1] + sf * ct * a[2]
        wz = -sf * a[1] + cf * ct * a[2]
        return (self.ixx * wx, self.iyy * wy, self.izz * wz)
