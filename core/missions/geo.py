"""Latitude/longitude <-> a local metric frame (x east, y north, metres) around an origin.

The frame is the local tangent plane of the WGS84 ellipsoid at the origin (ENU):

* forward: geodetic (lat, lon, h = 0) -> ECEF -> ENU by the exact rotation at the origin, then the up
  component u is dropped: (x, y) = (e, n). This is the orthographic projection of the ellipsoid onto the
  tangent plane along the origin's vertical.
* inverse, closed form: the point (x, y) lifted along the origin's up vector, origin + x E + y N + u U,
  meets the ellipsoid where a quadratic in u vanishes; its root nearest the plane is taken and the ECEF
  point, which lies on the ellipsoid, gives tan(lat) = Z / ((1 - e^2) sqrt(X^2 + Y^2)) exactly.
  No iteration: the inverse is exact up to floating-point rounding.

Error bound. The rotation is exact; all the error is in dropping u, i.e. the Earth's curvature. A point at a
distance s from the origin sits u ~ -s^2 / (2 R) below the plane (R ~ 6371 km): 0.5 m at 2.5 km, 2.0 m at
5 km, 7.9 m at 10 km. Horizontally the projection shrinks radial distances only: a point at s appears at
R sin(s / R) ~ s - s^3 / (6 R^2) (0.5 mm at 5 km, 4 mm at 10 km), and a distance between two points at most
s from the origin changes by a relative error of order s^2 / (2 R^2). Measured against Vincenty's geodesic
on WGS84 (tests/missions/test_geo.py) at latitudes -33..70 degrees:

    area around the origin    dropped u     distance error
    10 km x 10 km             <= 3.9 m      <= 4e-7 relative, <= 1.7 mm
    20 km x 20 km             <= 14.5 m     <= 1.3e-6 relative, <= 1.6 cm

The round trip lat/lon -> xy -> lat/lon is exact to about 3e-9 m (3e-14 degrees). The frame is PROJ's
ellipsoidal orthographic projection (``+proj=ortho +ellps=WGS84`` at the origin):
tests/missions/test_regions.py checks both directions against pyproj to a micrometre, and
``bench/bench_missions.py`` times both. The importers refuse points more than ``MAX_RADIUS_M`` = 100 km
from the origin, where the distance error reaches ~1e-4 (``import --split-regions`` splits such a
deployment into regions that each fit).

Inputs and outputs are numpy arrays of any (broadcast) shape; angles are degrees, lengths metres.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

WGS84_A = 6378137.0
"""a: WGS84 semi-major axis (m)."""
WGS84_F = 1.0 / 298.257223563
"""f: WGS84 flattening."""
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""e^2: first eccentricity squared."""
MAX_RADIUS_M = 100_000.0
"""The importers' limit on the distance of a sensor from the frame's origin (see the error bound above)."""

Origin = tuple[float, float]


def check_origin(origin: Origin) -> tuple[float, float]:
    """``origin`` as floats (lat, lon) in degrees; ``ValueError`` unless in [-90, 90] x [-180, 180]."""
    try:
        lat0, lon0 = (float(v) for v in origin)
    except (TypeError, ValueError):
        raise ValueError(f"origin must be (lat, lon) in degrees, got {origin!r}") from None
    if not (math.isfinite(lat0) and -90.0 <= lat0 <= 90.0):
        raise ValueError(f"origin latitude must lie in [-90, 90], got {lat0!r}")
    if not (math.isfinite(lon0) and -180.0 <= lon0 <= 180.0):
        raise ValueError(f"origin longitude must lie in [-180, 180], got {lon0!r}")
    return lat0, lon0


