"""The attitude controllers this autopilot can fly, in one table (Crazyflie's ``controller.c`` function table).

Each entry gives the controller's ``ATT_CTRL`` value, its name (command lines, scripts, logs), a title for people,
the parameters it reads, a factory and a re-tune function. The parameter ``ATT_CTRL`` (its range and its
description), the paper reproduction, the SITL and the tests all read this table; ``tests/unit/autopilot/
test_registry.py`` sweeps every entry for its interface and for its behaviour on the paper's scenario.

To add a controller: write the law as a subclass of ``AttitudeController`` in ``attitude.py`` (or its own module),
declare any new gains in ``params.py``, and append an entry here (autopilot/control/README.md).
Re-tuning in flight keeps the state (integrators, the observer's estimate): gains are values, not a rebuild.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

from autopilot.control import params as p
from autopilot.control.attitude import AttitudeController, Cascade, NdoBks, NdoPid, Pid
from autopilot.control.flight import FlightController
from autopilot.control.model import VehicleModel
from autopilot.core.params import INT32, ParamDef

Values = Mapping[str, float]
_PID = ("ATT_OMEGA_N", "ATT_ZETA", "ATT_P_I", "ATT_I_LIM", "ATT_REF_2DOF")
_NDO = ("NDO_L_ROLL", "NDO_L_PITCH", "NDO_L_YAW")
BKS_OMEGA_N_EQUIV = 6.0  # [rad/s] the backstepping loop's equivalent bandwidth, (s + 6)² (docs/model.md)


@dataclass(frozen=True)
class ControllerEntry:
    index: int  # the ATT_CTRL value that selects it
    name: str
    title: str
    observer: bool  # uses the nonlinear disturbance observer
    gain_params: tuple[str, ...]  # the parameters it reads
    make: Callable[[VehicleModel, Values], AttitudeController]
    retune: Callable[[AttitudeController, Values], None]


def _retune_pid(c: AttitudeController, v: Values) -> None:
    assert isinstance(c, NdoPid)
    c.set_gains(p.pid_gains(v))
    c.set_observer_gains(p.ndo_gains(v))


def _retune_bks(c: AttitudeController, v: Values) -> None:
    assert isinstance(c, NdoBks)
    c.set_gains(p.bks_gains(v))
    c.set_observer_gains(p.ndo_gains(v))


def _retune_cascade(c: AttitudeController, v: Values) -> None:
    assert isinstance(c, Cascade)
    c.set_gains(p.cascade_gains(v))


CONTROLLERS: tuple[ControllerEntry, ...] = (
    ControllerEntry(0, "ndo_pid", "NDO-PID (the paper's hybrid law)", True, _PID + _NDO,
                    lambda m, v: NdoPid(m, p.pid_gains(v), p.ndo_gains(v)), _retune_pid),
    ControllerEntry(1, "pid", "PID without the observer", False, _PID,
                    lambda m, v: Pid(m, p.pid_gains(v)), _retune_pid),
    ControllerEntry(2, "ndo_bks", "NDO-backstepping", True, ("BKS_C1", "BKS_C2") + _NDO,
                    lambda m, v: NdoBks(m, p.bks_gains(v), p.ndo_gains(v), omega_n_equiv=BKS_OMEGA_N_EQUIV),
                    _retune_bks),
    ControllerEntry(3, "cascade", "PX4-style quaternion P / rate PI cascade", False,
                    ("CAS_K_ATT", "CAS_K_RATE", "CAS_KI_RATE"),
                    lambda m, v: Cascade(m, p.cascade_gains(v)), _retune_cascade),
)
NAMES: tuple[str, ...] = tuple(e.name for e in CONTROLLERS)
_BY_NAME = {e.name: e for e in CONTROLLERS}
_BY_INDEX = {e.index: e for e in CONTROLLERS}

PARAMS = [
    ParamDef("ATT_CTRL", CONTROLLERS[0].index, min(_BY_INDEX), max(_BY_INDEX), "",
             "Attitude law: " + ", ".join(f"{e.index} {e.title}" for e in CONTROLLERS), INT32, in_flight=False),
]


def entry(key: str | int) -> ControllerEntry:
    """The entry for a name or an ATT_CTRL index (ValueError lists the known ones)."""
    e = _BY_NAME.get(key) if isinstance(key, str) else _BY_INDEX.get(int(key))
    if e is None:
        raise ValueError(f"unknown attitude controller {key!r}; known: "
                         + ", ".join(f"{c.index} {c.name}" for c in CONTROLLERS))
    return e


def default_values() -> dict[str, float]:
    """Every flight-control parameter at its declared default."""
    return {d.name: float(d.default) for d in (*p.PARAMS, *PARAMS)}


def make_attitude_controller(key: str | int, model: VehicleModel, values: Values | None = None) -> AttitudeController:
    v = default_values() if values is None else values
    return entry(key).make(model, v)


def make_flight_controller(key: str | int, model: VehicleModel, values: Values | None = None) -> FlightController:
    """The whole flight controller around the registered attitude law ``key``, gains from ``values``."""
    v = default_values() if values is None else values
    return FlightController(model, entry(key).make(model, v), p.altitude_gains(v), p.position_gains(v),
                            p.drag_per_mass(v))


def retune(fc: FlightController, key: str | int, values: Values) -> None:
    """Apply new gains to a flying controller without resetting its state (validate ``values`` first)."""
    entry(key).retune(fc.attitude, values)
    fc.altitude.set_gains(p.altitude_gains(values))
    fc.position.set_gains(p.position_gains(values))
    fc.set_drag(p.drag_per_mass(values))
