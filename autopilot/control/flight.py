"""The flight controller: position loop → (φ_r, θ_r); altitude PD → T; attitude law → M; allocation → actuators.

One rate for everything (the paper's scenario uses 500 Hz with zero-order hold). Pure: stepped with explicit
state, setpoint and dt; the caller owns time. Outputs are always finite and within the actuator limits.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.control.allocation import AllocationResult, Allocator
from autopilot.control.attitude import AttitudeController, make_attitude_controller
from autopilot.control.attitude_model import euler_from_quat
from autopilot.control.gains import AltitudeGains, PositionGains
from autopilot.control.model import VehicleModel
from autopilot.control.outer import AltitudePd, PositionLoop

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class VehicleStateEstimate(NamedTuple):
    """What the controller flies on (the estimator's output, or truth in the in-process paper scenario)."""

    pos_ned: Vec3  # [m] relative to home, NED
    vel_ned: Vec3  # [m/s] NED
    q_ned_frd: Quat  # attitude [w, x, y, z], FRD → NED
    omega_frd: Vec3  # [rad/s] body rate, bias-corrected, FRD


class FlightSetpoint(NamedTuple):
    pos_ned: Vec3  # [m] position reference; pos_ned[2] = −h_r
    yaw: float = 0.0  # [rad] ψ_r
    vel_ff_ned: Vec3 = (0.0, 0.0, 0.0)  # [m/s] horizontal velocity feed-forward (offboard velocity)
    attitude_only: bool = False  # position loop off: η_r = (φ*, 0, ψ_r)


class FlightOutput(NamedTuple):
    rotor_speed_cmd: Vec3  # [rad/s] ω1 (tail), ω2 (front-left), ω3 (front-right)
    tilt_cmd: float  # [rad] tail servo α
    thrust_demand: float  # [N] T from the altitude loop
    moment_demand_frd: Vec3  # [N m] M from the attitude law
    allocation: AllocationResult  # achieved wrench and saturation
    eta_ref: Vec3  # [rad] (φ_r, θ_r, ψ_r)
    eta: Vec3  # [rad] (φ, θ, ψ) flown on
    d_hat: Vec3  # [rad/s²] NDO estimate (zeros for controllers without one)


class FlightController:
    """Composition of the hybrid controller; the attitude law is selected by name (``CONTROLLERS``)."""

    def __init__(self, model: VehicleModel, attitude: str | AttitudeController = "ndo_pid",
                 altitude_gains: AltitudeGains = AltitudeGains(),
                 position_gains: PositionGains = PositionGains()) -> None:
        self.model = model.validate()
        self.allocator = Allocator(model)
        beta = math.atan(self.allocator.hover_side_force_ratio())
        self.trim_roll = -beta  # φ* = −β (§2.7)
        self.attitude = make_attitude_controller(attitude, model) if isinstance(attitude, str) else attitude
        self.altitude = AltitudePd(model.mass, model.gravity, beta, altitude_gains)
        self.position = PositionLoop(model.gravity, self.trim_roll, position_gains)
        self.faults = 0
        self._last: FlightOutput | None = None

    def reset(self) -> None:
        self.attitude.reset()
        self.position.reset()
        self._last = None

    def update(self, state: VehicleStateEstimate, sp: FlightSetpoint, dt_s: float) -> FlightOutput:
        """One control step of dt_s [s]."""
        vals = (*state.pos_ned, *state.vel_ned, *state.q_ned_frd, *state.omega_frd, *sp.pos_ned, sp.yaw,
                *sp.vel_ff_ned, dt_s)
        if not math.isfinite(sum(vals)) or dt_s <= 0.0:  # NaN or ±inf anywhere survives the sum
            self.faults += 1
            return self._hold()
        eta = euler_from_quat(state.q_ned_frd)
        if sp.attitude_only:
            eta_ref = (self.trim_roll, 0.0, sp.yaw)
        else:
            roll_r, pitch_r = self.position.update((sp.pos_ned[0], sp.pos_ned[1]), (state.pos_ned[0], state.pos_ned[1]),
                                                   (state.vel_ned[0], state.vel_ned[1]), eta[2], dt_s,
                                                   (sp.vel_ff_ned[0], sp.vel_ff_ned[1]))
            eta_ref = (roll_r, pitch_r, sp.yaw)
        thrust = self.altitude.update(-sp.pos_ned[2], -state.pos_ned[2], -state.vel_ned[2], eta[0], eta[1])
        moment = self.attitude.update(eta_ref, state.q_ned_frd, eta, state.omega_frd, dt_s)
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
