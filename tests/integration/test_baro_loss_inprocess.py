"""Barometer lost in flight, the whole stack in one process, judged on truth (GIVEN / WHEN / THEN): PX4's EKF2
falls back to GPS height and the flight goes on ("Continue on baro lost during mission"); before this the
height became invalid and the vehicle landed (issue 22)."""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.core.topics import Mode
from simulator.faults import TYPE_OFF, TYPE_OK, TYPE_STUCK, UNIT_BARO
from trirotor_sitl.inprocess import InProcessSitl

ALT_M = 5.0
# GPS height error while it is the reference: the receiver's vertical bias (σ 0.5 m, τ 300 s,
# simulator/sensors/gps.py) drifts by about 0.5 √(2 · 30 / 300) = 0.22 m (1σ) over a 30 s outage from the value the
# offset was learnt at, plus white noise averaged by the 1 s vertical filter: 0.6 m is about 3σ.
OUTAGE_TOL_M = 0.6
# A stuck barometer is found by disagreement: GPS and barometric heights more than 1 m apart (hgt_disagree_m) for
# 1 s (hgt_disagree_s); meanwhile the frozen height hides the vehicle's sinking (measured here: about 0.6 m/s),
# so it may be 1 m + 0.6 m/s · 1 s off before the GPS height takes over, plus the GPS height's 0.4 m (2σ).
STUCK_TOL_M = 1.0 + 0.6 * 1.0 + 0.4


def _hover(**params) -> InProcessSitl:
    s = InProcessSitl(seed=4, params=params)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(ALT_M).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD and s.time_us > 30e6, 40.0)
    return s


def _fly(s: InProcessSitl, seconds: float) -> tuple[np.ndarray, list[Mode], list[bool]]:
    """(true height [m], modes, height_ok) at every step for ``seconds``."""
    h, modes, ok = [], [], []
    t_end = s.time_us + seconds * 1e6
    while s.time_us < t_end:
        s.step()
        snap = s.vehicle.snapshot()
        h.append(-s.core.truth().pos_ned[2])
        modes.append(snap.mode)
        ok.append(bool(snap.estimate and snap.estimate.health.height_ok))
    return np.array(h), modes, ok


@pytest.mark.slow
@pytest.mark.parametrize("ftype,tol", [(TYPE_OFF, OUTAGE_TOL_M), (TYPE_STUCK, STUCK_TOL_M)], ids=["off", "stuck"])
def test_a_lost_or_stuck_barometer_in_hover_falls_back_to_gps_height_and_flies_on(ftype, tol):
    # GIVEN a vehicle holding 5 m on the barometer (EKF2_HGT_REF 0)
    s = _hover()
    # WHEN the barometer is lost (or stuck) for 30 s, then comes back
    s.core.inject_fault(UNIT_BARO, ftype, 0)
    h, modes, ok = _fly(s, 30.0)
    s.core.inject_fault(UNIT_BARO, TYPE_OK, 0)
    h2, modes2, ok2 = _fly(s, 10.0)
    # THEN the height stays valid, the vehicle holds (no "estimator unhealthy" landing), and the true height
    # stays within the GPS height's error of 5 m, before and after the barometer returns
    assert all(ok + ok2), "height invalid during the outage"
    assert set(modes + modes2) == {Mode.HOLD}, set(modes + modes2)
    assert np.abs(h - ALT_M).max() <= tol, np.abs(h - ALT_M).max()
    assert np.abs(h2 - ALT_M).max() <= tol, np.abs(h2 - ALT_M).max()


@pytest.mark.slow
def test_gps_as_the_height_reference_holds_height():
    # GIVEN EKF2_HGT_REF = 1 (GPS, PX4's default) WHEN the vehicle hovers 30 s at 5 m
    s = _hover(EKF2_HGT_REF=1)
    h, modes, ok = _fly(s, 30.0)
    # THEN it holds within the GPS height's error (its bias is the reference error here, σ 0.5 m: 3σ 1.5 m)
    assert all(ok) and set(modes) == {Mode.HOLD}
    assert np.abs(h - ALT_M).max() <= 1.5, np.abs(h - ALT_M).max()


@pytest.mark.slow
def test_a_stuck_barometer_in_gps_height_mode_never_pulls_the_height_back_and_the_vehicle_lands():
    # GIVEN a vehicle holding 10 m with GPS as the height reference (EKF2_HGT_REF 1), its barometer stuck there
    s = InProcessSitl(seed=2, params={"EKF2_HGT_REF": 1})
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(10.0).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD, 40.0)
    s.core.inject_fault(UNIT_BARO, TYPE_STUCK, 0)
    s.run(5.0)
    # WHEN it returns and lands
    assert v.requests.set_mode(Mode.RTL).result == 0
    err = []
    for _ in range(round(60.0 / 0.004)):
        s.step()
        e = v.snapshot().estimate
        err.append(abs(e.pos_ned[2] - s.core.truth().pos_ned[2]))
        if not v.snapshot().armed:
            break
    # THEN it lands and disarms within a minute, its height estimate within the GPS height's error of the truth the
    # whole way down (before: once the stuck barometer's rejections timed out, the height was reset to it, 10 m up,
    # and the vehicle sat on the ground believing it hovered)
    assert not v.snapshot().armed and abs(s.core.truth().pos_ned[2]) < 0.1
    assert max(err) <= STUCK_TOL_M, max(err)
