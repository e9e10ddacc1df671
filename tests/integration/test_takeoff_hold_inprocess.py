"""PX4's "Takeoff and hold position" (test_multicopter_basics.cpp; tests/sitl/test_px4_multicopter_basics.py flies it
over MAVLink) by the whole stack in one process, with issue 22's margin: the worst altitude deviation at most 0.15 m
(PX4's limit is 0.25 m) on every seed, at the launcher's default wind, gusts and sensor noise.

PX4's check: take off to 10 m (MIS_TAKEOFF_ALT, NAV_TAKEOFF without an altitude), wait until the estimate is within
0.35 m of 10 m, read the estimated down position there, then for 60 s every sample must stay within the limit of it.
The tester reads that reference some time after the estimate first came within 0.35 m: its poll and the telemetry
round trips take 1 to 4 s of vehicle time at the SITL's speed factor 4 (3.9 s in a recorded run; PX4's own tester
polls every 0.3 s of wall time at its speed factor). At the very first cycle inside 0.35 m the vehicle is still
climbing, 0.35 m below the target, which no takeoff that ends at 10 m can pass; so the reference is taken at each of
1, 2, 3 and 4 s after that cycle, and every one of them must hold. Deviations are checked on every control cycle
(the tester's 10 Hz samples are a subset), on the estimate as PX4 does, and on the truth against 10 m.
"""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.core.topics import Mode
from simulator.environment import Environment, Wind
from trirotor_sitl.inprocess import STEP_US, InProcessSitl

ALT_M, WAIT_TOL_M, DELAY_S = 10.0, 0.35, 60.0  # PX4's takeoff_altitude, altitude_tolerance + 0.1, delay_seconds
MARGIN_M = 0.15  # issue 22: the worst deviation with a margin under PX4's 0.25 m
REF_DELAYS_S = (1.0, 2.0, 3.0, 4.0)  # when the SITL's tester reads its reference, after the first cycle in 0.35 m
SEEDS = range(6)
# The launcher's defaults (trirotor_sitl/launcher.py --wind, --gust: half of it vertical, as the simulator applies it)
ENV = Environment(wind=Wind(steady_ned=(0.5, 0.3, 0.0), gust_sigma=(0.2, 0.2, 0.1)))


def _fly(seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(estimated down [m], true down [m], index of the first cycle within 0.35 m of 10 m) of every cycle from the
    takeoff until 60 s after the last reference."""
    s = InProcessSitl(seed=seed, env=ENV, params={"MIS_TAKEOFF_ALT": ALT_M})
    v = s.vehicle
    assert s.run_until(lambda s: v.time_us > 0 and not v.prearm_failures(), 60.0)  # wait_until_ready
    s.run(1.0)  # "necessary for the takeoff altitude to be applied properly"
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(None).result == 0
    est: list[float] = []
    truth: list[float] = []
    first = -1
    end = -1
    while end < 0 or len(est) < end:
        s.step()
        est.append(v.snapshot().estimate.pos_ned[2])
        truth.append(s.core.truth().pos_ned[2])
        if first < 0 and abs(ALT_M + est[-1]) <= WAIT_TOL_M:
            first = len(est) - 1
            end = first + round((max(REF_DELAYS_S) + DELAY_S) * 1e6 / STEP_US) + 1
        assert len(est) * STEP_US < 40e6 or first >= 0, "not within 0.35 m of 10 m after 40 s"
    assert v.snapshot().mode is Mode.HOLD
    return np.array(est), np.array(truth), first


@pytest.mark.parametrize("seed", SEEDS)
def test_takeoff_and_hold_position_stays_within_0_15_m_of_where_the_check_began(seed):
    # GIVEN the launcher's default wind, gusts and sensor noise, MIS_TAKEOFF_ALT 10 m
    # WHEN PX4's "Takeoff and hold position" is flown: takeoff, then 60 s of hold from the tester's reference
    est, truth, first = _fly(seed)
    n = round(DELAY_S * 1e6 / STEP_US)
    worst, worst_truth = {}, 0.0
    for d in REF_DELAYS_S:
        i = first + round(d * 1e6 / STEP_US)
        worst[d] = float(np.abs(est[i:i + n + 1] - est[i]).max())
        worst_truth = max(worst_truth, float(np.abs(-truth[i:i + n + 1] - ALT_M).max()))
    # THEN wherever within 1-4 s the tester reads its reference, the estimate stays within 0.15 m of it for 60 s
    assert max(worst.values()) <= MARGIN_M, {f"ref +{d:g} s": round(w, 3) for d, w in worst.items()}
    # AND in truth the vehicle stays within 0.15 m of 10 m over those windows
    assert worst_truth <= MARGIN_M, worst_truth
