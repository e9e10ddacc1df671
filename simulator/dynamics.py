"""6-DOF rigid-body dynamics of the trirotor with rotor lag and tail servo, fixed-step RK4, ground contact.

Model (docs/model.md §3.2–§3.4, the corrected eq. 03)::

    f_i = K_t ω_i|ω_i|,  X = f1 cos α,  Y = f1 sin α,  T = X + f2 + f3
    F_frd = (0, Y, −T)
    M_x = (√3/2) l (f2 − f3)
    M_y = (l/2)(f2 + f3) − l X + c Y
    M_z = −l Y − c X + c (f2 + f3)                 c = K_τ / K_t
    ṗ_ned = v_ned
    v̇_ned = g e3 + (R_ned_frd F_frd − k_d (v_ned − wind_ned)) / m
    q̇ = ½ q ⊗ (0, ω_frd)                          renormalised after every step
    J ω̇ = M + d_τ − ω × J ω                       (full Euler equations, gyroscopic term included)
    ω̇_i = (ω_i,cmd − ω_i) / τ_m                   (τ_m up / down)
    α̇ = sat((α_cmd − α) / τ_s, ±α̇_max)

The 17 states ``[n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r, ω1, ω2, ω3, α]`` are integrated together by classic
RK4, so the thrust varies smoothly inside a step. The step is chosen by the caller; the simulator uses 250 Hz
(``PHYSICS_DT_US`` = 4 ms, one step per HIL_SENSOR, as PX4's Gazebo worlds do): the fastest mode is the 0.02 s
servo lag (h/τ = 0.2, RK4 local error ~3e-6 of the step) and the closed-loop attitude poles (≤ 25 rad/s) are
slower still. Measured against a 125 µs reference, 1 s of random 4 ms-held commands while tumbling at ~10 rad/s
ends 2.4e-7 m off at 4 ms (8.5e-10 m at 1 ms); when the servo slew limit is hit (a kink RK4 integrates at low
order) 1.9e-4 m at 4 ms and 1.4e-5 m at 1 ms, a tenth of a millimetre against GPS noise of metres.
The code is plain float arithmetic: numpy's per-call overhead (~1 µs) on 3-vectors would cost more than the
arithmetic itself.

Ground contact is a discrete mode, not a stiff spring: resting on the ground (z = 0) the body is held still
(the ground supplies the normal and friction forces) until the net vertical force points up; an airborne step that
ends below the ground is a touchdown, with a crash flag when the vertical speed exceeds ``crash_speed`` or the tilt
exceeds ``tip_angle``.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final, NamedTuple

from simulator.airframe import Airframe
from simulator.environment import DisturbanceMode, Environment
from simulator.rotation import Quat, Vec3, quat_from_euler

PHYSICS_DT_US: Final = 4000  # [µs] RK4 step of the simulator (250 Hz; the module docstring says why)

N_STATES: Final = 17
IDX_POS, IDX_VEL, IDX_Q, IDX_OMEGA, IDX_ROTOR, IDX_TILT = 0, 3, 6, 10, 13, 16


class TruthState(NamedTuple):
    """A snapshot of the simulated vehicle's true state. For logs, tests and plots only, never the estimator."""

    time_us: int  # [µs] simulation time
    pos_ned: Vec3  # [m] position of the CG relative to home, NED
    vel_ned: Vec3  # [m/s] velocity, NED
    q_ned_frd: Quat  # attitude, body FRD → NED, [w, x, y, z]
    omega_frd: Vec3  # [rad/s] body angular rate, FRD
    accel_ned: Vec3  # [m/s²] acceleration of the CG, NED (kinematic, gravity included)
    specific_force_frd: Vec3  # [m/s²] what an ideal accelerometer at the CG reads, FRD
    rotor_speed: Vec3  # [rad/s] rotor speeds ω1 (tail), ω2 (front-left), ω3 (front-right)
    tilt: float  # [rad] tail servo angle α
    on_ground: bool
    crashed: bool


# the 14 state rates _rates returns (states 3..16), as a fixed-length tuple
Rates = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float,
              float]


