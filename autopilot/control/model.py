"""The autopilot's model of the vehicle it flies (like a PX4 airframe file), independent of the simulator.

Geometry (body FRD, docs/model.md §2): rotor 1 (tail) at (−l, 0, 0) tilted by the servo angle α about
body x, thrust direction (0, sin α, −cos α); rotor 2 (front-left) at (l/2, −(√3/2) l, 0); rotor 3 (front-right)
at (l/2, +(√3/2) l, 0). Rotor 1 spins CW, rotors 2 and 3 CCW. Thrust f = K_t ω|ω|, reaction torque c·f with
c = K_τ/K_t.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from mypy_extensions import mypyc_attr


class ModelError(ValueError):
    """An impossible vehicle-model value; the message names the field and its allowed range."""


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class VehicleModel:
    name: str
    mass: float  # [kg]
    ixx: float  # [kg m^2] FRD principal inertias
    iyy: float
    izz: float
    arm_length: float  # [m] l
    k_thrust: float  # [N s^2/rad^2]
    k_torque: float  # [N m s^2/rad^2]
    omega_min: float = 0.0  # [rad/s]
    omega_max: float = 22.0  # [rad/s]
    tilt_max: float = math.radians(40.0)  # [rad]
    tau_motor: float = 0.03  # [s] rotor time constant the controller assumes
    gravity: float = 9.8  # [m/s^2]

    @property
    def c(self) -> float:
        """Torque/thrust ratio K_τ/K_t [m]."""
        return self.k_torque / self.k_thrust

    @property
    def f_max(self) -> float:
        """Largest rotor thrust [N]."""
        return self.k_thrust * self.omega_max * self.omega_max

    @property
    def f_min(self) -> float:
        """Smallest rotor thrust [N]."""
        return self.k_thrust * self.omega_min * self.omega_min

    def validate(self) -> "VehicleModel":
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ModelError(f"vehicle model {self.name!r}: {f.name} = {v} is not a finite number")
        for name in ("mass", "ixx", "iyy", "izz", "arm_length", "k_thrust", "k_torque", "omega_max",
                     "tau_motor", "gravity"):
            if not getattr(self, name) > 0.0:
                raise ModelError(f"vehicle model {self.name!r}: {name} = {getattr(self, name)} must be > 0")
        if not 0.0 <= self.omega_min < self.omega_max:
            raise ModelError(f"vehicle model {self.name!r}: omega_min = {self.omega_min} must be in [0, omega_max)")
        if not 0.0 < self.tilt_max < math.pi / 2:
            raise ModelError(f"vehicle model {self.name!r}: tilt_max = {self.tilt_max} must be in (0, pi/2) rad")
        return self


def table1() -> VehicleModel:
    """The seed paper's Table 1 trirotor."""
    return VehicleModel(name="table1", mass=0.81, ixx=0.012, iyy=0.012, izz=0.027, arm_length=0.2995,
                        k_thrust=0.0156, k_torque=0.007).validate()


def realistic_c() -> VehicleModel:
    """Table 1 with a realistic torque/thrust ratio c = 0.016 m."""
    return dataclasses.replace(table1(), name="realistic_c", k_torque=0.016 * 0.0156).validate()


MODELS = {"table1": table1, "realistic_c": realistic_c}


def by_name(name: str) -> VehicleModel:
    try:
        return MODELS[name]()
    except KeyError:
        raise ModelError(f"unknown vehicle model {name!r}; known: {', '.join(sorted(MODELS))}") from None
