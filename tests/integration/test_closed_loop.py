"""In-process closed loop (controllers + simulator core on true state, no sockets)."""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.control.registry import NAMES
from trirotor_sitl.closed_loop import Scenario, run


@pytest.mark.parametrize("controller", NAMES)
def test_attitude_and_altitude_converge_from_the_papers_initial_condition(controller):
    # GIVEN the paper's initial attitude (−0.01, 0.4, 0.01) rad at h = 0, reference 1 m, no disturbance
    trace = run(Scenario(controller=controller, disturbance="off", duration_s=12.0))
    # WHEN 12 s have passed
    end = trace.t > 10.0
    # THEN the attitude has converged to the references (roll to the trim roll φ*) and the altitude to 1 m
    err = np.abs(trace.eta_ref[end] - trace.eta[end]).max(axis=0)
    assert (err < 0.005).all(), err
    assert np.abs(trace.eta[end, 0] - trace.trim_roll).max() < 0.02
    assert np.abs(1.0 + trace.pos_ned[end, 2]).max() < 0.01
    assert not trace.saturated.any()


def test_ndo_pid_meets_the_reference_figures_in_the_primary_scenario():
    # GIVEN the paper's scenario with the eq. 34 torque disturbance
    ndo = run(Scenario(controller="ndo_pid"))
    pid = run(Scenario(controller="pid"))
    w = ndo.t >= 10.0

    def rms(tr):
        return np.sqrt(((tr.eta_ref[w] - tr.eta[w]) ** 2).mean(axis=0))

    # THEN the project's acceptance figures hold (reference figures of docs/model.md §9.3 and
    # docs/paper/report.md: 0.0283 / 0.0372 / 0.0065)
    r = rms(ndo)
    assert r[0] <= 0.035 and r[1] <= 0.045 and r[2] <= 0.010, r
    assert np.sqrt(((1.0 + ndo.pos_ned[w, 2]) ** 2).mean()) <= 0.005
    # AND the observer buys at least 5x less pitch error than the same PID without it
    assert rms(pid)[1] / r[1] >= 5.0
    # AND the NDO estimate tracks the true disturbance E J⁻¹ d_τ (correlation ≥ 0.99 on every axis)
    for axis in range(3):
        c = np.corrcoef(ndo.d_hat[w, axis], ndo.d_true[w, axis])[0, 1]
        assert c >= 0.99, (axis, c)
