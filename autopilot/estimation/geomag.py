"""The autopilot's world magnetic model: the IGRF-13 (2020) centred dipole, used for the magnetic declination
(PX4 looks declination up from GPS in its WMM table; this is the degree-1 version of the same idea).

Computed in vector form, B = (a/r)³ [3 (m·r̂) r̂ − m] with the dipole moment m from the Gauss coefficients, in
Earth-centred coordinates, then rotated to NED; the simulator computes its field from the Gauss-coefficient
formulas, and tests/contract checks the two agree.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

G10_NT, G11_NT, H11_NT = -29404.8, -1450.9, 4652.5
EARTH_RADIUS_M: Final = 6378137.0


def field_ned_gauss(lat_deg: float, lon_deg: float, alt_m: float = 0.0) -> tuple[float, float, float]:
    """Dipole field (north, east, down) [gauss] at a point (spherical Earth, geodetic latitude as geocentric)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    # unit radial vector and the NED axes in ECEF
    cl, sl, co, so = math.cos(lat), math.sin(lat), math.cos(lon), math.sin(lon)
    r_hat = (cl * co, cl * so, sl)
    north = (-sl * co, -sl * so, cl)
    east = (-so, co, 0.0)
    # the potential a (a/r)² (g10 cosθ + g11 sinθ cosλ + h11 sinθ sinλ) is that of a dipole with moment m = (g11, h11, g10)
    m = (G11_NT, H11_NT, G10_NT)
    k = (EARTH_RADIUS_M / (EARTH_RADIUS_M + alt_m)) ** 3
    mr = sum(a * b for a, b in zip(m, r_hat))
    b = tuple(k * (3.0 * mr * r_hat[i] - m[i]) for i in range(3))
    bn = sum(a * c for a, c in zip(b, north))
    be = sum(a * c for a, c in zip(b, east))
    bd = -sum(a * c for a, c in zip(b, r_hat))
    return (bn * 1e-5, be * 1e-5, bd * 1e-5)


def declination_deg(lat_deg: float, lon_deg: float) -> float:
    """Magnetic declination [deg], east positive."""
    bn, be, _ = field_ned_gauss(lat_deg, lon_deg)
    return math.degrees(math.atan2(be, bn))
