"""No-fly zone geometry: validation, the segment test, detour lengths (by hand) and the paths around zones."""

import math

import numpy as np
import pytest

from core.model.nofly import NoFlyError, NoFlyZones

SQUARE = np.array([[4.0, -1.0], [6.0, -1.0], [6.0, 1.0], [4.0, 1.0]])


def _straight(a, b):
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1))


def _segment_point_distance(a, b, p):
    """Distance from each point p (M, 2) to segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def _segment_polygon_distance(a, b, poly):
    """Distance from segment a-b to a polygon's boundary (0 when the segment crosses or lies inside it)."""
    from core.model.nofly import _inside, _segments_cross

    e0, e1 = poly, np.roll(poly, -1, axis=0)
    if _segments_cross(a[None], b[None], e0, e1).any() or _inside(np.array([a]), poly)[0]:
        return 0.0
    d = min(
        _segment_point_distance(a, b, poly).min(),
        *(_segment_point_distance(p, q, np.array([a, b])).min() for p, q in zip(e0, e1)),
    )
    return float(d)


def _path_clearance(path, zones):
    return min(
        _segment_polygon_distance(p, q, z) for p, q in zip(path[:-1], path[1:]) for z in zones.polygons
    )


def _star(cx, cy, r, lobes=5, vertices=50):
    t = np.linspace(0.0, 2 * np.pi, vertices + 1)[:-1]
    rr = r * (1.0 + 0.15 * np.sin(lobes * t))
    return np.column_stack([cx + rr * np.cos(t), cy + rr * np.sin(t)])


@pytest.mark.parametrize(
    "poly, message",
    [
        ([[0, 0], [1, 0]], "at least 3 distinct corners"),
        ([[0, 0], [1, 0], [1, 0], [0, 0]], "at least 3 distinct corners"),
        ([[0, 0], [2, 2], [2, 0], [0, 2]], "intersects itself"),
        ([[0, 0], [1, float("nan")], [0, 1]], "non-finite"),
        ([[0, 0], [1, 1], [2, 2]], "no area"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], r"\(x, y\) pairs"),
    ],
)
def test_bad_polygons_are_refused_in_one_line(poly, message):
    with pytest.raises(NoFlyError, match=message) as e:
        NoFlyZones((poly,), ("lake",))
    assert "lake" in str(e.value) and "\n" not in str(e.value)


def test_bad_clearance_and_a_notch_too_narrow_for_it():
    with pytest.raises(NoFlyError, match="clearance"):
        NoFlyZones((SQUARE,), clearance_m=-1.0)
    u_shape = [[0, 0], [10, 0], [10, 10], [5.5, 10], [5.5, 2], [4.5, 2], [4.5, 10], [0, 10]]
    NoFlyZones((u_shape,), clearance_m=0.2)  # the 1 m notch is wider than twice 0.2 m
    with pytest.raises(NoFlyError, match="notch narrower"):
        NoFlyZones((u_shape,), ("u",), clearance_m=2.0)


def test_a_closed_ring_is_the_same_polygon():
    ring = np.vstack([SQUARE, SQUARE[:1]])
    assert np.array_equal(NoFlyZones((ring,)).polygons[0], SQUARE)


def test_contains_and_blocked():
    z = NoFlyZones((SQUARE,), clearance_m=0.5)
    pts = np.array([[5.0, 0.0], [3.6, 0.0], [3.4, 0.0], [5.0, 1.4], [5.0, 1.6]])
    assert z.contains(pts).tolist() == [True, True, False, True, False]
    a = np.array([[0.0, 0.0], [0.0, 2.0], [0.0, 1.4], [5.0, 5.0], [3.4, -3.0]])
    b = np.array([[10.0, 0.0], [10.0, 2.0], [10.0, 1.4], [5.0, 3.0], [3.4, 3.0]])
    assert z.blocked(a, b).tolist() == [True, False, True, False, False]


def test_detour_around_a_square_by_hand():
    """(0,0) to (10,0) past the square [4,6] x [-1,1]: over its two corners, 2 sqrt(17) + 2."""
    z = NoFlyZones((SQUARE,), clearance_m=0.0)
    p = np.array([[0.0, 0.0], [10.0, 0.0]])
    got = z.lengths(p, p, _straight(p, p), symmetric=True)
    assert got[0, 1] == pytest.approx(2 * math.sqrt(17) + 2, abs=1e-4)
    assert got[1, 0] == got[0, 1]
    # With a 2 m clearance the corners are those of [2, 8] x [-3, 3]: 2 sqrt(4 + 9) + 6.
    z2 = NoFlyZones((SQUARE,), clearance_m=2.0)
    assert z2.lengths(p, p, _straight(p, p))[0, 1] == pytest.approx(2 * math.sqrt(13) + 6, abs=1e-4)
    path = z2.path(p[0], p[1])
    assert len(path) == 4 and np.allclose(np.abs(path[1:3]), [[2, 3], [8, 3]], atol=1e-4)
    assert _path_clearance(path, z2) >= 2.0 - 1e-9


