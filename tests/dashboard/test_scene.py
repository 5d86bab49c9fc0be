"""The dashboard's pure scene builders: frames, outlines, routes, drops, the UAV's pose along a route."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.model.params import ScenarioParams
from core.model.scenario import Scenario, generate_scenario, paper_scenario
from dashboard import scene as sb


@pytest.fixture(scope="module")
def paper():
    return paper_scenario(0)


def small(seed: int = 0, **kw) -> Scenario:
    return generate_scenario(
        ScenarioParams(num_sensors=40, num_clusters=8, **kw), np.random.default_rng(seed)
    )


def test_frame_of_the_paper_area_is_the_7_by_2_km_deployment_in_km(paper):
    frame = sb.scene_frame(paper)
    assert frame.unit_label == "km" and frame.units_per_scene == 1000.0
    assert frame.extent == (0.0, 0.0, 7000.0, 2000.0)
    assert frame.size == (7.0, 2.0)
    np.testing.assert_allclose(frame.centre, [3.5, 1.0, 0.0])
    pts = frame.lift(paper.positions, 100.0)
    assert pts.dtype == np.float32 and pts.shape == (200, 3)
    # Everything stays within a few scene units: float16 would keep ~3 decimals, float32 far more.
    assert pts[:, :2].min() >= 0 and pts[:, 0].max() <= 7.0 and pts[:, 1].max() <= 2.0
    np.testing.assert_allclose(pts[:, 2], 0.1)


def test_vertical_exaggeration_only_scales_heights(paper):
    flat, tall = sb.scene_frame(paper), sb.scene_frame(paper, vertical_exaggeration=3.0)
    assert tall.z(100.0) == pytest.approx(3 * flat.z(100.0))
    np.testing.assert_allclose(tall.xy(paper.positions), flat.xy(paper.positions))


def test_frame_of_a_unitless_instance_uses_a_power_of_ten():
    s = Scenario(
        positions=np.array([[0.0, 0], [4000, 0], [4000, 3000], [0, 3000]]),
        cluster=[0, 0, 1, 1],
        node_ids=[1, 2, 3, 4],
        cluster_ids=[1, 2],
        distance="euc_2d",
    )
    frame = sb.scene_frame(s)
    assert frame.units_per_scene == 1000.0 and "units" in frame.unit_label
    assert frame.xy(s.positions).max() <= 4.0 + 1e-9


def test_explicit_instance_without_coordinates_gets_an_mds_layout_that_keeps_distances():
    pts = np.array([[0.0, 0], [3, 0], [3, 4], [0, 4], [10, 10], [11, 10]])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    s = Scenario(
        positions=np.zeros((6, 2)),
        cluster=[0, 0, 1, 1, 2, 2],
        node_ids=range(1, 7),
        cluster_ids=[1, 2, 3],
        distance="explicit",
        explicit_distances=d,
    )
    layout = sb.layout_positions(s)
    got = np.linalg.norm(layout[:, None] - layout[None], axis=-1)
    np.testing.assert_allclose(got, d, atol=1e-6)


def test_convex_hull_encloses_every_point():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(60, 2))
    hull = sb.convex_hull(pts)
    assert 3 <= len(hull) < 60
    edges = np.roll(hull, -1, axis=0) - hull
    for p in pts:  # counter-clockwise: every point lies left of (or on) every edge
        cross = edges[:, 0] * (p[1] - hull[:, 1]) - edges[:, 1] * (p[0] - hull[:, 0])
        assert np.all(cross >= -1e-9)


def test_hull_segments_outline_each_cluster_in_its_colour():
    s = small()
    frame = sb.scene_frame(s)
    segs, colors = sb.hull_segments(s, frame, pad_scene=0.02)
    assert segs.shape[1:] == (2, 3) and colors.shape == segs.shape and colors.dtype == np.uint8
    palette = sb.cluster_palette(s.num_clusters)
    used = {tuple(c) for c in colors.reshape(-1, 3)}
    assert used == {tuple(c) for c in palette}
    # Each outline is closed: every segment's end is the start of another.
    starts = {tuple(np.round(p, 5)) for p in segs[:, 0]}
    assert all(tuple(np.round(p, 5)) in starts for p in segs[:, 1])


def test_palette_gives_distinct_colours_for_the_paper_clusters():
    palette = sb.cluster_palette(20)
    assert len({tuple(c) for c in palette}) == 20


def test_route_climbs_from_the_base_flies_at_h_through_the_sinks_in_order_and_descends(paper):
    frame = sb.scene_frame(paper)
    heads = paper.central_nodes
    order = np.arange(paper.num_clusters)[::-1]
    pts = sb.route_points(paper, heads, order, frame)
    k = paper.num_clusters
    assert pts.shape == (k + 4, 3)
    base = frame.lift(paper.base_station[None, :])[0]
    np.testing.assert_allclose(pts[0], base)
    np.testing.assert_allclose(pts[-1], base)
    np.testing.assert_allclose(pts[1:-1, 2], frame.z(paper.flight_height_m), rtol=1e-6)
    np.testing.assert_allclose(pts[2:-2, :2], frame.xy(paper.positions[heads[order]]), rtol=1e-6)
    # The drawn route's horizontal length is the tour length the game reports.
    horizontal = np.linalg.norm(np.diff(pts[1:-1, :2], axis=0), axis=1).sum() * frame.units_per_scene
    assert horizontal == pytest.approx(paper.tour_length(heads, order), rel=1e-5)


def test_route_of_a_cycle_without_base_is_closed():
    s = Scenario(
        positions=np.array([[0.0, 0], [1, 0], [5, 5], [6, 5], [0, 9]]),
        cluster=[0, 0, 1, 1, 2],
        node_ids=range(1, 6),
        cluster_ids=[1, 2, 3],
        distance="euc_2d",
        flight_height_m=10.0,
    )
    frame = sb.scene_frame(s)
    pts = sb.route_points(s, np.array([0, 2, 4]), np.array([0, 2, 1]), frame)
    assert len(pts) == 4
    np.testing.assert_allclose(pts[0], pts[-1])


def test_drop_lines_are_vertical_from_h_to_each_sink(paper):
    frame = sb.scene_frame(paper)
    drops = sb.drop_segments(paper, paper.central_nodes, frame)
    assert drops.shape == (paper.num_clusters, 2, 3)
    np.testing.assert_allclose(drops[:, 0, :2], drops[:, 1, :2])
    np.testing.assert_allclose(drops[:, 0, 2], frame.z(paper.flight_height_m), rtol=1e-6)
    np.testing.assert_allclose(drops[:, 1, 2], 0.0)


def test_offsets_only_for_clusters_whose_sink_left_the_centre(paper):
    frame = sb.scene_frame(paper)
    heads = paper.central_nodes.copy()
    assert len(sb.offset_segments(paper, heads, frame)) == 0
    assert np.all(sb.sink_offsets_m(paper, heads) == 0)
    other = next(int(i) for i in paper.members[3] if i != heads[3])
    heads[3] = other
    segs = sb.offset_segments(paper, heads, frame)
    assert len(segs) == 1
    offsets = sb.sink_offsets_m(paper, heads)
    assert np.count_nonzero(offsets) == 1
    assert offsets[3] == pytest.approx(
        np.linalg.norm(paper.positions[other] - paper.positions[paper.central_nodes[3]])
    )


def test_rings_are_hollow_circles_around_each_centre():
    rings = sb.ring_segments(np.array([[0.0, 0.0], [5.0, 5.0]]), radius=0.5, sections=12)
    assert rings.shape == (24, 2, 3)
    d0 = np.linalg.norm(rings[:12, :, :2].reshape(-1, 2), axis=1)
    np.testing.assert_allclose(d0, 0.5, rtol=1e-6)


def test_scale_bar_is_one_km_long(paper):
    frame = sb.scene_frame(paper)
    segs, _, label = sb.scale_bar(frame)
    assert label == "1 km"
    assert sb.scale_bar(sb.scene_frame(paper, vertical_exaggeration=3.0))[2] == "1 km · heights ×3"
    assert np.linalg.norm(segs[0, 1] - segs[0, 0]) == pytest.approx(1.0)


def test_ground_ticks_label_every_km(paper):
    ticks = sb.ground_ticks(sb.scene_frame(paper))
    texts = [t for t, _ in ticks]
    assert texts[:8] == [str(i) for i in range(8)]


def test_pose_along_a_polyline_wraps_and_faces_the_leg():
    pts = np.array([[0.0, 0, 0], [0, 0, 1], [2, 0, 1], [2, 2, 1], [0, 0, 1], [0, 0, 0]])
    pos, yaw = sb.polyline_pose(pts, 0.5)  # climbing: face the first horizontal leg (+x)
    np.testing.assert_allclose(pos, [0, 0, 0.5])
    assert yaw == pytest.approx(0.0)
    pos, yaw = sb.polyline_pose(pts, 2.0)
    np.testing.assert_allclose(pos, [1, 0, 1])
    pos, yaw = sb.polyline_pose(pts, 4.0)
    np.testing.assert_allclose(pos, [2, 1, 1])
    assert yaw == pytest.approx(math.pi / 2)
    total = sb.polyline_length(pts)
    np.testing.assert_allclose(sb.polyline_pose(pts, total + 2.0)[0], sb.polyline_pose(pts, 2.0)[0])


def test_yaw_quaternion_is_a_unit_rotation_about_z():
    q = sb.yaw_quaternion(math.pi / 2)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(q, [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
