"""Controller gains as frozen dataclasses, with the pole-placement formulas and their stability bounds.

A gain set that the formulas say is unstable is refused with :class:`GainError` naming the parameter and bound.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass

from mypy_extensions import mypyc_attr


class GainError(ValueError):
    """A gain outside its stability bound; the message names the parameter and the bound."""


def _require(cond: bool, msg: str) -> None:
    if not cond:
        raise GainError(msg)


def _finite(name: str, v: float) -> None:
    _require(isinstance(v, (int, float)) and math.isfinite(v), f"{name} = {v} must be a finite number")


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class PidGains:
    """Attitude PID on the nominal loop η̈ = v (docs/model.md §6.5, corrected eq. 20).

    v = K_P e + K_I ∫e − K_D η̇ has characteristic polynomial s³ + K_D s² + K_P s + K_I, matched to
    (s² + 2ζω_n s + ω_n²)(s + p_I): K_D = 2ζω_n + p_I, K_P = ω_n² + 2ζω_n p_I, K_I = ω_n² p_I.

    From the reference the loop is (K_P s + K_I) / (that polynomial): a zero at −K_I/K_P, slower than every
    pole (−1.2 rad/s for the defaults), which makes a 30° step overshoot by about 40 %. ``ref_filter`` (the
    vehicle's default, ATT_REF_2DOF) shapes the reference by F(s) = (b K_P s + K_I)/(K_P s + K_I) with
    b = ω_n²/K_P, which places that zero on the integral pole and leaves exactly ω_n²/(s² + 2ζω_n s + ω_n²) from
    reference to attitude; the disturbance response and the stability margins are the PID's own
    (docs/model.md §6.5). The paper's law is ``ref_filter = False``.
    """

    omega_n: float = 6.0  # [rad/s] natural frequency of the dominant pair (≈ motor bandwidth / 5)
    zeta: float = 1.0  # [-] damping ratio
    p_i: float = 2.0  # [rad/s] integral pole
    i_limit: float = 40.0  # [rad/s²] |K_I ∫e| clamp (anti-windup)
    ref_filter: bool = False  # two-degree-of-freedom reference shaping (above); False is the paper's PID on e

    def __post_init__(self) -> None:
        for name in ("omega_n", "zeta", "p_i", "i_limit"):
            _finite(name, getattr(self, name))
        _require(self.omega_n > 0.0, f"omega_n = {self.omega_n} rad/s must be > 0 (a pole in the right half-plane)")
        _require(self.zeta > 0.0, f"zeta = {self.zeta} must be > 0 (ζ <= 0 is undamped or unstable)")
        _require(self.p_i >= 0.0, f"p_i = {self.p_i} rad/s must be >= 0 (a negative integral pole is unstable)")
        _require(self.i_limit >= 0.0, f"i_limit = {self.i_limit} rad/s² must be >= 0")

    @property
    def kp(self) -> float:
        """K_P [1/s²]."""
        return self.omega_n ** 2 + 2.0 * self.zeta * self.omega_n * self.p_i

    @property
    def ki(self) -> float:
        """K_I [1/s³]."""
        return self.omega_n ** 2 * self.p_i

    @property
    def kd(self) -> float:
        """K_D [1/s]."""
        return 2.0 * self.zeta * self.omega_n + self.p_i

    @property
    def ref_weight(self) -> float:
        """b = ω_n² / K_P of the reference filter (1 without it or without an integral)."""
        return self.omega_n ** 2 / self.kp if self.ref_filter and self.ki > 0.0 else 1.0

    @property
    def ref_tau_s(self) -> float:
        """[s] time constant K_P / K_I of the reference filter's low-pass part."""
        return self.kp / self.ki if self.ki > 0.0 else 0.0


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class NdoGains:
    """Nonlinear disturbance observer gain L = diag(ℓ_φ, ℓ_θ, ℓ_ψ) [rad/s] (docs/model.md §6.6, Chen
    2004).

    Gain rule: L > 0; L >= 3 ω_n so the observer is faster than the loop it serves; L τ_m <= 1 so the
    observer–actuator poles τ_m s² + s + L keep ζ_a = 1/(2√(L τ_m)) >= 0.5.
    """

    l_roll: float = 25.0
    l_pitch: float = 25.0
    l_yaw: float = 25.0

    def __post_init__(self) -> None:
        for name in ("l_roll", "l_pitch", "l_yaw"):
            _finite(name, getattr(self, name))
            _require(getattr(self, name) > 0.0, f"{name} = {getattr(self, name)} rad/s must be > 0")

    @property
    def l(self) -> tuple[float, float, float]:
        return (self.l_roll, self.l_pitch, self.l_yaw)

    def check_rule(self, omega_n: float, tau_motor: float) -> None:
        """Refuse an observer gain that breaks the rule of docs/model.md §6.6 for a loop of ω_n [rad/s] and
        motor lag τ_m [s]."""
        for name, v in zip(("l_roll", "l_pitch", "l_yaw"), self.l):
            _require(v >= 3.0 * omega_n,
                     f"{name} = {v} rad/s must be >= 3 * omega_n = {3.0 * omega_n} rad/s (observer faster than loop)")
            _require(v * tau_motor <= 1.0 + 1e-12,
                     f"{name} = {v} rad/s must be <= 1 / tau_motor = {1.0 / tau_motor:.4g} rad/s (zeta_a >= 0.5)")


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class BksGains:
    """Backstepping on η (docs/model.md §6.7 b): V̇ = −c1|e1|² − c2|e2|² + e2ᵀ(d − d̂); c1 = 5, c2 = 7 give
    (s + 6)²."""

    c1: float = 5.0  # [1/s]
    c2: float = 7.0  # [1/s]

    def __post_init__(self) -> None:
        for name in ("c1", "c2"):
            _finite(name, getattr(self, name))
            _require(getattr(self, name) > 0.0, f"{name} = {getattr(self, name)} must be > 0 (V̇ < 0 needs it)")


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class CascadeGains:
    """PX4-style quaternion P attitude → PI rate (docs/model.md §6.7 c): poles −6.85 ± 5.50j and −1.29 with
    the defaults."""

    k_att: float = 5.0  # [1/s] attitude P
    k_rate: float = 15.0  # [1/s] rate P (on angular acceleration per rad/s)
    ki_rate: float = 20.0  # [1/s²] rate I
    i_limit: float = 40.0  # [rad/s²] integrator clamp

    def __post_init__(self) -> None:
        for name in ("k_att", "k_rate", "ki_rate", "i_limit"):
            _finite(name, getattr(self, name))
        _require(self.k_att > 0.0, f"k_att = {self.k_att} must be > 0")
        _require(self.k_rate > 0.0, f"k_rate = {self.k_rate} must be > 0")
        _require(self.ki_rate >= 0.0, f"ki_rate = {self.ki_rate} must be >= 0")
        # Small-angle loop: s³ + Kω s² + (Kω Ka + Kiω) s + Kiω Ka; Routh-Hurwitz needs Kω(Kω Ka + Kiω) > Kiω Ka.
        _require(self.k_rate * (self.k_rate * self.k_att + self.ki_rate) > self.ki_rate * self.k_att,
                 "k_rate, k_att, ki_rate violate the Routh-Hurwitz bound k_rate*(k_rate*k_att + ki_rate) > ki_rate*k_att")
        _require(self.i_limit >= 0.0, f"i_limit = {self.i_limit} must be >= 0")


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class AltitudeGains:
    """Altitude loop (docs/model.md §6.3): a_up = K_dz (ḣ_sp − ḣ) + K_iz ∫(ḣ_sp − ḣ) dt + ḧ_r with the climb-rate
    setpoint ḣ_sp = (K_pz/K_dz)(h_r − h) + ḣ_r. With K_iz = 0 this is the paper's PD a_up = K_pz (h_r − h) − K_dz ḣ,
    poles (s + 2)² for the defaults; K_pz/K_dz = 1 /s, K_dz = 4 /s and K_iz = 2 /s² are PX4's MPC_Z_P,
    MPC_Z_VEL_P_ACC and MPC_Z_VEL_I_ACC, so the vehicle's vertical loop is PX4's."""

    kp: float = 4.0  # [1/s²]
    kd: float = 4.0  # [1/s]
    accel_limit_g: float = 0.5  # |a_up| <= accel_limit_g * g
    ki: float = 0.0  # [1/s²] climb-rate error integral (MPC_Z_VEL_I_ACC; 0 = the paper's PD)

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "accel_limit_g", "ki"):
            _finite(name, getattr(self, name))
        for name in ("kp", "kd", "accel_limit_g"):
            _require(getattr(self, name) > 0.0, f"{name} = {getattr(self, name)} must be > 0 (s² + kd s + kp Hurwitz)")
        _require(self.ki >= 0.0, f"ki = {self.ki} must be >= 0")
        # s³ + K_dz s² + (K_pz + K_iz) s + K_iz K_pz / K_dz is Hurwitz iff K_dz (K_pz + K_iz) > K_iz K_pz / K_dz
        _require(self.kd * (self.kp + self.ki) > self.ki * self.kp / self.kd,
                 f"ki = {self.ki} with kp = {self.kp}, kd = {self.kd} makes the altitude loop unstable")


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class PositionGains:
    """Position → velocity → attitude reference (docs/model.md §6.2, corrected eqs. 32–33), with the trajectory
    feed-forward and the velocity integral of the navigation modes (both off in the paper's scenario)."""

    k_pos: float = 1.0  # [1/s] position error → velocity demand
    v_max: float = 2.0  # [m/s] limit on the position-error part of the velocity demand
    kp_vel: float = 2.5  # [1/s] velocity error → acceleration
    kd_vel: float = 0.2  # [-] acceleration feedback (damping)
    tilt_max: float = math.radians(20.0)  # [rad] roll/pitch reference limit about trim (see tilt_whole)
    accel_filter_tau: float = 0.02  # [s] low-pass on the differentiated velocity
    v_total_max: float = 12.0  # [m/s] limit on the whole horizontal velocity demand (feed-forward included)
    ki_vel: float = 0.0  # [1/s²] velocity-error integral → acceleration (a steady wind leaves no offset)
    i_limit: float = 3.0  # [m/s²] |integral term| clamp
    # True: tilt_max bounds the whole tilt, trim roll included (PX4's MPC_TILTMAX_AIR, the thrust vector's angle);
    # False: the demand about trim (the paper's law, eq. 33)
    tilt_whole: bool = False

    def __post_init__(self) -> None:
        for name in ("k_pos", "v_max", "kp_vel", "kd_vel", "tilt_max", "accel_filter_tau", "v_total_max", "ki_vel",
                     "i_limit"):
            _finite(name, getattr(self, name))
        _require(self.k_pos >= 0.0, f"k_pos = {self.k_pos} must be >= 0")
        _require(self.v_max > 0.0, f"v_max = {self.v_max} must be > 0")
        _require(self.kp_vel > 0.0, f"kp_vel = {self.kp_vel} must be > 0")
        _require(self.kd_vel >= 0.0, f"kd_vel = {self.kd_vel} must be >= 0 (a negative sign is anti-damping)")
        _require(0.0 < self.tilt_max < math.pi / 2, f"tilt_max = {self.tilt_max} must be in (0, pi/2) rad")
        _require(self.accel_filter_tau > 0.0, f"accel_filter_tau = {self.accel_filter_tau} must be > 0")
        _require(self.v_total_max > 0.0, f"v_total_max = {self.v_total_max} must be > 0")
        _require(self.ki_vel >= 0.0, f"ki_vel = {self.ki_vel} must be >= 0")
        # With a fast attitude response the velocity loop per axis is (1 + kd) s² + kp s + ki: its damping
        # ζ = kp / (2 √((1 + kd) ki)) stays >= 0.5 while ki <= kp² / (1 + kd)
        ki_max = self.kp_vel ** 2 / (1.0 + self.kd_vel)
        _require(self.ki_vel <= ki_max, f"ki_vel = {self.ki_vel} must be <= kp_vel² / (1 + kd_vel) = {ki_max:.3g} "
                                        "(velocity-loop damping >= 0.5)")
        _require(self.i_limit >= 0.0, f"i_limit = {self.i_limit} must be >= 0")
