"""Airframes as data: the paper's Table 1 trirotor and a variant with a realistic torque/thrust ratio.

Geometry (docs/model.md §2, Y configuration, body FRD, hubs in the plane of the CG)::

                 x (forward)
                 ^
        rotor 2  |  rotor 3          rotor 2 front-left  r2 = ( l/2, -(√3/2) l, 0), spins CCW seen from above
     (CCW)   \\   |   /  (CCW)        rotor 3 front-right r3 = ( l/2, +(√3/2) l, 0), spins CCW seen from above
              \\  |  /                rotor 1 tail        r1 = (-l, 0, 0), spins CW, tilted by the servo angle α
               \\ | /                 about body x: thrust direction n1 = (0, sin α, -cos α)
                 CG -----> y (right)
                 |
                 |
              rotor 1 (CW, tilt servo)

Actuator channel map (0-based, the HIL_ACTUATOR_CONTROLS contract, documented once in the simulator link):
``controls[0]`` = rotor 1 (tail), ``controls[1]`` = rotor 2 (front-left), ``controls[2]`` = rotor 3 (front-right),
all in [0, 1]; ``controls[3]`` = tail tilt servo in [-1, 1], mapped linearly onto [-tilt_max, +tilt_max].

Rotor thrust f = k_thrust ω|ω| [N], reaction torque τ = k_torque ω|ω| [N m] (docs/model.md §3.1). With
Table 1's constants ω is a scaled actuator variable (hover ≈ 12–15 rad/s), not a physical rpm
(docs/model.md §8, #3).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


class ConfigError(ValueError):
    """A configuration value outside its allowed range; the message names the field and the range."""


@dataclass(frozen=True, slots=True)
class Airframe:
    """Physical description of one trirotor. All SI; angles in rad."""

    name: str
    mass: float  # [kg]
    ixx: float  # [kg m^2] principal inertia about body x (FRD)
    iyy: float  # [kg m^2] about body y
    izz: float  # [kg m^2] about body z
    arm_length: float  # [m] l, CG to every hub
    k_thrust: float  # [N s^2/rad^2] K_t
    k_torque: float  # [N m s^2/rad^2] K_τ
    omega_min: float = 0.0  # [rad/s] lowest rotor speed (ESCs spin one way)
    omega_max: float = 22.0  # [rad/s] docs/model.md §3.4: thrust/weight 2.0 on the Table 1 scale
    tau_motor_up: float = 0.03  # [s] first-order rotor lag when speeding up (docs/model.md §3.4)
    tau_motor_down: float = 0.03  # [s] ... when slowing down
    tau_servo: float = 0.02  # [s] tail servo first-order time constant
    servo_rate_max: float = 10.0  # [rad/s] tail servo slew limit (0.105 s / 60°)
    tilt_max: float = math.radians(40.0)  # [rad] |α| limit of the tail servo
    drag_coeff: float = 0.0  # [N s/m] linear drag against air-relative velocity (0 in the paper's model)
    crash_speed: float = 2.5  # [m/s] touchdown vertical speed above which the contact counts as a crash
    tip_angle: float = math.radians(50.0)  # [rad] tilt at ground contact above which the vehicle tips over

    @property
    def torque_ratio(self) -> float:
        """c = K_τ / K_t [m]: reaction torque per newton of thrust."""
        return self.k_torque / self.k_thrust

    @property
    def trim_tilt(self) -> float:
        """Hover tail tilt α* [rad] = atan(c l / (l² + 2c²)) (docs/model.md §4)."""
        c, l = self.torque_ratio, self.arm_length
        return math.atan2(c * l, l * l + 2.0 * c * c)

    def rotor_positions_frd(self) -> tuple[tuple[float, float, float], ...]:
        """Hub positions r1, r2, r3 [m] in body FRD."""
        l = self.arm_length
        s = math.sqrt(3.0) / 2.0 * l
        return ((-l, 0.0, 0.0), (l / 2.0, -s, 0.0), (l / 2.0, s, 0.0))

    def validate(self) -> "Airframe":
        """Raise ConfigError naming the first impossible field and its allowed range; return self when valid."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"airframe {self.name!r}: {f.name} = {v} is not a finite number")
        positive = ("mass", "ixx", "iyy", "izz", "arm_length", "k_thrust", "k_torque", "omega_max",
                    "tau_motor_up", "tau_motor_down", "tau_servo", "servo_rate_max", "crash_speed")
        for name in positive:
            v = getattr(self, name)
            if not v > 0.0:
                raise ConfigError(f"airframe {self.name!r}: {name} = {v} must be > 0")
        if not 0.0 <= self.omega_min < self.omega_max:
            raise ConfigError(f"airframe {self.name!r}: omega_min = {self.omega_min} must be in [0, omega_max)")
        if not 0.0 < self.tilt_max < math.pi / 2:
            raise ConfigError(f"airframe {self.name!r}: tilt_max = {self.tilt_max} must be in (0, pi/2) rad")
        if not 0.0 < self.tip_angle < math.pi:
            raise ConfigError(f"airframe {self.name!r}: tip_angle = {self.tip_angle} must be in (0, pi) rad")
        if self.drag_coeff < 0.0:
            raise ConfigError(f"airframe {self.name!r}: drag_coeff = {self.drag_coeff} must be >= 0")
        # Table 1's inertia (0.012, 0.012, 0.027) violates the rigid-body triangle inequality Izz <= Ixx + Iyy
        # (0.027 > 0.024); it is kept as the paper gives it, so that inequality is deliberately not enforced.
        if self.trim_tilt >= self.tilt_max:
            raise ConfigError(
                f"airframe {self.name!r}: tilt_max = {math.degrees(self.tilt_max):.1f} deg cannot reach the hover "
                f"tilt {math.degrees(self.trim_tilt):.1f} deg; allowed range is ({math.degrees(self.trim_tilt):.1f}, 90) deg")
        return self


