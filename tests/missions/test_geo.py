"""The local tangent-plane projection of core.missions.geo: exact round trip, distances, error bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.missions import geo

ORIGINS = [(0.0, 0.0), (52.52, 13.40), (-33.87, 151.21), (70.0, -20.0), (37.0, 179.99), (-54.8, -68.3)]


def haversine(lat1, lon1, lat2, lon2, radius):
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dp, dl = p2 - p1, np.radians(lon2 - lon1)
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return 2 * radius * np.arcsin(np.sqrt(a))


def vincenty(lat1, lon1, lat2, lon2):
    """Geodesic distance on WGS84 (Vincenty's inverse formula, ~0.1 mm): the reference for the error bound."""
    a, f = geo.WGS84_A, geo.WGS84_F
    b = a * (1 - f)
    big_l = math.radians(lon2 - lon1)
    u1 = math.atan((1 - f) * math.tan(math.radians(lat1)))
    u2 = math.atan((1 - f) * math.tan(math.radians(lat2)))
    su1, cu1, su2, cu2 = math.sin(u1), math.cos(u1), math.sin(u2), math.cos(u2)
    lam = big_l
    for _ in range(200):
        sl, cl = math.sin(lam), math.cos(lam)
        ss = math.hypot(cu2 * sl, cu1 * su2 - su1 * cu2 * cl)
        if ss == 0:
            return 0.0
        cs = su1 * su2 + cu1 * cu2 * cl
        sigma = math.atan2(ss, cs)
        sa = cu1 * cu2 * sl / ss
        c2a = 1 - sa * sa
        c2sm = cs - 2 * su1 * su2 / c2a if c2a else 0.0
        c = f / 16 * c2a * (4 + f * (4 - 3 * c2a))
        previous = lam
        lam = big_l + (1 - c) * f * sa * (sigma + c * ss * (c2sm + c * cs * (-1 + 2 * c2sm**2)))
        if abs(lam - previous) < 1e-13:
            break
    u_sq = c2a * (a * a - b * b) / (b * b)
    big_a = 1 + u_sq / 16384 * (4096 + u_sq * (-768 + u_sq * (320 - 175 * u_sq)))
    big_b = u_sq / 1024 * (256 + u_sq * (-128 + u_sq * (74 - 47 * u_sq)))
    ds = (
        big_b
        * ss
        * (
            c2sm
            + big_b / 4 * (cs * (-1 + 2 * c2sm**2) - big_b / 6 * c2sm * (-3 + 4 * ss**2) * (-3 + 4 * c2sm**2))
        )
    )
    return b * big_a * (sigma - ds)


def _points_in_square(origin, half_m, n, seed=0):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-half_m, half_m, n), rng.uniform(-half_m, half_m, n)
    return x, y, *geo.to_latlon(x, y, origin)


