"""Where a mission lies on the Earth: a local metric frame centred on it (pyproj).

Planning happens in metres; a geolocated mission carries a `GeoFrame` that maps its local
x, y (metres east and north of the frame's origin) to WGS84 longitude and latitude and back.
The frame is azimuthal equidistant about the origin: distances from the centre are exact and
others stay within 0.1 % of the geodesic over missions a few tens of kilometres wide.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["GeoFrame"]


@lru_cache(maxsize=16)
def _transformers(lat: float, lon: float):
    """(to local, to WGS84) transformers, cached outside the frame so that frames pickle."""
    from pyproj import CRS, Transformer  # pyproj only for geolocated missions

    local = CRS.from_proj4(f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} "
                           "+x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs")
    return (Transformer.from_crs("EPSG:4326", local, always_xy=True),
            Transformer.from_crs(local, "EPSG:4326", always_xy=True))


@dataclass(frozen=True)
class GeoFrame:
    """The local azimuthal-equidistant frame with its origin at (lat, lon), degrees (WGS84)."""

    lat: float
    lon: float

    def to_lonlat(self, xy: np.ndarray) -> np.ndarray:
        """(n, 2) local metres -> (n, 2) longitude, latitude in degrees."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        lon, lat = _transformers(self.lat, self.lon)[1].transform(xy[:, 0], xy[:, 1])
        return np.column_stack([lon, lat])

    def from_lonlat(self, lonlat: np.ndarray) -> np.ndarray:
        """(n, 2) longitude, latitude in degrees -> (n, 2) local metres."""
        lonlat = np.asarray(lonlat, dtype=float).reshape(-1, 2)
        x, y = _transformers(self.lat, self.lon)[0].transform(lonlat[:, 0], lonlat[:, 1])
        return np.column_stack([x, y])
