"""Launch sites in the dashboard: sorties drawn from their own site, drives between sites, the texts."""

import dataclasses
import json

import numpy as np

from core.game.compare import cluster_breakdown
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import split_route
from core.results import RouteResult
from dashboard import scene as sb
from dashboard.app import scenario_summary
from dashboard.figures import RoutePair, _route_xy, side_by_side_figure
from dashboard.ledger_texts import sorties_markdown

UAV = UavParams(battery_wh=150.0)


def two_regions() -> Scenario:
    """Two groups of 3 clusters 40 km apart; the base beside the west group, a launch site by the east."""
    rng = np.random.default_rng(3)
    centres = [(0, 0), (3000, 0), (0, 3000), (40000, 0), (43000, 0), (40000, 3000)]
    pos = np.vstack([np.array(c) + rng.normal(0, 200, (4, 2)) for c in centres])
    return Scenario(
        positions=pos,
        cluster=np.repeat(np.arange(6), 4),
        node_ids=np.arange(24),
        cluster_ids=np.arange(6),
        base_station=np.array([1000.0, 1000.0]),
        flight_height_m=100.0,
        launch_sites=np.array([[41000.0, 1000.0]]),
    )


def test_sorties_fly_from_their_sites_with_a_grey_drive_between():
    s = two_regions()
    heads, order = s.central_nodes, np.arange(6)
    plan = split_route(s, heads, order, UAV)
    assert [x.site for x in plan.sorties] == [0, 1]  # the west group from the base, the east from the site
    frame = sb.scene_frame(s)
    points, colors = sb.sortie_route(s, heads, order, plan, frame)
    assert colors.shape == (len(points) - 1, 2, 3)
    assert len(points) - 1 <= sb.route_segment_bound(s)
    base, site = frame.lift(s.sites, 0.0)
    assert np.allclose(points[0], base) and np.allclose(points[-1], site)
    # The drive: a ground segment from the base to the site, grey; every other segment in its sortie's colour.
    drive = [
        i for i in range(len(points) - 1) if np.allclose(points[i], base) and np.allclose(points[i + 1], site)
    ]
    assert len(drive) == 1
    assert (colors[drive[0]] == sb.DRIVE_COLOR).all()
    first = colors[: drive[0]]
    second = colors[drive[0] + 1 :]
    assert (first == sb.sortie_color(0)[1]).all() and (second == sb.sortie_color(1)[1]).all()


def test_the_segment_bound_holds_when_every_sortie_starts_at_a_new_site():
    s = two_regions()
    # A site at every cluster's central node: with a tiny battery each sortie is one sink from its own site.
    s = dataclasses.replace(s, launch_sites=s.positions[s.central_nodes])
    heads, order = s.central_nodes, np.arange(6)
    plan = split_route(s, heads, order, UavParams(battery_wh=3.0))
    assert len(plan.sorties) == 6 and len({x.site for x in plan.sorties}) == 6
    points, _ = sb.sortie_route(s, heads, order, plan, sb.scene_frame(s))
    assert len(points) - 1 <= sb.route_segment_bound(s)


def test_texts_and_figure_name_the_sites():
    s = two_regions()
    heads, order = s.central_nodes, np.arange(6)
    assert "1 launch site(s)" in scenario_summary(s)
    result = RouteResult.from_route(s, UAV, "reference", 0, heads, order, s.tour_length(heads, order))
    text = sorties_markdown(result)
    assert "| from |" in text and "| base |" in text and "| site 1 |" in text
    breakdown = cluster_breakdown(s, UAV, order, heads, order)
    assert np.isclose(breakdown.game_energy_j, result.energy_j)  # over the sorties, not one base flight
    pair = RoutePair(s, order, heads, order, breakdown.central_energy_j, breakdown.game_energy_j, uav=UAV)
    xy = _route_xy(s, heads, order, 1000.0, pair)
    gaps = np.flatnonzero(np.isnan(xy[:, 0]))
    assert len(gaps) == 1  # two sorties
    assert np.allclose(xy[gaps[0] + 1], s.sites[1] / 1000.0) and np.allclose(xy[-1], s.sites[1] / 1000.0)
    figure = json.loads(side_by_side_figure(pair).to_json())  # valid JSON: no NaN reaches the client
    names = [trace.get("name") for trace in figure["data"]]
    assert "launch site" in names
    lines = [t for t in figure["data"] if t.get("mode") == "lines"]
    assert all(None in t["x"] for t in lines)  # the gap between the sorties, as plotly draws it