def _wrap(dlon):
    return (np.asarray(dlon) + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("origin", ORIGINS)
def test_round_trip_latlon_xy_latlon_within_1e9_degrees(origin):
    rng = np.random.default_rng(1)
    lat = origin[0] + rng.uniform(-0.08, 0.08, 500)  # about +-9 km
    lon = origin[1] + rng.uniform(-0.08, 0.08, 500) / max(math.cos(math.radians(origin[0])), 0.2)
    lon = _wrap(lon)
    x, y = geo.to_local(lat, lon, origin)
    lat2, lon2 = geo.to_latlon(x, y, origin)
    assert np.max(np.abs(lat2 - lat)) < 1e-9
    assert np.max(np.abs(_wrap(lon2 - lon))) < 1e-9


@pytest.mark.parametrize("origin", ORIGINS)
def test_round_trip_xy_latlon_xy_within_a_micrometre(origin):
    x, y, lat, lon = _points_in_square(origin, 10_000.0, 500)
    x2, y2 = geo.to_local(lat, lon, origin)
    assert np.max(np.abs(x2 - x)) < 1e-6 and np.max(np.abs(y2 - y)) < 1e-6


def test_origin_maps_to_zero_and_axes_point_east_and_north():
    origin = (45.0, 7.0)
    x, y = geo.to_local(45.0, 7.0, origin)
    assert abs(float(x)) < 1e-9 and abs(float(y)) < 1e-9
    x, y = geo.to_local(45.0, 7.001, origin)
    assert x > 70 and abs(y) < 0.01  # ~78.8 m east
    x, y = geo.to_local(45.001, 7.0, origin)
    assert y > 100 and abs(x) < 1e-6  # ~111.1 m north


def _euler_radius(lat_deg, azimuth):
    """Radius of curvature of WGS84 in direction ``azimuth`` (rad from north) at ``lat_deg``."""
    s2 = math.sin(math.radians(lat_deg)) ** 2
    m = geo.WGS84_A * (1 - geo.WGS84_E2) / (1 - geo.WGS84_E2 * s2) ** 1.5
    n = geo.WGS84_A / math.sqrt(1 - geo.WGS84_E2 * s2)
    return 1.0 / (math.cos(azimuth) ** 2 / m + math.sin(azimuth) ** 2 / n)


@pytest.mark.parametrize("origin", ORIGINS)
def test_distances_match_haversine_within_0_1_percent(origin):
    # A sphere of one fixed radius is itself up to 0.56 % off the ellipsoid (meridional radius at the equator
    # 6335 km vs mean 6371 km), so the haversine runs on the osculating sphere along each pair's direction.
    x, y, lat, lon = _points_in_square(origin, 5_000.0, 400, seed=2)
    for i in range(0, 400, 2):
        planar = math.hypot(x[i + 1] - x[i], y[i + 1] - y[i])
        if planar < 100:
            continue
        radius = _euler_radius(origin[0], math.atan2(x[i + 1] - x[i], y[i + 1] - y[i]))
        sphere = float(haversine(lat[i], lon[i], lat[i + 1], lon[i + 1], radius))
        assert abs(planar - sphere) / sphere < 1e-3
        mean_sphere = float(haversine(lat[i], lon[i], lat[i + 1], lon[i + 1], 6_371_008.8))
        assert abs(planar - mean_sphere) / mean_sphere < 6e-3


@pytest.mark.parametrize("origin", [o for o in ORIGINS if abs(o[0]) <= 70])
@pytest.mark.parametrize(
    "half_m, rel_bound, abs_bound_m, up_bound_m",
    [(5_000.0, 5e-7, 0.002, 4.0), (10_000.0, 1.5e-6, 0.02, 15.0)],
)
def test_stated_error_bound_against_vincenty(origin, half_m, rel_bound, abs_bound_m, up_bound_m):
    """The table of the module docstring: 10 km and 20 km squares around the origin."""
    x, y, lat, lon = _points_in_square(origin, half_m, 200, seed=3)
    for i in range(0, 200, 2):
        planar = math.hypot(x[i + 1] - x[i], y[i + 1] - y[i])
        geodesic = vincenty(lat[i], lon[i], lat[i + 1], lon[i + 1])
        assert abs(planar - geodesic) <= max(rel_bound * geodesic, 1e-6)
        assert abs(planar - geodesic) <= abs_bound_m
    up = geo.to_enu(lat, lon, origin)[..., 2]
    assert np.all(up <= 1e-9) and np.all(up >= -up_bound_m)


def test_dropped_up_component_is_the_curvature_sag():
    origin = (48.0, 11.0)
    lat, lon = geo.to_latlon(5_000.0, 0.0, origin)
    up = float(geo.to_enu(lat, lon, origin)[..., 2])
    radius = _euler_radius(48.0, math.pi / 2)
    assert up == pytest.approx(-(5_000.0**2) / (2 * radius), rel=1e-3)  # ~1.96 m


def test_arrays_keep_their_shape():
    lat = np.full((3, 4), 10.0) + np.arange(12).reshape(3, 4) * 1e-3
    x, y = geo.to_local(lat, 20.0, (10.0, 20.0))
    assert x.shape == (3, 4) and y.shape == (3, 4)
    lat2, lon2 = geo.to_latlon(x, y, (10.0, 20.0))
    assert lat2.shape == (3, 4) and np.allclose(lat2, lat, atol=1e-12, rtol=0)


def test_point_beyond_the_horizon_is_refused():
    with pytest.raises(ValueError, match="beyond the horizon"):
        geo.to_latlon(7_000_000.0, 0.0, (0.0, 0.0))


@pytest.mark.parametrize("origin", [(91.0, 0.0), (0.0, 181.0), (math.nan, 0.0), ("a", 1), (1.0,)])
def test_bad_origin_is_refused(origin):
    with pytest.raises(ValueError, match="origin"):
        geo.to_local(0.0, 0.0, origin)


def test_centroid_across_the_antimeridian():
    lat, lon = geo.geographic_centroid([10.0, 10.2], [179.9, -179.9])
    assert lat == pytest.approx(10.1)
    assert abs(_wrap(lon - 180.0)) < 1e-9
