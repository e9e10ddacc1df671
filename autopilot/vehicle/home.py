"""Home and the local frame (pure): the flat-earth origin (fixed at the estimator's first good fix), the home
position (set at the first valid position estimate, moved by DO_SET_HOME) and the mapping of WGS84 points —
goto targets, plan items — into local NED.

The vehicle owns one ``HomeFrame`` and updates it every cycle with the estimate; the requests, the plans and the
mission read it. Altitudes are AMSL unless a name says otherwise; the local frame's D is measured from the
estimator's origin altitude.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.core.cycle import VehicleEstimate
from autopilot.core.geo import FlatEarth
from autopilot.core.rotation import finite
from autopilot.core.topics import MissionItem
from autopilot.core.types import ZERO3, Vec3
from autopilot.navigation.plan import item_position


class HomeFrame:
    def __init__(self) -> None:
        self.origin: FlatEarth | None = None  # the local frame's map, fixed from the first good fix
        self.home: tuple[float, float, float] | None = None  # (lat [deg], lon [deg], alt AMSL [m])
        self.est: VehicleEstimate | None = None  # the latest estimate (its origin altitude anchors D)

    def update(self, est: VehicleEstimate) -> bool:
        """The cycle's estimate: fix the origin at the first good fix and home at the first valid position.
        True when home was set by this call."""
        self.est = est
        if self.origin is None and finite(est.origin_lat_deg):
            self.origin = FlatEarth(est.origin_lat_deg, est.origin_lon_deg)
        if self.home is None and est.health.position_ok and finite(est.origin_lat_deg):
            self.home = (est.origin_lat_deg, est.origin_lon_deg, est.origin_alt_m)
            return True
        return False

    def reset(self) -> None:
        """The world was reset (the simulator's reset): no origin, no home, no estimate until the next fix."""
        self.origin, self.home, self.est = None, None, None

    def set(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        """Move home (DO_SET_HOME, a location already validated)."""
        self.home = (lat_deg, lon_deg, alt_amsl_m)

    def here(self) -> tuple[float, float, float] | None:
        """(lat [deg], lon [deg], alt AMSL [m]) of the vehicle now, None without a position yet."""
        e = self.est
        if e is None or self.origin is None:
            return None
        lat, lon = self.origin.to_geodetic(e.pos_ned[0], e.pos_ned[1])
        return lat, lon, e.origin_alt_m - e.pos_ned[2]

    def home_ned(self) -> Vec3:
        """[m] home in the local frame (the origin until home is known)."""
        if self.home is None or self.origin is None or self.est is None:
            return ZERO3
        n, e = self.origin.to_ne(self.home[0], self.home[1])
        return (n, e, -(self.home[2] - self.est.origin_alt_m))

    def home_alt(self) -> float:
        """[m AMSL] home's altitude (the estimator's origin until home is known; 0 before any estimate)."""
        if self.home is not None:
            return self.home[2]
        return self.est.origin_alt_m if self.est is not None else 0.0

    def to_ned(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> Vec3:
        """[m] a WGS84 point in the local frame (NaN components stay NaN; all NaN without an origin yet)."""
        if self.origin is None or self.est is None:
            return (math.nan, math.nan, math.nan)
        n, e = self.origin.to_ne(lat_deg, lon_deg) if math.isfinite(lat_deg + lon_deg) else (math.nan, math.nan)
        return (n, e, -(alt_amsl_m - self.est.origin_alt_m))

    def item_ned(self, it: MissionItem) -> Vec3:
        """[m] a positional plan item in the local frame, relative altitudes above home as it is now."""
        lat, lon, alt = item_position(it, self.home_alt())
        return self.to_ned(lat, lon, alt if math.isfinite(alt) else math.nan)
