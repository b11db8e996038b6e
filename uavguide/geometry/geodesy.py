"""Local NED <-> geodetic conversion around a home point (WGS-84).

Two ways, for two needs: :func:`ned_to_geodetic` / :func:`geodetic_to_ned` are exact (pymap3d,
through ECEF), for maps and logs; :func:`tangent_plane_radii_m` gives the radii of curvature at
home for the small-offset plane the simulated vehicles fly on (north = dlat x R_N, east = dlon x
R_E cos lat: below 1 mm from the exact conversion over the few km a mission spans), which is
cheap enough for every physics step.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pymap3d

from uavguide.geometry.arrays import FloatArray
from uavguide.geometry.constants import WGS84_A_M, WGS84_E2

if TYPE_CHECKING:                 # numpy.typing costs about 0.2 s to import: annotations only
    import numpy.typing as npt


def tangent_plane_radii_m(lat0_deg: float) -> tuple[float, float]:
    """(R_north, R_east) in metres per radian at geodetic latitude ``lat0_deg``: the meridian
    radius of curvature, and the prime-vertical radius times cos(lat), so that a small step of
    dlat, dlon (rad) is (dlat R_north, dlon R_east) metres north and east."""
    lat0 = math.radians(lat0_deg)
    w = math.sqrt(1.0 - WGS84_E2 * math.sin(lat0) ** 2)
    return WGS84_A_M * (1.0 - WGS84_E2) / w ** 3, WGS84_A_M / w * math.cos(lat0)


def ned_to_geodetic(north_m: npt.ArrayLike, east_m: npt.ArrayLike, down_m: npt.ArrayLike, lat0_deg: float,
                    lon0_deg: float, alt0_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return (lat_deg, lon_deg, alt_m) arrays for NED offsets from the home point."""
    lat, lon, alt = pymap3d.ned2geodetic(np.asarray(north_m, float), np.asarray(east_m, float),
                                         np.asarray(down_m, float), lat0_deg, lon0_deg, alt0_m)
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def geodetic_to_ned(lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike, alt_m: npt.ArrayLike, lat0_deg: float,
                    lon0_deg: float, alt0_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return (north_m, east_m, down_m) of geodetic points relative to the home point."""
    n, e, d = pymap3d.geodetic2ned(np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                                   np.asarray(alt_m, float), lat0_deg, lon0_deg, alt0_m)
    return np.asarray(n), np.asarray(e), np.asarray(d)