def table1() -> Airframe:
    """The seed paper's Table 1 airframe (K_t unit corrected to N s²/rad², docs/model.md §8, #2), actuators
    per docs/model.md §3.4."""
    return Airframe(name="table1", mass=0.81, ixx=0.012, iyy=0.012, izz=0.027, arm_length=0.2995,
                    k_thrust=0.0156, k_torque=0.007).validate()


def realistic_c() -> Airframe:
    """Table 1 with a realistic torque/thrust ratio c = 0.016 m (PX4 x500 momentConstant), α* ≈ 3°, φ* ≈ −1°."""
    return dataclasses.replace(table1(), name="realistic_c", k_torque=0.016 * 0.0156).validate()


AIRFRAMES = {"table1": table1, "realistic_c": realistic_c}


def by_name(name: str) -> Airframe:
    """Look an airframe up by name; ConfigError lists the known ones."""
    try:
        return AIRFRAMES[name]()
    except KeyError:
        raise ConfigError(f"unknown airframe {name!r}; known: {', '.join(sorted(AIRFRAMES))}") from None


def with_errors(af: Airframe, mass_scale: float = 1.0, inertia_scale: float = 1.0) -> Airframe:
    """The plant with its mass and principal inertias scaled (the autopilot's model is not): a campaign's model
    error. ConfigError for a scale outside (0, 10]."""
    for what, k in (("mass", mass_scale), ("inertia", inertia_scale)):
        if not 0.0 < k <= 10.0:
            raise ConfigError(f"{what} scale {k} must be in (0, 10]")
    if mass_scale == 1.0 and inertia_scale == 1.0:
        return af
    return dataclasses.replace(af, mass=af.mass * mass_scale, ixx=af.ixx * inertia_scale,
                               iyy=af.iyy * inertia_scale, izz=af.izz * inertia_scale)
