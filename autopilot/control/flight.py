"""The flight controller: position loop → (φ_r, θ_r); altitude PD → T; attitude law → M; allocation → actuators.

One rate for everything (the paper's scenario uses 500 Hz with zero-order hold). Pure: stepped with explicit
estimate, setpoint and dt; the caller owns time. Outputs are always finite and within the actuator limits: a
step with non-finite input repeats the last safe output (docs/model.md, "Control laws").
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.control.allocation import Allocator
from autopilot.control.attitude import AttitudeController
from autopilot.control.gains import AltitudeGains, PositionGains
from autopilot.control.model import VehicleModel
from autopilot.control.outer import AltitudePd, PositionLoop
from autopilot.core.cycle import FlightOutput, FlightSetpoint, VehicleEstimate
from autopilot.core.rotation import euler_from_quat, finite


class FlightController:
    """Composition of the hybrid controller around one attitude law (``autopilot.control.registry`` builds it)."""

    def __init__(self, model: VehicleModel, attitude: AttitudeController,
                 altitude_gains: AltitudeGains = AltitudeGains(),
                 position_gains: PositionGains = PositionGains(), drag_per_mass: float = 0.0) -> None:
        """drag_per_mass [1/s]: the airframe's linear drag per unit mass k (a = −k v_air, EKF2_MCOEF); the
        altitude loop's feed-forward then includes the drag the reference climb rate meets (:meth:`set_drag`)."""
        self.model = model.validate()
        self.allocator = Allocator(model)
        beta = math.atan(self.allocator.hover_side_force_ratio())
        self.trim_roll = -beta  # φ* = −β (docs/model.md, hover trim)
        self.attitude = attitude
        self.altitude = AltitudePd(model.mass, model.gravity, beta, altitude_gains)
        self.position = PositionLoop(model.gravity, self.trim_roll, position_gains)
        self.faults = 0
        self._last: FlightOutput | None = None
        self._drag = 0.0
        self.set_drag(drag_per_mass)

    @property
    def drag_per_mass(self) -> float:
        return self._drag

    def set_drag(self, drag_per_mass: float) -> None:
        """The linear drag per unit mass k [1/s] (>= 0; 0: no drag feed-forward, the paper's law). A climb at ḣ_r
        meets the drag −k ḣ_r in still air, so the vertical feed-forward is ḧ_r + k ḣ_r: without it the climb-rate
        integral (MPC_Z_VEL_I_ACC) has to learn the drag during every climb and still holds it when the climb
        stops, which lifts the vehicle above its target (7 cm after a 1.5 m/s takeoff, issue 22)."""
        if not (math.isfinite(drag_per_mass) and drag_per_mass >= 0.0):
            raise ValueError(f"drag_per_mass = {drag_per_mass} must be a finite number >= 0")
        self._drag = drag_per_mass

    def reset(self) -> None:
        self.attitude.reset()
        self.position.reset()
        self.altitude.reset()
        self._last = None

    def hold_on_ground(self) -> None:
        """Landed but spinning: the attitude law and the position loop keep no state (PX4 holds its integrators
        while landed), so nothing winds up against the ground."""
        self.attitude.reset()
        self.position.reset()
        self.altitude.reset()

    def update(self, est: VehicleEstimate, sp: FlightSetpoint, dt_s: float) -> FlightOutput:
        """One control step of dt_s [s] from the estimate toward the setpoint (local NED)."""
        p, v, q, w = est.pos_ned, est.vel_ned, est.q_ned_frd, est.omega_frd
        sv, sa, sp_pos = sp.vel_ned, sp.accel_ned, sp.pos_ned
        total = (p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + q[0] + q[1] + q[2] + q[3] + w[0] + w[1] + w[2]
                 + sp.yaw + sv[0] + sv[1] + sv[2] + sa[0] + sa[1] + sa[2] + sp.yaw_rate + dt_s)
        if not finite(total) or dt_s <= 0.0 or math.isinf(sp_pos[0] + sp_pos[1] + sp_pos[2]) or \
                (sp.tilt is not None and not finite(sp.tilt[0] + sp.tilt[1])) or math.isinf(sp.thrust):
            self.faults += 1  # NaN or ±inf anywhere survives the sum (a NaN position is an uncontrolled axis)
            return self._hold()
        eta = euler_from_quat(est.q_ned_frd)
        if sp.tilt is not None:
            eta_ref = (sp.tilt[0], sp.tilt[1], sp.yaw)
        elif sp.attitude_only:
            eta_ref = (self.trim_roll, 0.0, sp.yaw)
        else:
            roll_r, pitch_r = self.position.update((sp.pos_ned[0], sp.pos_ned[1]), (est.pos_ned[0], est.pos_ned[1]),
                                                   (est.vel_ned[0], est.vel_ned[1]), eta[2], dt_s,
                                                   (sp.vel_ned[0], sp.vel_ned[1]), (sp.accel_ned[0], sp.accel_ned[1]))
            eta_ref = (roll_r, pitch_r, sp.yaw)
        if sp.thrust == sp.thrust:  # a commanded collective thrust (not NaN)
            thrust = sp.thrust
        else:
            h_dot_ref = -sv[2]  # the reference's climb rate and, below, its upward acceleration plus the drag
            thrust = self.altitude.update(-sp_pos[2], -p[2], -v[2], eta[0], eta[1], h_dot_ref,
                                          self._drag * h_dot_ref - sa[2], dt_s)
        moment = self.attitude.update(eta_ref, est.q_ned_frd, eta, est.omega_frd, dt_s, sp.yaw_rate,
                                      direct_tilt=sp.tilt is not None)
        alloc = self.allocator.allocate(thrust, moment)
        self.attitude.feedback(alloc.moment_frd, alloc.saturated, dt_s)
        out = FlightOutput(rotor_speed_cmd=alloc.rotor_speed_cmd, tilt_cmd=alloc.tilt_cmd, thrust_demand=thrust,
                           moment_demand_frd=moment, allocation=alloc, eta_ref=eta_ref, eta=eta,
                           d_hat=self.attitude.d_hat)
        self._last = out
        return out

    def _hold(self) -> FlightOutput:
        """Last safe output (or a zero-moment hover-thrust allocation before any valid step)."""
        if self._last is not None:
            return self._last
        m = self.model
        alloc = self.allocator.allocate(m.mass * m.gravity, (0.0, 0.0, 0.0))
        return FlightOutput(rotor_speed_cmd=alloc.rotor_speed_cmd, tilt_cmd=alloc.tilt_cmd,
                            thrust_demand=m.mass * m.gravity, moment_demand_frd=(0.0, 0.0, 0.0), allocation=alloc,
                            eta_ref=(self.trim_roll, 0.0, 0.0), eta=(0.0, 0.0, 0.0), d_hat=(0.0, 0.0, 0.0))
