"""Local NED <-> geodetic conversion around a home point (WGS-84, via pymap3d)."""

from __future__ import annotations

import numpy as np
import pymap3d


def ned_to_geodetic(north_m, east_m, down_m, lat0_deg: float, lon0_deg: float, alt0_m: float):
    """Return (lat_deg, lon_deg, alt_m) arrays for NED offsets from the home point."""
    lat, lon, alt = pymap3d.ned2geodetic(np.asarray(north_m, float), np.asarray(east_m, float),
                                         np.asarray(down_m, float), lat0_deg, lon0_deg, alt0_m)
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def geodetic_to_ned(lat_deg, lon_deg, alt_m, lat0_deg: float, lon0_deg: float, alt0_m: float):
    """Return (north_m, east_m, down_m) of geodetic points relative to the home point."""
    n, e, d = pymap3d.geodetic2ned(np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                                   np.asarray(alt_m, float), lat0_deg, lon0_deg, alt0_m)
    return np.asarray(n), np.asarray(e), np.asarray(d)
