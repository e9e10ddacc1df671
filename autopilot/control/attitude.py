"""Attitude controllers sharing one interface, selected by name (docs/model.md §6.4–§6.7).

* ``ndo_pid``: the paper's hybrid law: PID (pole placement, derivative on measurement, anti-windup) plus the
  NDO, through the exact model inversion M = g⁻¹(v − f − d̂) (corrected eqs. 20 and 30).
* ``pid``: the same with d̂ ≡ 0 (the NDO is the only difference).
* ``ndo_bks``: backstepping on η with the same NDO (docs/model.md §6.7 b).
* ``cascade``: PX4-style quaternion P attitude → PI body rate, no NDO, no inversion (docs/model.md §6.7 c).

They are registered, with their parameter-table index and the gains they read, in ``autopilot.control.registry``
(the one place that lists them; autopilot/control/README.md says how to add one).

Each step: ``moment = ctrl.update(eta_ref, q, eta, omega_frd, dt_s)``, then after allocation
``ctrl.feedback(achieved_moment, saturated, dt_s)`` feeds the NDO the achieved moment and freezes integrators on
saturation. Non-finite inputs never reach the output: the controller holds its last output and counts a fault.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.control.attitude_model import EulerModel
from autopilot.control.gains import BksGains, CascadeGains, NdoGains, PidGains
from autopilot.control.model import VehicleModel
from autopilot.control.ndo import DisturbanceObserver
from autopilot.core.rotation import Quat, Vec3, clamp_abs, finite, quat_from_euler, wrap_pi

ZERO: Vec3 = (0.0, 0.0, 0.0)


def _integrate3(i: Vec3, e: Vec3, dt_s: float, lim: float) -> Vec3:
    """The integral i + e dt_s per axis, each held to [−lim, lim]."""
    return (clamp_abs(i[0] + e[0] * dt_s, lim), clamp_abs(i[1] + e[1] * dt_s, lim),
            clamp_abs(i[2] + e[2] * dt_s, lim))


def _clamp3(v: Vec3, lim: float) -> Vec3:
    """v per axis held to [−lim, lim] (an integral under a new limit)."""
    return (clamp_abs(v[0], lim), clamp_abs(v[1], lim), clamp_abs(v[2], lim))


def _finite3(v: Vec3) -> bool:
    """True when every component is finite: NaN and ±inf survive a sum (inf − inf is NaN); only a sum of
    finite values near 1e308 could overflow, and refusing that is the safe side."""
    return finite(v[0] + v[1] + v[2])


class AttitudeController:
    """Base: input guard, model evaluation, NDO bookkeeping. Subclasses implement ``_law``."""

    name = "base"

    def __init__(self, model: VehicleModel, ndo: NdoGains | None = None) -> None:
        self.model = model
        self.euler = EulerModel(model.ixx, model.iyy, model.izz)
        self.ndo = DisturbanceObserver(ndo) if ndo is not None else None
        self.d_hat: Vec3 = ZERO  # [rad/s²] disturbance estimate in the η̈ channel
        self.last_moment: Vec3 = ZERO  # [N m] last safe output, FRD
        self.faults = 0  # steps refused for non-finite input
        self._yaw_rate_ref = 0.0  # [rad/s] ψ̇_r of the current step
        self._direct_tilt = False  # roll/pitch references of the current step are a pilot's or offboard's
        self._valid = False  # the current step's inputs and output were finite (feedback runs only then)

    def reset(self) -> None:
        if self.ndo is not None:
            self.ndo.reset()
        self.d_hat = ZERO
        self.last_moment = ZERO
        self._reset_law()

    def _reset_law(self) -> None:
        pass

    def update(self, eta_ref: Vec3, q: Quat, eta: Vec3, omega_frd: Vec3, dt_s: float, yaw_rate_ref: float = 0.0,
               direct_tilt: bool = False) -> Vec3:
        """Body moment demand [N m, FRD] for reference eta_ref [rad] (and a heading-rate feed-forward ψ̇_r [rad/s],
        0 in the paper) from attitude q / eta and rate omega_frd. ``direct_tilt``: roll and pitch come straight
        from a pilot or an offboard attitude setpoint (steps), not from the position loop (NdoPid shapes them)."""
        if not (finite(eta_ref[0] + eta_ref[1] + eta_ref[2] + q[0] + q[1] + q[2] + q[3] + eta[0] + eta[1]
                       + eta[2] + omega_frd[0] + omega_frd[1] + omega_frd[2] + dt_s + yaw_rate_ref)
                and dt_s > 0.0):
            self.faults += 1
            self._valid = False
            return self.last_moment
        self._valid = True
        self._yaw_rate_ref = yaw_rate_ref
        self._direct_tilt = direct_tilt
        em = self.euler
        em.evaluate(eta, omega_frd)
        if self.ndo is not None:
            self.d_hat = self.ndo.estimate(em.eta_dot)
        m = self._law(eta_ref, q, eta, omega_frd, dt_s)
        if not _finite3(m):
            self.faults += 1
            self._valid = False
            return self.last_moment
        self.last_moment = m
        return m

    def _law(self, eta_ref: Vec3, q: Quat, eta: Vec3, omega_frd: Vec3, dt_s: float) -> Vec3:
        raise NotImplementedError

    def set_observer_gains(self, ndo: NdoGains) -> None:
        """New observer gains in flight: the estimate d̂ carries over (no jump, no re-initialisation)."""
        if self.ndo is not None:
            self.ndo.set_gains(ndo)

    def _invert(self, v: Vec3) -> Vec3:
        """M = g⁻¹ (v − f − d̂) (corrected eq. 30)."""
        f, d = self.euler.f, self.d_hat
        return self.euler.g_inverse_times((v[0] - f[0] - d[0], v[1] - f[1] - d[1], v[2] - f[2] - d[2]))

    def feedback(self, achieved_moment_frd: Vec3, saturated: bool, dt_s: float) -> None:
        """After allocation: feed the NDO the achieved moment [N m] and run integrators unless saturated."""
        if not self._valid:
            return
        if self.ndo is not None:
            em = self.euler
            self.ndo.update(em.eta_dot, em.f, em.g_times(achieved_moment_frd), dt_s)
        if not saturated:
            self._integrate(dt_s)

    def _integrate(self, dt_s: float) -> None:
        pass


class NdoPid(AttitudeController):
    """v = K_P e + K_I ∫e − K_D η̇ (e = η_r − η, ψ wrapped), M = g⁻¹(v − f − d̂); with ``ref_filter`` e is taken
    from the shaped reference b η_r + (1 − b) η_f, η̇_f = ψ̇_r ẑ + (η_r − η_f)/τ (PidGains: no overshoot) for the
    heading always and for roll and pitch when they are direct (a pilot's or an offboard attitude): the position
    loop was designed around the unshaped attitude loop, whose faster initial response it relies on."""

    name = "ndo_pid"

    def __init__(self, model: VehicleModel, pid: PidGains = PidGains(), ndo: NdoGains | None = NdoGains()) -> None:
        if ndo is not None:
            ndo.check_rule(pid.omega_n, model.tau_motor)
        super().__init__(model, ndo)
        self._int: Vec3 = ZERO  # [rad s] ∫e
        self._err: Vec3 = ZERO
        self._ref_f: Vec3 = ZERO  # [rad] low-pass part of the shaped reference (once _ref_on)
        self._ref_on = False
        self.set_gains(pid)

    def set_gains(self, pid: PidGains) -> None:
        """New PID gains, in flight too: the integral state carries over (limited to the new clamp)."""
        self.gains = pid
        self._kp, self._ki, self._kd = pid.kp, pid.ki, pid.kd
        self._b, self._tau = pid.ref_weight, pid.ref_tau_s
        self._i_lim = pid.i_limit / pid.ki if pid.ki > 0.0 else 0.0  # limit on ∫e itself
        self._int = _clamp3(self._int, self._i_lim)

    def _reset_law(self) -> None:
        self._int = ZERO
        self._err = ZERO
        self._ref_f = ZERO
        self._ref_on = False

    def _error(self, eta_ref: Vec3, eta: Vec3, dt_s: float) -> Vec3:
        """η_r − η (ψ wrapped), or from the shaped reference when the gains ask for it."""
        e = (eta_ref[0] - eta[0], eta_ref[1] - eta[1], wrap_pi(eta_ref[2] - eta[2]))
        b = self._b
        if b >= 1.0:
            return e
        if not self._ref_on:
            self._ref_f, self._ref_on = eta_ref, True
        f0, f1, f2 = self._ref_f
        a = min(dt_s / self._tau, 1.0)
        f0 += (eta_ref[0] - f0) * a
        f1 += (eta_ref[1] - f1) * a
        f2 = wrap_pi(f2 + self._yaw_rate_ref * dt_s + wrap_pi(eta_ref[2] - f2) * a)
        self._ref_f = (f0, f1, f2)
        ef = (f0 - eta[0], f1 - eta[1], wrap_pi(f2 - eta[2]))
        bt = b if self._direct_tilt else 1.0
        return (bt * e[0] + (1.0 - bt) * ef[0], bt * e[1] + (1.0 - bt) * ef[1], b * e[2] + (1.0 - b) * ef[2])

    def _law(self, eta_ref: Vec3, q: Quat, eta: Vec3, omega_frd: Vec3, dt_s: float) -> Vec3:
        e = self._error(eta_ref, eta, dt_s)
        self._err = e
        kp, ki, kd = self._kp, self._ki, self._kd
        i, ed = self._int, self.euler.eta_dot
        v = (kp * e[0] + ki * i[0] - kd * ed[0], kp * e[1] + ki * i[1] - kd * ed[1],
             kp * e[2] + ki * i[2] - kd * (ed[2] - self._yaw_rate_ref))
        return self._invert(v)

    def _integrate(self, dt_s: float) -> None:
        self._int = _integrate3(self._int, self._err, dt_s, self._i_lim)


class Pid(NdoPid):
    """NDO-PID without the observer (d̂ ≡ 0): baseline (a)."""

    name = "pid"

    def __init__(self, model: VehicleModel, pid: PidGains = PidGains()) -> None:
        super().__init__(model, pid, ndo=None)


class NdoBks(AttitudeController):
    """Backstepping: e1 = η − η_r, ν1 = −c1 e1, e2 = η̇ − ν1, M = g⁻¹(ν̇1 − e1 − c2 e2 − f − d̂)."""

    name = "ndo_bks"

    def __init__(self, model: VehicleModel, bks: BksGains = BksGains(), ndo: NdoGains = NdoGains(),
                 omega_n_equiv: float = 6.0) -> None:
        ndo.check_rule(omega_n_equiv, model.tau_motor)
        super().__init__(model, ndo)
        self.gains = bks

    def set_gains(self, bks: BksGains) -> None:
        """New backstepping gains (the law is static: nothing to carry over but the observer)."""
        self.gains = bks

    def _law(self, eta_ref: Vec3, q: Quat, eta: Vec3, omega_frd: Vec3, dt_s: float) -> Vec3:
        c1, c2 = self.gains.c1, self.gains.c2
        ed = self.euler.eta_dot
        ed = (ed[0], ed[1], ed[2] - self._yaw_rate_ref)  # the error rate ė1 (η̇_r = (0, 0, ψ̇_r))
        e1 = (eta[0] - eta_ref[0], eta[1] - eta_ref[1], wrap_pi(eta[2] - eta_ref[2]))
        v = tuple(-c1 * ed[k] - e1[k] - c2 * (ed[k] + c1 * e1[k]) for k in range(3))
        return self._invert(v)  # type: ignore[arg-type]


class Cascade(AttitudeController):
    """q_e = q⁻¹ ⊗ q_sp, ω_sp = 2 K_a sgn(q_e,w) q_e,vec, M = J (K_ω (ω_sp − ω) + K_iω ∫(ω_sp − ω))."""

    name = "cascade"

    def __init__(self, model: VehicleModel, gains: CascadeGains = CascadeGains()) -> None:
        super().__init__(model, None)
        self._int: Vec3 = ZERO  # [rad] ∫(ω_sp − ω)
        self._rate_err: Vec3 = ZERO
        self.set_gains(gains)

    def set_gains(self, gains: CascadeGains) -> None:
        """New cascade gains, in flight too: the rate integral carries over (limited to the new clamp)."""
        self.gains = gains
        self._i_lim = gains.i_limit / gains.ki_rate if gains.ki_rate > 0.0 else 0.0
        self._int = _clamp3(self._int, self._i_lim)

    def _reset_law(self) -> None:
        self._int = ZERO
        self._rate_err = ZERO

    def _law(self, eta_ref: Vec3, q: Quat, eta: Vec3, omega_frd: Vec3, dt_s: float) -> Vec3:
        g = self.gains
        sw, sx, sy, sz = quat_from_euler(*eta_ref)
        w, x, y, z = q
        # q⁻¹ ⊗ q_sp with q⁻¹ = (w, −x, −y, −z)
        ew = w * sw + x * sx + y * sy + z * sz
        ex = w * sx - x * sw - y * sz + z * sy
        ey = w * sy + x * sz - y * sw - z * sx
        ez = w * sz - x * sy + y * sx - z * sw
        k = 2.0 * g.k_att * (1.0 if ew >= 0.0 else -1.0)
        r = self._yaw_rate_ref  # ψ̇_r as a body rate: E⁻¹ (0, 0, ψ̇_r)
        ct = math.cos(eta[1])
        ff = (-math.sin(eta[1]) * r, math.sin(eta[0]) * ct * r, math.cos(eta[0]) * ct * r) if r else ZERO
        err = (k * ex - omega_frd[0] + ff[0], k * ey - omega_frd[1] + ff[1], k * ez - omega_frd[2] + ff[2])
        self._rate_err = err
        i, ki, kr, m = self._int, g.ki_rate, g.k_rate, self.model
        return (m.ixx * (kr * err[0] + ki * i[0]), m.iyy * (kr * err[1] + ki * i[1]), m.izz * (kr * err[2] + ki * i[2]))

    def _integrate(self, dt_s: float) -> None:
        self._int = _integrate3(self._int, self._rate_err, dt_s, self._i_lim)
