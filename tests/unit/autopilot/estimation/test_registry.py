"""Estimator registry: the table, the factory, unknown names (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest

from autopilot.estimation import ESTIMATORS, Estimator, EstimatorParams, make_estimator
from autopilot.estimation.registry import StateEstimator


def test_the_table_lists_todays_filter_as_complementary():
    # GIVEN the registry / THEN it has exactly one entry, described, whose factory builds the Estimator
    assert list(ESTIMATORS) == ["complementary"]
    entry = ESTIMATORS["complementary"]
    assert entry.description.strip()
    params = EstimatorParams(gravity=9.81)
    est = entry.make(params)
    assert isinstance(est, Estimator) and isinstance(est, StateEstimator) and est.params is params


def test_make_estimator_builds_fresh_instances_with_defaults_or_the_given_params():
    # WHEN built twice without params / THEN two independent estimators on default parameters
    a, b = make_estimator("complementary"), make_estimator("complementary")
    assert a is not b and a.params == EstimatorParams()
    # AND impossible parameters are refused by name
    with pytest.raises(ValueError, match="tau_z"):
        make_estimator("complementary", EstimatorParams(tau_z=-1.0))


def test_unknown_name_lists_the_known_ones():
    # WHEN an unregistered estimator is asked for / THEN ValueError naming it and every known name
    with pytest.raises(ValueError, match=r"'ekf'.*complementary"):
        make_estimator("ekf")


def test_the_table_is_read_only():
    # GIVEN the table / WHEN someone tries to register at run time / THEN refused (no mutable module state)
    with pytest.raises(TypeError):
        ESTIMATORS["other"] = ESTIMATORS["complementary"]  # type: ignore[index]