def test_clear_pairs_keep_the_very_same_float():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-50, 50, (60, 2))
    straight = _straight(pts, pts)
    z = NoFlyZones((SQUARE * 3 + [100, 0],))  # far from every point's segment
    assert np.array_equal(z.lengths(pts, pts, straight, symmetric=True), straight)
    near = NoFlyZones((SQUARE * 3,))
    got = near.lengths(pts, pts, straight, symmetric=True)
    clear = ~near.blocked(pts[:, None].repeat(60, 1).reshape(-1, 2), np.tile(pts, (60, 1))).reshape(60, 60)
    assert np.array_equal(got[clear], straight[clear])  # bitwise
    assert (got[~clear] > straight[~clear]).any()


def test_lengths_symmetric_triangle_inequality_and_paths_keep_clear():
    rng = np.random.default_rng(2)
    zones = NoFlyZones((_star(300, 300, 120), _star(650, 400, 150), SQUARE * 40 + [500, 800]))
    pts = rng.uniform(0, 1000, (250, 2))
    pts = pts[~zones.contains(pts)]
    straight = _straight(pts, pts)
    d = zones.lengths(pts, pts, straight, symmetric=True)
    assert np.array_equal(d, d.T)
    assert np.all(d >= straight)
    assert (d > straight + 1).sum() > 100  # the zones are really in the way
    assert np.all(d[:, None, :] <= d[:, :, None] + d[None, :, :] + 1e-6)  # d(i,k) <= d(i,j) + d(j,k)
    # The rectangular form agrees with the symmetric one (to rounding: its sums run the other way).
    assert np.allclose(zones.lengths(pts[:40], pts, straight[:40]), d[:40], rtol=0, atol=1e-9)
    for i, j in rng.integers(0, len(pts), (40, 2)):
        path = zones.path(pts[i], pts[j])
        assert np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) == pytest.approx(d[i, j], abs=1e-9)
        assert _path_clearance(path, zones) >= zones.clearance_m - 1e-9


def test_a_point_behind_two_zones():
    """(0,0) to (30,0) behind walls at x = 10 (y -5..5) and x = 20 (y -8..8), clearance 0. By hand: over
    (9.5, 5), which sees (19.5, 8) above the first wall's top edge, then along the second wall's top to
    (20.5, 8) and down (the bottom way is its mirror image, as long)."""
    wall1 = [[9.5, -5.0], [10.5, -5.0], [10.5, 5.0], [9.5, 5.0]]
    wall2 = [[19.5, -8.0], [20.5, -8.0], [20.5, 8.0], [19.5, 8.0]]
    z = NoFlyZones((wall1, wall2), clearance_m=0.0)
    p = np.array([[0.0, 0.0], [30.0, 0.0]])
    got = z.lengths(p, p, _straight(p, p))[0, 1]
    assert got == pytest.approx(math.hypot(9.5, 5) + math.hypot(10, 3) + 1 + math.hypot(9.5, 8), abs=1e-4)
    path = z.path(p[0], p[1])
    assert len(path) == 5
    assert np.allclose(np.abs(path[1:4]), [[9.5, 5], [19.5, 8], [20.5, 8]], atol=1e-4)
    assert _path_clearance(path, z) >= 0.0
    # Without the second wall the way is shorter, with it longer than straight: it does go around both.
    assert got > NoFlyZones((wall1,), clearance_m=0.0).lengths(p, p, _straight(p, p))[0, 1]


def test_thousand_points_and_three_zones_of_fifty_corners():
    rng = np.random.default_rng(0)
    zones = NoFlyZones((_star(2000, 3000, 600), _star(4000, 4000, 600), _star(5500, 2000, 600)))
    pts = rng.uniform(0, 7000, (1001, 2))
    straight = _straight(pts, pts)
    d = zones.lengths(pts, pts, straight, symmetric=True)
    outside = ~zones.contains(pts)
    assert np.array_equal(d[~outside], straight[~outside])  # a point inside a zone keeps straight legs
    sub = np.flatnonzero(outside)[:200]
    assert np.all(d[np.ix_(sub, sub)] >= straight[np.ix_(sub, sub)])
    assert (d > straight).sum() > 10_000


def test_json_round_trip():
    z = NoFlyZones((SQUARE, _star(0, 0, 100)), ("a", "b"), clearance_m=3.5)
    back = NoFlyZones.from_dict(z.to_dict())
    assert back.names == ("a", "b") and back.clearance_m == 3.5
    assert all(np.array_equal(p, q) for p, q in zip(back.polygons, z.polygons))
    with pytest.raises(NoFlyError, match="zones\\[0\\]"):
        NoFlyZones.from_dict({"zones": [{"polygon": 3}]})
