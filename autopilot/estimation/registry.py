"""The estimators the autopilot can fly on, by name: one table, :data:`ESTIMATORS`, that the app picks from.

Each entry has a one-line description (for ``--help`` and logs) and a factory ``make(params)`` that builds a fresh
estimator from :class:`~autopilot.estimation.params.EstimatorParams`. Every estimator offers the interface of
:class:`StateEstimator` (the one :class:`~autopilot.estimation.estimator.Estimator` has), so the vehicle does not
care which one it got. To add one: write it, add a row. The table is read-only (no mutable module state).
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Callable, Mapping, NamedTuple, Protocol, runtime_checkable

from autopilot.core.cycle import BaroSample, ImuSample, MagSample, VehicleEstimate
from autopilot.core.topics import GpsSample
from autopilot.estimation.estimator import Estimator
from autopilot.estimation.params import EstimatorParams


@runtime_checkable
class StateEstimator(Protocol):
    """What the vehicle needs from an estimator (see :class:`~autopilot.estimation.estimator.Estimator`)."""

    def push_imu(self, s: ImuSample) -> None: ...
    def push_mag(self, s: MagSample) -> None: ...
    def push_baro(self, s: BaroSample) -> None: ...
    def push_gps(self, s: GpsSample) -> None: ...
    def estimate(self, now_us: int) -> VehicleEstimate: ...
    def reset(self) -> None: ...
    def set_gyro_bias(self, bias_frd: tuple[float, float, float]) -> None: ...  # a gyro calibration [rad/s]

    def realign(self) -> None: ...  # a sensor calibration changed: the attitude starts over from the still vehicle

    @property
    def rejected(self) -> dict[str, int]: ...

    @property
    def resets(self) -> dict[str, int]: ...

    @property
    def aligning(self) -> bool: ...


class EstimatorEntry(NamedTuple):
    description: str  # one line, for help texts and logs
    make: Callable[[EstimatorParams], StateEstimator]  # a fresh estimator from validated-or-not params


ESTIMATORS: Mapping[str, EstimatorEntry] = MappingProxyType({
    "complementary": EstimatorEntry(
        description="Mahony complementary attitude filter with gyro bias + per-axis third-order complementary "
                    "position filters with delayed GPS and barometer fusion",
        make=Estimator),
})


def make_estimator(name: str, params: EstimatorParams | None = None) -> StateEstimator:
    """A fresh estimator of the registered kind ``name`` (default parameters when params is None).

    Raises ValueError naming the known estimators for an unknown name, and for impossible parameters.
    """
    entry = ESTIMATORS.get(name)
    if entry is None:
        raise ValueError(f"unknown estimator {name!r}; known: {', '.join(sorted(ESTIMATORS))}")
    return entry.make(params if params is not None else EstimatorParams())
