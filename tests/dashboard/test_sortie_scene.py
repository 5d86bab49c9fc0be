"""The route drawn as its sorties: one loop from the base per sortie, each in its own colour."""

import numpy as np

from core.model.params import UavParams
from core.model.scenario import paper_scenario
from core.model.sorties import split_route
from dashboard import scene as sb


def test_each_sortie_is_a_loop_from_the_base_in_its_own_colour():
    s = paper_scenario(0)
    frame = sb.scene_frame(s)
    heads, order = s.central_nodes, np.arange(s.num_clusters)
    plan = split_route(s, heads, order, UavParams(battery_wh=90.0))
    assert len(plan.sorties) >= 3 and plan.feasible  # none over the battery: each in its own colour
    points, colors = sb.sortie_route(s, heads, order, plan, frame)
    assert colors.shape == (len(points) - 1, 2, 3)
    base = frame.lift(s.base_station[None, :], 0.0)[0]
    at = 0
    for i, sortie in enumerate(plan.sorties):
        n = sortie.stop - sortie.start + 3  # up, the stretch's legs at h, back over the base, down
        assert np.allclose(points[at], base) and np.allclose(points[at + n], base)
        assert (colors[at : at + n] == sb.sortie_color(i)[1]).all()
        at += n
    assert at == len(points) - 1
    # The legs at h visit the sinks in order, sortie after sortie.
    sinks = frame.lift(sb.layout_positions(s)[heads[order]], s.flight_height_m)
    at_h = np.isclose(points[:, 2], sinks[0, 2])
    inner = [p for p, high in zip(points, at_h) if high and not np.allclose(p[:2], base[:2])]
    assert np.allclose(np.array(inner), sinks)


def test_one_sortie_is_the_usual_route_in_blue():
    s = paper_scenario(1)
    frame = sb.scene_frame(s)
    heads, order = s.central_nodes, np.arange(s.num_clusters)
    plan = split_route(s, heads, order, UavParams(battery_wh=10_000.0))
    assert len(plan.sorties) == 1
    points, colors = sb.sortie_route(s, heads, order, plan, frame)
    np.testing.assert_array_equal(points, sb.route_points(s, heads, order, frame))
    assert (colors == sb.sortie_color(0)[1]).all() and sb.sortie_color(0)[0] == "blue"


def test_vertex_colours_are_linearised_for_the_client():
    np.testing.assert_array_equal(sb.vertex_colors(np.array([0, 255, 128], np.uint8)), [0, 255, 56])


def test_sortie_colours_never_repeat_and_are_never_the_warning_colours():
    colours = [sb.sortie_color(i)[1] for i in range(256)]
    names = [sb.sortie_color(i)[0] for i in range(256)]
    assert len(set(colours)) == 256 and len(set(names)) == 256
    assert not set(colours) & set(sb.OVER_BATTERY_COLORS)
    assert [n for n, _ in sb.SORTIE_COLORS[:8]] == [
        "blue", "orange", "green", "purple", "teal", "brown", "pink", "olive"
    ]  # fmt: skip


def test_a_sortie_over_the_usable_battery_is_drawn_in_red_and_yellow_dashes():
    s = paper_scenario(0)
    frame = sb.scene_frame(s)
    heads, order = s.central_nodes, np.arange(s.num_clusters)
    uav = UavParams(battery_wh=40.0)
    plan = split_route(s, heads, order, uav)
    over = sb.sortie_over_battery(plan)
    assert any(over) and not all(over)  # some sorties exceed the battery, some do not
    points, colors = sb.sortie_route(s, heads, order, plan, frame)
    assert len(points) - 1 <= sb.route_segment_bound(s)
    palette = {tuple(int(v) for v in c[0]) for c in colors}
    red, yellow = sb.OVER_BATTERY_COLORS
    assert red in palette and yellow in palette
    for i, bad in enumerate(over):
        assert (sb.sortie_color(i)[1] in palette) != bad  # an over-battery sortie loses its own colour
    # The path flown is the same: the dashes only cut legs, they add no detour.
    plain = np.vstack(
        [sb.route_points(s, heads, order[x.start : x.stop], frame, site=x.site) for x in plan.sorties]
    )
    assert np.isclose(sb.polyline_length(points), sb.polyline_length(plain))


def test_the_legend_lists_the_over_battery_line_only_when_asked():
    from dashboard.tab_view.legend_view import ENTRIES, OVER_BATTERY_ENTRY, entries

    assert OVER_BATTERY_ENTRY not in entries(False) and entries(False) == ENTRIES
    listed = [e.text for e in entries(True)]
    assert (
        listed.index("sortie over the usable battery") == listed.index("best route, a colour per sortie") + 1
    )
