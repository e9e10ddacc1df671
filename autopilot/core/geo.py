"""Geodetic helpers of the autopilot (pure): a flat-earth map between WGS84 latitude/longitude and local
north/east metres around an origin. The simulator keeps its own copy (simulator/environment.py), checked against
this one in tests/contract."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

WGS84_A_M: Final = 6378137.0  # [m] semi-major axis
WGS84_E2: Final = 6.69437999014e-3  # [-] first eccentricity squared


class FlatEarth:
    """Flat-earth map between WGS84 (lat, lon) and local north/east [m] around an origin (fine within ~10 km)."""

    __slots__ = ("lat0_deg", "lon0_deg", "_m_per_rad_lat", "_m_per_rad_lon")

    def __init__(self, lat0_deg: float, lon0_deg: float) -> None:
        self.lat0_deg, self.lon0_deg = lat0_deg, lon0_deg
        s = math.sin(math.radians(lat0_deg))
        den = math.sqrt(1.0 - WGS84_E2 * s * s)
        self._m_per_rad_lat = WGS84_A_M * (1.0 - WGS84_E2) / (den * den * den)  # meridian radius [m]
        self._m_per_rad_lon = WGS84_A_M / den * math.cos(math.radians(lat0_deg))  # normal radius × cos φ0 [m]

    def to_ne(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Local (north, east) [m] of a geodetic point [deg]."""
        return (math.radians(lat_deg - self.lat0_deg) * self._m_per_rad_lat,
                math.radians(lon_deg - self.lon0_deg) * self._m_per_rad_lon)

    def to_geodetic(self, north_m: float, east_m: float) -> tuple[float, float]:
        """Geodetic (lat, lon) [deg] of a local (north, east) offset [m]."""
        return (self.lat0_deg + math.degrees(north_m / self._m_per_rad_lat),
                self.lon0_deg + math.degrees(east_m / self._m_per_rad_lon))