def geodetic_to_ecef(lat_deg: ArrayLike, lon_deg: ArrayLike, height_m: ArrayLike = 0.0) -> np.ndarray:
    """Earth-centred, Earth-fixed coordinates (m) of geodetic points on WGS84: shape (..., 3)."""
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    h = np.asarray(height_m, dtype=float)
    sin_lat = np.sin(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sin_lat**2)  # prime-vertical radius of curvature
    return np.stack(
        np.broadcast_arrays(
            (n + h) * np.cos(lat) * np.cos(lon),
            (n + h) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - WGS84_E2) + h) * sin_lat,
        ),
        axis=-1,
    )


def enu_axes(origin: Origin) -> np.ndarray:
    """(3, 3) rows E, N, U: the unit east, north and up vectors of the origin in ECEF."""
    lat0, lon0 = (math.radians(v) for v in check_origin(origin))
    sl, cl, so, co = math.sin(lat0), math.cos(lat0), math.sin(lon0), math.cos(lon0)
    return np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])


def to_enu(lat_deg: ArrayLike, lon_deg: ArrayLike, origin: Origin) -> np.ndarray:
    """(..., 3) east, north, up (m) of ellipsoid points (h = 0) relative to the origin: an exact rotation."""
    axes = enu_axes(origin)
    d = geodetic_to_ecef(lat_deg, lon_deg) - geodetic_to_ecef(*check_origin(origin))
    return d @ axes.T


def to_local(lat_deg: ArrayLike, lon_deg: ArrayLike, origin: Origin) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in metres, east and north of ``origin`` = (lat, lon): the ENU point without its up component."""
    enu = to_enu(lat_deg, lon_deg, origin)
    return enu[..., 0], enu[..., 1]


def to_latlon(x_m: ArrayLike, y_m: ArrayLike, origin: Origin) -> tuple[np.ndarray, np.ndarray]:
    """(lat, lon) in degrees of local-frame points: the exact inverse of ``to_local`` (closed form).

    Raises ``ValueError`` for a point beyond the horizon (no ellipsoid point projects onto it).
    """
    axes = enu_axes(origin)
    east, north, up = axes
    x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    # Work in units of a: the ellipsoid is X^2 + Y^2 + Z^2 / (1 - e^2) = 1, i.e. P^T D P = 1.
    p0 = geodetic_to_ecef(*check_origin(origin)) / WGS84_A
    dmat = np.array([1.0, 1.0, 1.0 / (1.0 - WGS84_E2)])
    d = (x[..., None] * east + y[..., None] * north) / WGS84_A  # in the tangent plane
    # (p0 + d + u U)^T D (p0 + d + u U) = 1. D p0 is the normal, parallel to U and so orthogonal to d, and
    # p0^T D p0 = 1: the equation is q u^2 + 2 p u + c = 0 with the terms below (no cancellation in c).
    q = float(up @ (dmat * up))
    p = (p0 + d) @ (dmat * up)
    c = np.einsum("...i,...i->...", d * dmat, d)
    disc = p**2 - q * c
    if np.any(disc < 0):
        i = np.unravel_index(int(np.argmin(disc)), disc.shape) if disc.ndim else ()
        raise ValueError(f"point ({float(x[i])}, {float(y[i])}) m lies beyond the horizon of the local frame")
    u = -c / (p + np.sqrt(disc))  # the root nearest the plane, in the stable form
    pt = p0 + d + u[..., None] * up
    lat = np.degrees(np.arctan2(pt[..., 2], (1.0 - WGS84_E2) * np.hypot(pt[..., 0], pt[..., 1])))
    lon = np.degrees(np.arctan2(pt[..., 1], pt[..., 0]))
    return lat, lon


def geographic_centroid(lat_deg: ArrayLike, lon_deg: ArrayLike) -> tuple[float, float]:
    """(lat, lon) in degrees: the mean latitude and the circular mean longitude (safe across +-180)."""
    lat = np.asarray(lat_deg, dtype=float)
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    mean_lon = math.degrees(math.atan2(float(np.mean(np.sin(lon))), float(np.mean(np.cos(lon)))))
    return float(np.mean(lat)), mean_lon
