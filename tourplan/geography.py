"""Where a mission lies on the Earth: a local metric frame centred on it (pyproj).

Planning happens in metres; a geolocated mission carries a `GeoFrame` that maps its local
x, y (metres east and north of the frame's origin) to WGS84 longitude and latitude and back.
The frame is azimuthal equidistant about the origin: distances from the origin are exact, and
the distance between any two points within `MAX_FRAME_RADIUS` of it stays within 0.07 % of the
geodesic (measured against pyproj.Geod: the error grows as r^2 / 6R^2, 0.066 % at 400 km,
0.10 % at 500 km).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import InputError

__all__ = ["GeoFrame", "MAX_FRAME_RADIUS", "projected_crs", "crs_to_lonlat"]

# Every point of a geolocated mission must lie this close to the frame's origin (metres of
# geodesic distance, which the azimuthal-equidistant x, y keep exactly): a mission up to about
# 800 km across, whose distances in the frame are then within 0.07 % of the geodesic.
MAX_FRAME_RADIUS = 400e3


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

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lat) and abs(self.lat) <= 90):
            raise InputError(f"origin latitude {self.lat!r} must be within +-90 degrees")
        if not (np.isfinite(self.lon) and abs(self.lon) <= 180):
            raise InputError(f"origin longitude {self.lon!r} must be within +-180 degrees")

    @classmethod
    def centred_on(cls, lonlat: np.ndarray) -> GeoFrame:
        """The frame whose origin is the points' centroid on the sphere: the mean of their
        unit vectors, brought back to the surface (robust across the antimeridian and at the
        poles, where a mean of degrees is not)."""
        lon, lat = np.radians(np.asarray(lonlat, dtype=float).reshape(-1, 2)).T
        mean = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon),
                         np.sin(lat)]).mean(axis=1)
        if np.linalg.norm(mean) < 1e-9:  # points spread around the globe: no centre
            raise InputError("the mission's points surround the Earth: it has no centre")
        centre_lat = np.degrees(np.arctan2(mean[2], np.hypot(mean[0], mean[1])))
        centre_lon = np.degrees(np.arctan2(mean[1], mean[0]))
        return cls(float(centre_lat), float(centre_lon))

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

    def to_dict(self) -> dict:
        """How plan.json records the frame."""
        return {"lat": self.lat, "lon": self.lon, "projection": "azimuthal equidistant, WGS84",
                "x": "metres east of the origin", "y": "metres north of the origin"}


def projected_crs(text: str):
    """The pyproj CRS that `--crs` names (e.g. EPSG:32631, a UTM zone); InputError for an
    unknown one and for a geographic CRS, whose x, y would be degrees."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_user_input(text)
    except CRSError:
        raise InputError(f"--crs {text!r} is not a coordinate reference system pyproj knows "
                         "(e.g. EPSG:32631)") from None
    if not crs.is_projected:
        raise InputError(f"--crs {text!r} is not a projected CRS (its coordinates are not "
                         "metres east and north): give lat, lon columns instead")
    return crs


def crs_to_lonlat(crs, xy: np.ndarray) -> np.ndarray:
    """(n, 2) x, y in a projected CRS (easting, northing) -> (n, 2) longitude, latitude;
    non-finite rows where the point lies outside what the projection can invert."""
    from pyproj import Transformer

    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(xy[:, 0],
                                                                                xy[:, 1])
    return np.column_stack([lon, lat])
