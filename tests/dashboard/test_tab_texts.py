"""The per-tab views' pure parts: which layers a tab shows, picking a sensor from a click, the texts; and the
limbic-vs-central figures (plotly side by side with tied axes, SVG/PDF with legend, axis labels, table)."""

import dataclasses
import re

import numpy as np
import pytest

from core.game.compare import cluster_breakdown, route_for_sinks
from core.game.timeline import Route, TimelinePoint
from core.model.params import UavParams
from core.model.scenario import paper_scenario
from dashboard.figures import RoutePair, comparison_document, side_by_side_figure
from dashboard.tab_texts import (
    LIVE_LAYERS,
    breakdown_markdown,
    layer_visibility,
    nearest_sensor,
    pick_markdown,
    replay_markdown,
    toggle_pick,
)
from dashboard.view_options import ViewOptions
from tests.helpers import limbic_scenario

UAV = UavParams()


def test_layer_visibility_follows_the_tab_and_hides_the_live_route_while_replaying():
    v = layer_visibility(ViewOptions(), replaying=False, num_clusters=3)
    assert all(v[n] for n in LIVE_LAYERS) and not v["/baseline/route"]
    assert v["/wsn/labels/c2"] and v["/wsn/hulls"]
    central_only = layer_visibility(ViewOptions(show_game_route=False, show_central_route=True), False, 3)
    assert not any(central_only[n] for n in LIVE_LAYERS)  # the game's sinks go too, not only its route
    assert central_only["/baseline/route"]
    replay = layer_visibility(ViewOptions(), replaying=True, num_clusters=3)
    assert not any(replay[n] for n in LIVE_LAYERS)
    quiet = layer_visibility(ViewOptions(show_labels=False, show_hulls=False, show_uav=False), False, 2)
    assert not quiet["/wsn/labels/c0"] and not quiet["/wsn/hulls"] and not quiet["/uav/model"]
    assert quiet["/uav/route"] and not quiet["/uav/parked"]
    assert not v["/uav/model"]  # by default the model waits at the route's start: nothing flies
    flying = layer_visibility(ViewOptions(fly_uav=True), False, 2)
    assert flying["/uav/model"] and not flying["/uav/parked"]
    assert not layer_visibility(ViewOptions(fly_uav=True), True, 2)["/uav/model"]  # replaying: no live model


def test_a_click_ray_picks_the_sensor_under_it():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    down = (0.0, 0.0, -1.0)
    assert nearest_sensor(xy, (1.02, 0.01, 5.0), down, radius=0.1) == 1
    assert nearest_sensor(xy, (0.5, 0.5, 5.0), down, radius=0.1) is None  # between sensors
    assert nearest_sensor(xy, (1.0, 0.0, 5.0), (0.0, 0.0, 1.0), radius=0.1) is None  # looking up
    slanted = np.array([0.0, 2.0, 0.0]) - np.array([0.0, -2.0, 4.0])  # from (0, -2, 4) down to (0, 2, 0)
    assert nearest_sensor(xy, (0.0, -2.0, 4.0), slanted / np.linalg.norm(slanted), radius=0.1) == 2


def test_clicking_a_sensor_makes_it_the_sink_and_clicking_again_frees_the_cluster():
    s = limbic_scenario(seed=0, clusters=4, per_cluster=3)
    a, b = (int(n) for n in s.members[1][:2])
    picks = toggle_pick(s, {}, a)
    assert picks == {1: a}
    assert toggle_pick(s, picks, b) == {1: b}  # another sensor of the cluster replaces the pick
    assert toggle_pick(s, picks, a) == {}


def test_breakdown_table_sorts_as_the_tab_chose():
    s = limbic_scenario(seed=0, clusters=6, per_cluster=4)
    order = np.arange(6)
    picked = route_for_sinks(s, UAV, {}, s.central_nodes, order)
    b = cluster_breakdown(s, UAV, order, picked.heads, picked.order)
    text = breakdown_markdown(b, "energy saved")
    first_rows = [line for line in text.splitlines() if re.match(r"\| C\d", line)]
    best = b.sorted("energy_saved_j")[0]
    assert first_rows[0].startswith(f"| C{best.cluster_id} |")
    by_cluster = [
        line.split("|")[1].strip()
        for line in breakdown_markdown(b, "cluster").splitlines()
        if re.match(r"\| C\d", line)
    ]
    assert by_cluster == [f"C{int(c)}" for c in s.cluster_ids]
    assert "order & pairs" in text and f"{b.moved_count} of 6" in text
    assert "Waiting" in breakdown_markdown(None, "cluster")


