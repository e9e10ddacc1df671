"""Health: freshness, attitude convergence, the combined flags (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest

from autopilot.estimation.health import AttitudeConvergence, estimator_health, fresh

DT = 0.004  # [s]


def conv() -> AttitudeConvergence:
    return AttitudeConvergence(ok_rad=0.03, fail_rad=0.35, converge_s=3.0)


def run(c: AttitudeConvergence, seconds: float, tilt: float, heading: float = 0.0, fresh_: bool = True) -> None:
    for _ in range(round(seconds / DT)):
        c.update(DT, tilt, heading, fresh_)


def test_fresh_is_inclusive_of_the_timeout():
    # GIVEN a last sample at 1 s and a 0.5 s timeout / THEN fresh up to and including 1.5 s, never when unknown
    assert fresh(1_000_000, 1_500_000, 500_000)
    assert not fresh(1_000_000, 1_500_001, 500_000)
    assert not fresh(None, 0, 500_000)


def test_convergence_needs_converge_s_of_small_residuals_with_a_fresh_heading():
    # GIVEN a tracker / WHEN the residuals are small for 2.9 s / THEN not yet converged
    c = conv()
    run(c, 2.9, tilt=0.01, heading=-0.02)
    assert not c.converged
    # WHEN 0.2 s more / THEN converged (3 s in total)
    run(c, 0.2, tilt=0.01, heading=-0.02)
    assert c.converged


@pytest.mark.parametrize("tilt, heading, heading_fresh", [(0.05, 0.0, True), (0.01, 0.05, True),
                                                          (0.01, 0.0, False)])
def test_one_bad_correction_restarts_the_convergence_timer(tilt, heading, heading_fresh):
    # GIVEN 2.9 s of good corrections
    c = conv()
    run(c, 2.9, tilt=0.01)
    # WHEN one correction has a large tilt or heading residual or a stale heading, then good ones resume
    c.update(DT, tilt, heading, heading_fresh)
    run(c, 2.9, tilt=0.01)
    # THEN 2.9 s after it, still not converged: the count restarted
    assert not c.converged
    run(c, 0.2, tilt=0.01)
    assert c.converged


def test_convergence_is_lost_after_converge_s_of_large_tilt_residual():
    # GIVEN a converged tracker
    c = conv()
    run(c, 3.1, tilt=0.0)
    assert c.converged
    # WHEN the tilt residual is moderate (between ok and fail) / THEN it stays converged
    run(c, 10.0, tilt=0.2)
    assert c.converged
    # WHEN it exceeds fail_rad for 2.9 s / THEN still converged; after 3 s, not
    run(c, 2.9, tilt=0.4)
    assert c.converged
    run(c, 0.2, tilt=0.4)
    assert not c.converged
    c.reset()
    assert not c.converged


def test_combined_flags():
    # GIVEN everything valid / THEN all_ok
    ok = dict(initialised=True, converged=True, aligned=True, imu_ok=True, mag_ok=True, baro_ok=True, gps_ok=True,
              height_valid=True, position_valid=True)
    assert estimator_health(**ok).all_ok
    # WHEN the IMU is stale / THEN attitude, height and position all go, the sensor flags stay
    h = estimator_health(**{**ok, "imu_ok": False})
    assert not (h.attitude_ok or h.height_ok or h.position_ok) and h.mag_ok and h.baro_ok and h.gps_ok
    # WHEN the attitude is not initialised / THEN nothing derived from it is valid
    h = estimator_health(**{**ok, "initialised": False})
    assert not (h.attitude_ok or h.height_ok or h.position_ok)
    # WHEN only convergence, height or position is missing / THEN only its flag goes
    assert _derived(estimator_health(**{**ok, "converged": False})) == (False, True, True)  # lost in flight
    # AND before the first convergence (not aligned) neither height nor position is valid: nothing reports a
    # position a vehicle could not yet arm on
    assert _derived(estimator_health(**{**ok, "converged": False, "aligned": False})) == (False, False, False)
    assert _derived(estimator_health(**{**ok, "height_valid": False})) == (True, False, True)
    assert _derived(estimator_health(**{**ok, "position_valid": False})) == (True, True, False)
    # AND a sensor's own flag does not clear the state's validity (gps_ok False: position still valid)
    assert estimator_health(**{**ok, "gps_ok": False}).position_ok


def _derived(h) -> tuple[bool, bool, bool]:
    """(attitude_ok, height_ok, position_ok): the flags derived from the states."""
    return (h.attitude_ok, h.height_ok, h.position_ok)
