"""The dashboard's pure scene builders: frames, outlines, routes, drops, the UAV's pose along a route."""

from __future__ import annotations

import itertools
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


def test_rings_are_flat_annuli_around_each_centre_in_one_mesh():
    centres = np.array([[0.0, 0.0], [5.0, 5.0]])
    vertices, faces = sb.ring_mesh(centres, inner=0.4, outer=0.5, sections=12)
    assert vertices.shape == (48, 3) and faces.shape == (48, 3) and faces.max() == 47
    for k, c in enumerate(centres):  # each ring's vertices lie on its two circles, and its faces use them
        r = np.linalg.norm(vertices[24 * k : 24 * (k + 1), :2] - c, axis=1)
        np.testing.assert_allclose(np.sort(r), [0.4] * 12 + [0.5] * 12, rtol=1e-5)
        assert set(faces[24 * k : 24 * (k + 1)].ravel()) == set(range(24 * k, 24 * (k + 1)))
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    assert (normals[:, 2] > 0).all()  # every triangle faces up
    area = 0.5 * normals[:, 2].sum()
    assert area == pytest.approx(2 * 12 / 2 * np.sin(2 * np.pi / 12) * (0.5**2 - 0.4**2), rel=1e-5)


def test_segment_quads_cover_each_segment_with_a_strip_of_the_width():
    segs = np.array([[[0, 0, 0.002], [1, 0, 0.002]], [[1, 0, 0.002], [1, 2, 0.002]]], np.float32)
    centres, wxyz, scales = sb.segment_quads(segs, width=0.1)
    np.testing.assert_allclose(centres, [[0.5, 0, 0.002], [1, 1, 0.002]], atol=1e-6)
    np.testing.assert_allclose(scales, [[1.1, 0.1, 1], [2.1, 0.1, 1]], atol=1e-6)
    for (w, _, _, z), seg in zip(wxyz, segs):  # the quad's long axis (x) is turned onto the segment
        yaw = 2 * np.arctan2(z, w)
        d = seg[1] - seg[0]
        np.testing.assert_allclose([np.cos(yaw), np.sin(yaw)], d[:2] / np.linalg.norm(d[:2]), atol=1e-6)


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


def test_climb_length_is_the_vertical_first_segment_only():
    pts = np.array([[0.0, 0, 0], [0, 0, 1.5], [2, 0, 1.5]])
    assert sb.climb_length(pts) == pytest.approx(1.5)
    np.testing.assert_allclose(sb.polyline_pose(pts, sb.climb_length(pts))[0], [0, 0, 1.5])
    assert sb.climb_length(pts[1:]) == 0.0  # a cycle through the sinks starts at flight height
    assert sb.climb_length(pts[:1]) == 0.0


def test_yaw_quaternion_is_a_unit_rotation_about_z():
    q = sb.yaw_quaternion(math.pi / 2)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(q, [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])


def test_project_to_screen_puts_the_target_in_the_middle_and_up_at_the_top():
    camera, target = np.array([0.0, -10.0, 5.0]), np.zeros(3)
    px = sb.project_to_screen(
        np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [0, -20, 0]]), camera, target, 45.0, 800, 600
    )
    np.testing.assert_allclose(px[0], [400, 300], atol=1e-6)
    assert px[1, 0] > 400 and px[1, 1] == pytest.approx(300)  # +x is to the right
    assert px[2, 1] < 300  # +z is up the screen
    assert np.isnan(px[3]).all()  # behind the camera


def test_declutter_keeps_labels_apart_trying_below_before_leaving_one_out():
    size = (20.0, 10.0)
    above = [(100.0, 100.0, "bottom"), (100.0, 130.0, "top")]
    chosen = sb.declutter_labels([above, above, above, [(300.0, 100.0, "bottom")]], [size] * 4)
    assert chosen == [0, 1, None, 0]  # the second goes below, the third has no room, the far one stays
    assert sb.declutter_labels([above], [size], blocked=[(95, 85, 105, 95)]) == [1]
    assert sb.declutter_labels([[(float("nan"), 0.0, "bottom")]], [size]) == [None]


