"""The controller table: every registered attitude law has the interface, flies the paper's scenario, and can be
re-tuned in flight without losing its state (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control import params as ctlparams
from autopilot.control import registry
from autopilot.control.attitude import AttitudeController
from autopilot.control.model import table1
from autopilot.vehicle.parameters import all_params
from simulator.environment import Environment
from trirotor_sitl.closed_loop import Scenario, run
from trirotor_sitl.inprocess import InProcessSitl

DECLARED = {d.name for d in all_params()}


def test_the_table_is_consistent_with_att_ctrl():
    # GIVEN the table WHEN its indices, names and the ATT_CTRL declaration are read
    idx = [e.index for e in registry.CONTROLLERS]
    att = next(d for d in registry.PARAMS if d.name == "ATT_CTRL")
    # THEN indices are 0..n-1, names unique, and ATT_CTRL's range and description cover exactly the table
    assert idx == list(range(len(idx))) and len(set(registry.NAMES)) == len(registry.NAMES)
    assert (att.min, att.max, att.default) == (0, len(idx) - 1, 0)
    assert all(f"{e.index} {e.title}" in att.description for e in registry.CONTROLLERS)
    assert registry.entry("ndo_pid") is registry.entry(0)
    with pytest.raises(ValueError, match="known: 0 ndo_pid"):
        registry.entry("lqr")


@pytest.mark.parametrize("name", registry.NAMES)
def test_every_controller_has_the_interface(name):
    e = registry.entry(name)
    # GIVEN its declared gain parameters WHEN it is built THEN they exist, and the object speaks the interface
    assert set(e.gain_params) <= DECLARED
    c = registry.make_attitude_controller(name, table1())
    assert isinstance(c, AttitudeController) and c.name == name
    m = c.update((0.0, 0.05, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.004)
    assert len(m) == 3 and all(math.isfinite(v) for v in m)
    c.feedback(m, False, 0.004)
    assert len(c.d_hat) == 3 and (c.ndo is not None) == e.observer
    c.reset()
    assert c.d_hat == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("name", registry.NAMES)
def test_every_controller_flies_the_papers_scenario(name):
    # GIVEN the paper's scenario with the torque disturbance, 15 s
    tr = run(Scenario(controller=name, duration_s=15.0))
    # THEN it never comes near the failure detector's 60° tilt and holds 1 m within 0.25 m after 10 s: a bound
    # every registered law must meet (PID without the observer is the weakest, ~26° pitch; the figures of each
    # law are in docs/paper/report.md), with finite commands throughout
    w = tr.t >= 10.0
    assert np.abs(tr.eta[:, :2]).max() < math.radians(60.0)
    assert np.abs(1.0 + tr.pos_ned[w, 2]).max() < 0.25
    assert np.isfinite(tr.rotor_cmd).all() and np.isfinite(tr.tilt_cmd).all()


@pytest.mark.parametrize("name", registry.NAMES)
def test_retuning_in_flight_keeps_the_integrators_and_the_observer_estimate(name):
    # GIVEN a controller that has integrated an error and (if it has one) estimated a disturbance
    v = registry.default_values()
    fc = registry.make_flight_controller(name, table1(), v)
    att = fc.attitude
    for k in range(300):
        m = att.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.02, -0.01, 0.0), 0.004)
        att.feedback((m[0] + 0.01, m[1] - 0.02, m[2]), False, 0.004)  # the plant does not do what was asked
    d_before = att.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.02, -0.01, 0.0), 0.004)
    d_hat, state = att.d_hat, list(getattr(att, "_int", []))
    # WHEN every one of its gains is changed to another valid value
    new = dict(v, ATT_OMEGA_N=6.5, NDO_L_ROLL=30.0, NDO_L_PITCH=28.0, NDO_L_YAW=26.0, BKS_C1=5.5, CAS_K_ATT=5.5,
               ALT_KP=5.0, POS_K=1.1)
    ctlparams.check(new, table1().tau_motor)
    registry.retune(fc, name, new)
    after = att.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.02, -0.01, 0.0), 0.004)
    # THEN the observer's estimate is continuous (same d̂ at the same η̇) and the integrators are kept
    assert att.d_hat == pytest.approx(d_hat, abs=1e-12)
    if att.ndo is not None:
        assert max(abs(x) for x in d_hat) > 1e-3  # there was something to keep
    assert list(getattr(att, "_int", [])) == pytest.approx(state)
    assert all(math.isfinite(x) for x in after) and d_before is not None
    assert fc.altitude.gains.kp == 5.0 and fc.position.gains.k_pos == 1.1


def test_a_param_set_mid_air_keeps_the_ndo_estimate():
    # GIVEN the full stack hovering under the paper's torque disturbance
    env = Environment().with_disturbance("torque")
    sitl = InProcessSitl(seed=5, env=env)
    assert sitl.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = sitl.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(1.0).result == 0
    sitl.run(6.0)
    before = v.snapshot().flight.d_hat
    # WHEN the observer gain is changed over the parameter protocol's path
    v.set_param("NDO_L_ROLL", 30.0)
    sitl.step()
    after = v.snapshot().flight.d_hat
    # THEN the estimate does not restart from zero: it moves by no more than one step's worth of the disturbance
    assert max(abs(x) for x in before) > 0.1
    assert max(abs(a - b) for a, b in zip(after, before)) < 0.2 * max(abs(x) for x in before)
