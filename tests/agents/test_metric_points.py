"""Around no-fly zones the attention policy sees points placed by the detoured lengths (multidimensional
scaling), so that the tours it plans are short as flown."""

from __future__ import annotations

import dataclasses

import numpy as np

from core.agents.attention import metric_points, point_nodes, points_for
from core.model.nofly import NoFlyZones
from tests.helpers import limbic_scenario


def stress(points: np.ndarray, d: np.ndarray) -> float:
    """How far the points' straight distances are from ``d`` (root of the summed squared differences)."""
    straight = np.linalg.norm(points[:, None] - points[None, :], axis=-1)
    return float(np.sqrt(((straight - d) ** 2).sum()))


def test_straight_lengths_give_the_real_points_back():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1000, size=(12, 2))
    d = np.linalg.norm(pts[:, None] - pts[None, :], axis=-1)
    assert np.allclose(metric_points(d, pts), pts, atol=1e-6)


def test_around_a_wall_the_points_match_the_detoured_lengths_better_than_the_real_ones():
    s = limbic_scenario(seed=3, clusters=8)
    wall = np.array([[1400.0, -100.0], [1500.0, -100.0], [1500.0, 900.0], [1400.0, 900.0]])
    walled = dataclasses.replace(s, no_fly=NoFlyZones(polygons=(wall,), names=("wall",)))
    heads = np.array([m[~walled.in_no_fly[m]][0] for m in walled.members])
    nodes = point_nodes(walled, heads)
    d = walled.distance_matrix[np.ix_(nodes, nodes)]
    real = points_for(s, heads)
    assert not np.allclose(
        d, np.linalg.norm(real[:, None] - real[None, :], axis=-1)
    )  # the wall is in the way
    placed = points_for(walled, heads)
    assert stress(placed, d) < stress(real, d)
    assert np.array_equal(points_for(s, heads), real)  # open sky: the real points, untouched


def test_an_explicit_instance_gets_points_from_its_weights():
    s = limbic_scenario(seed=3, clusters=8)
    heads = np.array([m[0] for m in s.members])
    real = s.positions[heads]  # a cycle through the sinks: no base station
    d = np.linalg.norm(real[:, None] - real[None, :], axis=-1)
    full = s.distance_matrix[: s.num_sensors, : s.num_sensors]
    kw = dict(base_station=None, distance="explicit", explicit_distances=full)
    with_positions = dataclasses.replace(s, **kw)
    assert np.allclose(
        points_for(with_positions, heads), real, atol=1e-6
    )  # straight weights: the real points
    blank = dataclasses.replace(s, positions=np.zeros_like(s.positions), **kw)
    placed = points_for(blank, heads)
    assert stress(placed, d) < 1e-6 * d.max()  # no coordinates: points that keep the weights
