"""Land detector (pure; PX4's land_detector module): the vehicle is landed while it is low and slow for
LNDMC_TRIG_TIME and the flight task does not want to be in the air; it is airborne again once it has climbed
clear of the ground while the task wants to fly.

"Low" is either near the home height or, as PX4's ground contact, a descent commanded by velocity (a landing: no
height target, a downward velocity setpoint) that does not happen: the vehicle stands still vertically and
horizontally. The second does not depend on how well the height is known: with a GPS height (a barometer lost or
stuck) the estimate may sit half a metre above the ground after touchdown."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Final, NamedTuple

from autopilot.core.cycle import VehicleEstimate


DESCENT_FACTOR: Final = 1.5  # a commanded descent faster than this × LNDMC_Z_VEL_MAX that does not happen: contact


class LandDetectorParams(NamedTuple):
    low_m: float = 0.10  # [m] above the ground (home height): below this the vehicle may be on the ground
    z_vel_max: float = 0.15  # [m/s] LNDMC_Z_VEL_MAX
    trig_time_s: float = 1.0  # [s] LNDMC_TRIG_TIME
    xy_vel_max: float = 1.5  # [m/s] LNDMC_XY_VEL_MAX (PX4's default): no ground contact while moving faster


class LandDetector:
    def __init__(self, p: LandDetectorParams = LandDetectorParams()) -> None:
        self.p = p
        self.landed = True
        self.touchdown_us: int | None = None  # when the vehicle became low and slow before the landing
        self._low_since_us: int | None = None

    @property
    def maybe_landed(self) -> bool:
        """Low and slow now (the landing is being confirmed)."""
        return self._low_since_us is not None

    def update(self, now_us: int, est: VehicleEstimate, height_m: float, wants_air: bool,
               descent_sp_mps: float = 0.0) -> str:
        """Advance one cycle; "landed" / "airborne" when the verdict changes, else "". ``descent_sp_mps`` [m/s]:
        the downward velocity the flight task commands without a height target this cycle (0 or NaN: none). It
        counts as a descent above DESCENT_FACTOR · LNDMC_Z_VEL_MAX, so that a vehicle that follows it is never
        "still" (PX4's _in_descend: 1.1 ×; a wider margin here)."""
        p = self.p
        v = est.vel_ned
        still = abs(v[2]) < p.z_vel_max
        contact = (descent_sp_mps > DESCENT_FACTOR * p.z_vel_max and still
                   and v[0] * v[0] + v[1] * v[1] < p.xy_vel_max * p.xy_vel_max)
        low = (height_m < p.low_m and still) or contact
        if low and not wants_air:
            if self._low_since_us is None:
                self._low_since_us = now_us
            if not self.landed and now_us - self._low_since_us >= p.trig_time_s * 1e6:
                self.landed, self.touchdown_us = True, self._low_since_us  # disarm counts from the touchdown
                return "landed"
        else:
            self._low_since_us = None
        if self.landed and wants_air and height_m > 2 * p.low_m:
            self.landed, self.touchdown_us = False, None
            return "airborne"
        return ""

    def configure(self, p: LandDetectorParams) -> None:
        """New thresholds (LNDMC_*), in force from the next update."""
        self.p = p

    def reset(self) -> None:
        """On the ground again (a simulator reset)."""
        self.landed, self.touchdown_us, self._low_since_us = True, None, None
