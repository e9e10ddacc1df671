"""In-process closed loop: the autopilot's flight controller on the simulator core's true state, no sockets.

Used by the tests and by the paper reproduction (:mod:`trirotor_sitl.paper.reproduce`). It flies on truth
(perfect state, as in the paper and docs/model.md §9.1): the estimate the controller gets is the
plant's state with ``HEALTH_ALL_OK``, zero gyro bias and acceleration, and no geodetic origin; the two-process
SITL is where the estimator flies on noisy sensors. The controller is built from the registry with every
parameter at its declared default. Imports both packages, which is allowed in the harness (``trirotor_sitl``)
and in tests: it is neither process.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from autopilot.control import model as ap_model
from autopilot.control.registry import default_values, make_flight_controller
from autopilot.core.cycle import HEALTH_ALL_OK, FlightSetpoint, VehicleEstimate
from autopilot.core.types import NAN, ZERO3
from simulator import airframe as sim_airframe
from simulator.dynamics import Trirotor
from simulator.environment import DisturbanceMode, Environment, disturbance_torque_frd
from simulator.rotation import quat_from_euler
from simulator.trim import hover_trim


@dataclass(frozen=True)
class Scenario:
    """The paper's §4 scenario (docs/model.md §9.1) by default."""

    controller: str = "ndo_pid"  # a name in autopilot.control.registry.NAMES
    disturbance: str = "torque"  # "torque" | "accel" | "off"
    duration_s: float = 30.0
    control_rate_hz: float = 500.0
    physics_rate_hz: float = 2000.0
    eta0: tuple[float, float, float] = (-0.01, 0.4, 0.01)  # [rad]
    h_ref: float = 1.0  # [m]
    attitude_only: bool = False
    airframe: str = "table1"
    plant_tau_motor: float | None = None  # plant lag differing from what the controller assumes (robustness)


@dataclass
class Trace:
    """Time series of one run; arrays are (n,) or (n, 3), sampled at the control rate: row k is the state at t_k
    (before the zero-order-hold step that follows it) and the controller output computed from it."""

    scenario: Scenario
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    eta: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [rad] truth
    eta_ref: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pos_ned: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    vel_ned: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    omega_frd: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rotor_cmd: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [rad/s]
    tilt_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [rad]
    thrust: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [N] achieved T
    moment: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [N m] achieved M
    d_hat: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [rad/s²]
    d_true: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [rad/s²] E J⁻¹ d_τ at the sample
    saturated: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    trim_roll: float = 0.0
    wall_s: float = 0.0


def truth_estimate(x: list[float], t_s: float) -> VehicleEstimate:
    """The estimate the controller flies on in this loop: the plant's true state ``x`` (simulator.dynamics
    layout: NED position [m], NED velocity [m/s], quaternion FRD → NED, FRD body rate [rad/s]) at time t_s [s]."""
    return VehicleEstimate(time_us=round(t_s * 1e6), pos_ned=(x[0], x[1], x[2]), vel_ned=(x[3], x[4], x[5]),
                           q_ned_frd=(x[6], x[7], x[8], x[9]), omega_frd=(x[10], x[11], x[12]),
                           gyro_bias_frd=ZERO3, accel_ned=ZERO3, origin_lat_deg=NAN, origin_lon_deg=NAN,
                           origin_alt_m=NAN, health=HEALTH_ALL_OK)


# The paper's design (docs/model.md §6.2, §6.3, §6.5): no velocity integrals, a 20° tilt limit, the PID on the error,
# no drag feed-forward (its plant has no drag).
# The SITL's defaults add PX4's velocity integrals and 45°, and attitude reference shaping; the paper's scenario flies
# the paper's values.
PAPER_VALUES = {"MPC_TILTMAX_AIR": 20.0, "MPC_XY_VEL_I_ACC": 0.0, "MPC_Z_VEL_I_ACC": 0.0, "ATT_REF_2DOF": 0,
                "EKF2_MCOEF": 0.0}


def run(sc: Scenario) -> Trace:
    """Fly one scenario and return its trace (ValueError for a controller name the registry does not know)."""
    env = Environment(ground_contact=False).with_disturbance(DisturbanceMode(sc.disturbance))
    af = sim_airframe.by_name(sc.airframe)
    if sc.plant_tau_motor is not None:
        af = replace(af, tau_motor_up=sc.plant_tau_motor, tau_motor_down=sc.plant_tau_motor)
    plant = Trirotor(af, env)
    trim = hover_trim(af, env.gravity)
    plant.reset(pos_ned=(0.0, 0.0, 0.0), q_ned_frd=quat_from_euler(*sc.eta0), rotor_speed=trim.rotor_speed,
                tilt=trim.tilt)
    plant.on_ground = False
    fc = make_flight_controller(sc.controller, ap_model.by_name(sc.airframe), {**default_values(), **PAPER_VALUES})
    setpoint = FlightSetpoint(pos_ned=(0.0, 0.0, -sc.h_ref), yaw=0.0, attitude_only=sc.attitude_only)
    n_sub = round(sc.physics_rate_hz / sc.control_rate_hz)
    dt = 1.0 / sc.control_rate_hz
    h = dt / n_sub
    n = round(sc.duration_s * sc.control_rate_hz)
    rows = []
    cmd = (*trim.rotor_speed, trim.tilt)
    d_mode = env.disturbance.mode
    inertia = (af.ixx, af.iyy, af.izz)
    t0 = time.perf_counter()
    for k in range(n):
        t = k * dt
        x = plant.x
        est = truth_estimate(x, t)
        out = fc.update(est, setpoint, dt)
        cmd = plant.clamp_command((*out.rotor_speed_cmd, out.tilt_cmd))
        # the disturbance in the η̈ channel at the sample (for the NDO check): E J⁻¹ d_τ
        if d_mode is DisturbanceMode.OFF:
            d_true = (0.0, 0.0, 0.0)
        else:
            tau = disturbance_torque_frd(env.disturbance, t, inertia)
            fc.attitude.euler.evaluate(out.eta, est.omega_frd)
            d_true = fc.attitude.euler.g_times(tau)
        a = out.allocation
        rows.append((t, *out.eta, *out.eta_ref, *x[0:6], *x[10:13], *cmd[0:3], cmd[3], a.thrust, *a.moment_frd,
                     *out.d_hat, *d_true, a.saturated))
        for j in range(n_sub):
            plant.step(cmd, h, t + j * h)
    wall = time.perf_counter() - t0
    arr = np.array(rows, dtype=float)
    return Trace(scenario=sc, t=arr[:, 0], eta=arr[:, 1:4], eta_ref=arr[:, 4:7], pos_ned=arr[:, 7:10],
                 vel_ned=arr[:, 10:13], omega_frd=arr[:, 13:16], rotor_cmd=arr[:, 16:19], tilt_cmd=arr[:, 19],
                 thrust=arr[:, 20], moment=arr[:, 21:24], d_hat=arr[:, 24:27], d_true=arr[:, 27:30],
                 saturated=arr[:, 30].astype(bool), trim_roll=fc.trim_roll, wall_s=wall)