def _label_boxes(places, scenario, frame, camera, look_at):
    boxes = []
    em = 12.0 * 0.7
    for k, (position, anchor) in places.items():
        x, y = sb.project_to_screen(position[None, :], camera, look_at, 45.0, 1040, 800)[0]
        w, h = sb.label_size_px(f"C{int(scenario.cluster_ids[k])}", em)
        top = y - h if anchor == "bottom-center" else y
        boxes.append((x - w / 2, top, x + w / 2, top + h))
    return boxes


@pytest.mark.parametrize("clusters", [20, 100])
def test_cluster_labels_never_overlap_from_the_opening_camera(paper, clusters):
    """At paper scale the labels near the base collided; at 100 clusters they were unreadable."""
    from types import SimpleNamespace

    from dashboard.scene_view import SceneView

    s = (
        paper
        if clusters == 20
        else generate_scenario(ScenarioParams(num_clusters=100, num_sensors=1000), np.random.default_rng(0))
    )
    frame = sb.scene_frame(s, 3.0)
    marker = max(frame.size) / 160.0
    camera, look_at = SceneView.camera_pose(SimpleNamespace(frame=frame))
    places = sb.place_cluster_labels(s, frame, camera, look_at, marker)
    boxes = _label_boxes(places, s, frame, camera, look_at)
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)
    # Most clusters keep their label: every one at paper scale, over half at 100 clusters.
    assert len(places) >= (20 if clusters == 20 else 50)
    for k, (position, anchor) in places.items():  # each label sits just above or below its own sensors
        ys = frame.xy(s.positions[s.members[k]])[:, 1]
        assert position[1] > ys.max() if anchor == "bottom-center" else position[1] < ys.min()


def test_a_page_shows_the_labels_that_do_not_overlap_from_its_own_camera_nearer_first():
    """At 200 clusters every cluster has a label; a page shows those that do not overlap from its camera,
    and one is left out only behind a nearer label (or off the canvas)."""
    from types import SimpleNamespace

    from dashboard.layout import panel_layout
    from dashboard.scene_view import SceneView

    s = generate_scenario(ScenarioParams(num_clusters=200, num_sensors=2000), np.random.default_rng(0))
    frame = sb.scene_frame(s, 3.0)
    marker = max(frame.size) / 160.0
    layout = panel_layout(1006, 900)
    camera, look_at = SceneView.camera_pose(
        SimpleNamespace(frame=frame), aspect=1006 / 900, view_box=layout.view_box()
    )
    placed = sb.place_cluster_labels(s, frame, camera, look_at, marker)
    places = sb.label_places(s, frame, placed)
    assert set(places) == set(range(200)) and all(places[k] == placed[k] for k in placed)
    texts = {k: f"C{int(s.cluster_ids[k])}" for k in places}
    shown = sb.visible_labels(places, texts, camera, look_at, 45.0, (1006, 900), 0.7)
    em = 12.0 * 0.7 * 900 / 800.0

    def box(k):
        x, y = sb.project_to_screen(places[k][0][None, :], camera, look_at, 45.0, 1006, 900)[0]
        w, h = sb.label_size_px(texts[k], em)
        top = y - h if places[k][1] == "bottom-center" else y
        return (x - w / 2, top, x + w / 2, top + h)

    def hit(a, b, gap=0.0):
        return a[0] - gap < b[2] and b[0] - gap < a[2] and a[1] - gap < b[3] and b[1] - gap < a[3]

    boxes = {k: box(k) for k in shown}
    for a, b in itertools.combinations(sorted(boxes), 2):
        assert not hit(boxes[a], boxes[b]), (a, b)
    assert len(shown) >= 40
    depth = {k: float(np.linalg.norm(places[k][0] - camera)) for k in places}
    for k in set(places) - shown:
        b = box(k)
        h = b[3] - b[1]
        inside = b[0] >= 0 and b[2] <= 1006 and b[1] >= h and b[3] <= 900 - h
        # left out behind a nearer label (closer than the 2 px the labels keep apart), or off the canvas
        assert not inside or any(hit(b, boxes[j], 4.0) and depth[j] <= depth[k] for j in shown), k
