"""The per-cycle records (plain classes on ``Record``) keep the value semantics they had as NamedTuples."""
from __future__ import annotations

import copy
import pickle

import pytest

from autopilot.commander.modes import ModeInputs
from autopilot.core.cycle import (ActuatorCommand, AllocationResult, FlightOutput, FlightSetpoint, ImuSample,
                                  StepResult, VehicleInputs)
from autopilot.core.record import Record
from autopilot.core.types import Event
from autopilot.navigation.navigator import NavOutput
from autopilot.navigation.tasks.base import TaskOutput


def _alloc(w: float = 1.0) -> AllocationResult:
    return AllocationResult((w, 2.0, 3.0), 0.1, 9.0, (0.0, 0.1, 0.0), 0.2, False, 1.0, 1.0, False)


def test_every_record_lists_the_fields_its_constructor_sets():
    # GIVEN each per-cycle record built by keyword from its _fields
    samples = [_alloc(), ActuatorCommand(5, (1.0, 2.0, 3.0), 0.1, True),
               StepResult(ActuatorCommand(5, (1.0, 2.0, 3.0), 0.1, True), (Event(5, 6, "hi"),), False),
               VehicleInputs(ImuSample(5, (0.0, 0.0, -9.8), (0.0, 0.0, 0.0))),
               FlightOutput((1.0, 2.0, 3.0), 0.1, 9.0, (0.0, 0.0, 0.0), _alloc(), (0.1, 0.0, 0.0), (0.1, 0.0, 0.0),
                            (0.0, 0.0, 0.0)),
               ModeInputs(*([True] * 11)), NavOutput(FlightSetpoint((0.0, 0.0, -1.0)), True, None, ()),
               TaskOutput(FlightSetpoint((0.0, 0.0, -1.0)), True)]
    for r in samples:
        cls = type(r)
        # WHEN it is rebuilt from its fields by name
        again = cls(**{f: getattr(r, f) for f in cls._fields})
        # THEN every field is an attribute, and the copy equals the original (no field left out of _fields)
        assert isinstance(r, Record) and again == r and hash(again) == hash(r), cls.__name__
        assert repr(r).startswith(cls.__name__ + "(") and all(f"{f}=" in repr(r) for f in cls._fields)


def test_records_compare_and_replace_like_namedtuples():
    # GIVEN two allocation results that differ in one field
    a, b = _alloc(1.0), _alloc(1.5)
    # THEN they differ, and _replace makes an equal copy without touching the original
    assert a != b and not (a == b)
    c = a._replace(rotor_speed_cmd=(1.5, 2.0, 3.0))
    assert c == b and a.rotor_speed_cmd == (1.0, 2.0, 3.0)
    assert a._asdict()["thrust"] == 9.0 and list(a._asdict()) == list(AllocationResult._fields)
    # an unknown field is an error, as with a NamedTuple
    with pytest.raises(TypeError, match="no field"):
        a._replace(thrust_n=1.0)
    # a record never equals a plain tuple of its values (no accidental tuple semantics)
    assert a != tuple(a._asdict().values())
    # defaults are those the NamedTuple had
    v = VehicleInputs(ImuSample(5, (0.0, 0.0, -9.8), (0.0, 0.0, 0.0)))
    assert (v.mag, v.baro, v.dt_s, v.gcs_age_s) == (None, None, 0.004, None)


def test_records_copy_and_pickle():
    # GIVEN a nested record (a flight output holding its allocation)
    f = FlightOutput((1.0, 2.0, 3.0), 0.1, 9.0, (0.0, 0.0, 0.0), _alloc(), (0.1, 0.0, 0.0), (0.1, 0.0, 0.0),
                     (0.0, 0.0, 0.0))
    # THEN deep copies and pickles are equal values (campaign workers and snapshots may carry them)
    assert copy.deepcopy(f) == f
    assert pickle.loads(pickle.dumps(f)) == f