class Trirotor:
    """The physical vehicle: state, RK4 step and ground contact. Pure: no I/O, no clock, no randomness."""

    def __init__(self, airframe: Airframe, env: Environment) -> None:
        self.airframe = airframe.validate()
        self.env = env.validate()
        a = airframe
        c = a.torque_ratio
        d = env.disturbance
        if d.mode is DisturbanceMode.TORQUE:
            dist = (d.axes[0], d.axes[1], d.axes[2])
        elif d.mode is DisturbanceMode.ACCEL:
            dist = (d.axes[0] * a.ixx, d.axes[1] * a.iyy, d.axes[2] * a.izz)
        else:
            dist = (0.0, 0.0, 0.0)
        self._dist_on = d.mode is not DisturbanceMode.OFF
        self._dist = (dist, d.amp1, d.omega1, d.amp2, d.omega2)
        self._k = (a.k_thrust, a.arm_length, c, math.sqrt(3.0) / 2.0 * a.arm_length, 1.0 / a.mass,
                   env.gravity, a.drag_coeff)
        # reciprocals and inertia ratios, so the derivative multiplies instead of dividing
        self._k2 = (1.0 / a.tau_motor_up, 1.0 / a.tau_motor_down, 1.0 / a.tau_servo, a.servo_rate_max,
                    (a.iyy - a.izz) / a.ixx, (a.izz - a.ixx) / a.iyy, (a.ixx - a.iyy) / a.izz,
                    1.0 / a.ixx, 1.0 / a.iyy, 1.0 / a.izz)
        self.x: list[float] = [0.0] * N_STATES
        self.x[IDX_Q] = 1.0
        self.on_ground = True
        self.crashed = False
        self.touchdown_speed = 0.0  # [m/s] vertical speed at the last touchdown
        self.wind_ned: Vec3 = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ state access
    def reset(self, pos_ned: Vec3 = (0.0, 0.0, 0.0), vel_ned: Vec3 = (0.0, 0.0, 0.0),
              q_ned_frd: Quat | None = None, omega_frd: Vec3 = (0.0, 0.0, 0.0),
              rotor_speed: Vec3 = (0.0, 0.0, 0.0), tilt: float = 0.0) -> None:
        """Place the vehicle. On or touching the ground (pos z >= 0) and at rest it starts resting on the ground."""
        q = q_ned_frd if q_ned_frd is not None else quat_from_euler(0.0, 0.0, 0.0)
        self.x = [*pos_ned, *vel_ned, *q, *omega_frd, *rotor_speed, tilt]
        self.on_ground = self.env.ground_contact and pos_ned[2] >= 0.0 and vel_ned[2] >= 0.0
        if self.on_ground:
            self.x[IDX_POS + 2] = 0.0
            self.x[IDX_VEL:IDX_VEL + 3] = [0.0, 0.0, 0.0]
            self.x[IDX_OMEGA:IDX_OMEGA + 3] = [0.0, 0.0, 0.0]
        self.crashed = False

    # ------------------------------------------------------------------ dynamics
    def derivative(self, x: list[float], cmd: tuple[float, float, float, float], t_s: float) -> list[float]:
        """Time derivative of the 17-state vector under held actuator commands (ω1c, ω2c, ω3c, α_c) at t_s."""
        return [x[3], x[4], x[5], *self._rates(x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12],
                                               x[13], x[14], x[15], x[16], cmd, t_s)]

    def clamp_command(self, cmd: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        """Limit a command (ω1c, ω2c, ω3c [rad/s], α_c [rad]) to what the hardware can do; NaN becomes 0."""
        a = self.airframe
        lo, hi, am = a.omega_min, a.omega_max, a.tilt_max
        w1, w2, w3, al = cmd
        w1 = lo if w1 != w1 else (lo if w1 < lo else (hi if w1 > hi else w1))  # v != v: NaN
        w2 = lo if w2 != w2 else (lo if w2 < lo else (hi if w2 > hi else w2))
        w3 = lo if w3 != w3 else (lo if w3 < lo else (hi if w3 > hi else w3))
        al = 0.0 if al != al else (-am if al < -am else (am if al > am else al))
        return w1, w2, w3, al

    def _rates(self, vn: float, ve: float, vd: float, qw: float, qx: float, qy: float, qz: float, p: float,
               q: float, r: float, w1: float, w2: float, w3: float, al: float, cmd: tuple[float, float, float, float],
               t_s: float) -> Rates:
        """The derivative of states 3..16 (the position rate is the velocity) as scalars: the model equations of
        the module docstring, written once, for the RK4 hot path without lists (``derivative`` is the vector
        form). A fixed-length tuple, which the compiled build keeps unboxed (docs/performance.md §2)."""
        kt, l, c, s, inv_m, g, kd = self._k
        f1, f2, f3 = kt * w1 * abs(w1), kt * w2 * abs(w2), kt * w3 * abs(w3)
        fx, fy = f1 * math.cos(al), f1 * math.sin(al)
        s23 = f2 + f3
        thrust = fx + s23
        mx = s * (f2 - f3)
        my = 0.5 * l * s23 - l * fx + c * fy
        mz = -l * fy - c * fx + c * s23
        if self._dist_on:
            (dx, dy, dz), a1, o1, a2, o2 = self._dist
            dv = a1 * math.sin(o1 * t_s) + a2 * math.sin(o2 * t_s)
            mx += dx * dv
            my += dy * dv
            mz += dz * dv
        c2n, c2e, c2d = 2.0 * (qx * qy - qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz + qw * qx)
        c3n, c3e, c3d = 2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        wn, we, wd = self.wind_ned
        w1c, w2c, w3c, alc = cmd
        ku, kdn, ks, rate, jx, jy, jz, ix, iy, iz = self._k2
        dal = (alc - al) * ks
        return ((fy * c2n - thrust * c3n - kd * (vn - wn)) * inv_m,
                (fy * c2e - thrust * c3e - kd * (ve - we)) * inv_m,
                g + (fy * c2d - thrust * c3d - kd * (vd - wd)) * inv_m,
                0.5 * (-qx * p - qy * q - qz * r),
                0.5 * (qw * p + qy * r - qz * q),
                0.5 * (qw * q - qx * r + qz * p),
                0.5 * (qw * r + qx * q - qy * p),
                jx * q * r + mx * ix,
                jy * p * r + my * iy,
                jz * p * q + mz * iz,
                (w1c - w1) * (ku if w1c > w1 else kdn),
                (w2c - w2) * (ku if w2c > w2 else kdn),
                (w3c - w3) * (ku if w3c > w3 else kdn),
                rate if dal > rate else (-rate if dal < -rate else dal))

    def step(self, cmd: tuple[float, float, float, float], h_s: float, t_s: float) -> None:
        """Advance the state by one RK4 step of h_s [s] from time t_s [s] with held commands (already clamped).

        Classic RK4 on the 17 states, unrolled into scalars (list arithmetic per stage cost more than the
        equations); a test holds it equal to textbook RK4 on ``derivative``."""
        x = self.x
        if self.crashed:
            x[IDX_ROTOR:] = [0.0, 0.0, 0.0, x[IDX_TILT]]
            return
        (n0, e0, d0, vn0, ve0, vd0, qw0, qx0, qy0, qz0, p0, q0, r0, w10, w20, w30, al0) = x
        h2 = 0.5 * h_s
        a1, b1, c1, qw1, qx1, qy1, qz1, p1, q1, r1, w11, w21, w31, al1 = self._rates(
            vn0, ve0, vd0, qw0, qx0, qy0, qz0, p0, q0, r0, w10, w20, w30, al0, cmd, t_s)
        vn1, ve1, vd1 = vn0 + h2 * a1, ve0 + h2 * b1, vd0 + h2 * c1
        a2, b2, c2, qw2, qx2, qy2, qz2, p2, q2, r2, w12, w22, w32, al2 = self._rates(
            vn1, ve1, vd1, qw0 + h2 * qw1, qx0 + h2 * qx1, qy0 + h2 * qy1, qz0 + h2 * qz1,
            p0 + h2 * p1, q0 + h2 * q1, r0 + h2 * r1, w10 + h2 * w11, w20 + h2 * w21, w30 + h2 * w31,
            al0 + h2 * al1, cmd, t_s + h2)
        vn2, ve2, vd2 = vn0 + h2 * a2, ve0 + h2 * b2, vd0 + h2 * c2
        a3, b3, c3, qw3, qx3, qy3, qz3, p3, q3, r3, w13, w23, w33, al3 = self._rates(
            vn2, ve2, vd2, qw0 + h2 * qw2, qx0 + h2 * qx2, qy0 + h2 * qy2, qz0 + h2 * qz2,
            p0 + h2 * p2, q0 + h2 * q2, r0 + h2 * r2, w10 + h2 * w12, w20 + h2 * w22, w30 + h2 * w32,
            al0 + h2 * al2, cmd, t_s + h2)
        vn3, ve3, vd3 = vn0 + h_s * a3, ve0 + h_s * b3, vd0 + h_s * c3
        a4, b4, c4, qw4, qx4, qy4, qz4, p4, q4, r4, w14, w24, w34, al4 = self._rates(
            vn3, ve3, vd3, qw0 + h_s * qw3, qx0 + h_s * qx3, qy0 + h_s * qy3, qz0 + h_s * qz3,
            p0 + h_s * p3, q0 + h_s * q3, r0 + h_s * r3, w10 + h_s * w13, w20 + h_s * w23, w30 + h_s * w33,
            al0 + h_s * al3, cmd, t_s + h_s)
        h6 = h_s / 6.0
        qw = qw0 + h6 * (qw1 + 2.0 * (qw2 + qw3) + qw4)
        qx = qx0 + h6 * (qx1 + 2.0 * (qx2 + qx3) + qx4)
        qy = qy0 + h6 * (qy1 + 2.0 * (qy2 + qy3) + qy4)
        qz = qz0 + h6 * (qz1 + 2.0 * (qz2 + qz3) + qz4)
        inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        xn = [n0 + h6 * (vn0 + 2.0 * (vn1 + vn2) + vn3), e0 + h6 * (ve0 + 2.0 * (ve1 + ve2) + ve3),
              d0 + h6 * (vd0 + 2.0 * (vd1 + vd2) + vd3),
              vn0 + h6 * (a1 + 2.0 * (a2 + a3) + a4), ve0 + h6 * (b1 + 2.0 * (b2 + b3) + b4),
              vd0 + h6 * (c1 + 2.0 * (c2 + c3) + c4),
              qw * inv, qx * inv, qy * inv, qz * inv,
              p0 + h6 * (p1 + 2.0 * (p2 + p3) + p4), q0 + h6 * (q1 + 2.0 * (q2 + q3) + q4),
              r0 + h6 * (r1 + 2.0 * (r2 + r3) + r4),
              w10 + h6 * (w11 + 2.0 * (w12 + w13) + w14), w20 + h6 * (w21 + 2.0 * (w22 + w23) + w24),
              w30 + h6 * (w31 + 2.0 * (w32 + w33) + w34), al0 + h6 * (al1 + 2.0 * (al2 + al3) + al4)]
        if self.on_ground:
            if xn[2] < 0.0:  # net force lifts the vehicle off
                self.on_ground = False
                self.x = xn
            else:  # the ground holds the body; only the actuators move
                x[IDX_ROTOR:] = xn[IDX_ROTOR:]
            return
        if xn[2] > 0.0 and self.env.ground_contact:
            self._touchdown(xn)
        self.x = xn

    def _touchdown(self, xn: list[float]) -> None:
        """The step ended below the ground: stop on it, level on the legs, or flag a crash."""
        a = self.airframe
        vd = xn[5]
        qw, qx, qy, qz = xn[6], xn[7], xn[8], xn[9]
        cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
        self.touchdown_speed = vd
        self.crashed = vd > a.crash_speed or cos_tilt < math.cos(a.tip_angle)
        xn[2] = 0.0
        xn[3:6] = [0.0, 0.0, 0.0]
        xn[10:13] = [0.0, 0.0, 0.0]
        if not self.crashed:  # resting on its legs: keep the heading, drop roll and pitch
            yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            xn[6:10] = [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]
        self.on_ground = True

    def accel_ned(self, cmd: tuple[float, float, float, float], t_s: float) -> Vec3:
        """Acceleration of the CG [m/s², NED] at the current state; zero while the ground holds the body."""
        if self.on_ground or self.crashed:
            return (0.0, 0.0, 0.0)
        d = self.derivative(self.x, cmd, t_s)
        return (d[3], d[4], d[5])

    def truth(self, time_us: int, cmd: tuple[float, float, float, float]) -> TruthState:
        """Snapshot of the true state at time_us [µs] (for logs and HIL_STATE_QUATERNION only)."""
        x = self.x
        acc = self.accel_ned(cmd, time_us * 1e-6)
        q = (x[6], x[7], x[8], x[9])
        g = self.env.gravity
        # specific force = R^T (a − g e3)
        qw, qx, qy, qz = q
        r = ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)),
             (2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)),
             (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)))
        an, ae, ad = acc[0], acc[1], acc[2] - g
        sf = (r[0][0] * an + r[1][0] * ae + r[2][0] * ad,
              r[0][1] * an + r[1][1] * ae + r[2][1] * ad,
              r[0][2] * an + r[1][2] * ae + r[2][2] * ad)
        return TruthState(time_us=time_us, pos_ned=(x[0], x[1], x[2]), vel_ned=(x[3], x[4], x[5]), q_ned_frd=q,
                          omega_frd=(x[10], x[11], x[12]), accel_ned=acc, specific_force_frd=sf,
                          rotor_speed=(x[13], x[14], x[15]), tilt=x[16], on_ground=self.on_ground,
                          crashed=self.crashed)