def test_pick_and_replay_texts_name_the_energies():
    s = limbic_scenario(seed=0, clusters=4, per_cluster=3)
    picked = route_for_sinks(s, UAV, {2: int(s.members[2][0])}, s.central_nodes, np.arange(4))
    better = pick_markdown(picked, picked.energy_j + 1000.0, s)
    assert "you beat the game" in better and f"C{int(s.cluster_ids[2])}" in better
    assert "the game wins" in pick_markdown(picked, picked.energy_j - 1000.0, s)
    assert "click a sensor" in pick_markdown(None, None, None)
    # With a sensor weight the verdict is on the game's cost (UAV + W x sensors), not the UAV's energy.
    weighted = dataclasses.replace(picked, cost_j=picked.energy_j + 5000.0)
    text = pick_markdown(
        weighted, picked.energy_j + 1000.0, s, game_cost_j=picked.energy_j + 3000.0, sensor_weight=2
    )
    assert "W = 2" in text and "difference in cost +2.00 kJ: the game wins" in text
    route = Route(5, s.central_nodes, np.arange(4), 1234.0)
    point = TimelinePoint(5, 1, "NOP", 2, route, route, 1300.0)
    text = replay_markdown(point, live=False, last_epoch=40, energy=lambda length: length * 10.0)
    assert "epoch 5 of 40" in text and "Round 2" in text and "NOP" in text and "equilibria so far: 2" in text
    assert "12.3 kJ" in text
    assert "Live" in replay_markdown(point, live=True, last_epoch=40, energy=lambda length: length)


@pytest.fixture(scope="module")
def pair():
    s = paper_scenario(0)
    from core.routing.localsearch import descend

    _, central_order, _ = descend(s, s.central_nodes, np.arange(s.num_clusters), fixed_heads=True)
    picked = route_for_sinks(s, UAV, {}, s.central_nodes, central_order, kicks=4)
    b = cluster_breakdown(s, UAV, central_order, picked.heads, picked.order)
    return RoutePair(s, central_order, picked.heads, picked.order, b.central_energy_j, b.game_energy_j), b


def test_side_by_side_views_are_tied_and_carry_a_legend(pair):
    p, _ = pair
    fig = side_by_side_figure(p).figure
    lay = fig["layout"]
    assert lay["xaxis2"]["matches"] == "x" and lay["yaxis2"]["matches"] == "y"
    assert lay["xaxis2"]["title"]["text"] == "x (km)" and lay["yaxis"]["title"]["text"] == "y (km)"
    names = {t["name"] for t in fig["data"] if t.get("showlegend", True)}
    assert {"sensor", "base station", "Central sinks route", "Game's sinks route"} <= names
    assert {t["xaxis"] for t in fig["data"]} == {"x", "x2"}
    texts = " ".join(a["text"] for a in lay["annotations"])
    assert "Central sinks" in texts and "Game's sinks" in texts and "kJ" in texts
    assert side_by_side_figure(None).figure["data"] == []


@pytest.mark.slow
def test_the_exported_figure_keeps_legend_axis_labels_and_table(pair):
    p, b = pair
    svg = comparison_document(p, b, "svg").decode("utf-8")
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    for text in ("x (km)", "y (km)", "base station", "Central sinks route", "energy saved (kJ)", "kJ"):
        assert text in svg, text
    pdf = comparison_document(p, b, "pdf")
    assert pdf.startswith(b"%PDF") and len(pdf) > 5000
    with pytest.raises(ValueError, match="svg"):
        comparison_document(p, b, "jpg")


def test_a_tab_with_its_own_heights_or_animation_hides_the_shared_live_layer():
    assert not ViewOptions().own_live_layer and not ViewOptions(route="best + current").own_live_layer
    for options in (ViewOptions(vertical_exaggeration=6.0), ViewOptions(animation_speed=500.0)):
        assert options.own_live_layer
        v = layer_visibility(options, replaying=False, num_clusters=2)
        assert not any(v[n] for n in (*LIVE_LAYERS, "/ground/scale_bar/label"))
        assert v["/wsn/hulls"] and v["/wsn/labels/c1"]  # the ground layer stays shared
    assert layer_visibility(ViewOptions(), False, 2)["/ground/scale_bar/label"]
