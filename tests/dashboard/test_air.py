"""The dashboard in a wind and around no-fly zones, without a server: the distances shown are ground ones
while the energies are priced from the planning lengths, the scene's route bends around the zones within
the route node's fixed bound, the zones' prisms and the wind arrow, the legend's lines, the way home per
sortie and the launcher's options."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from core.game.compare import cluster_breakdown
from core.game.game import StackelbergGame
from core.missions.routes import sorties_from_result
from core.model.nofly import NoFlyZones
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from core.model.wind import Wind
from core.results import RouteResult
from core.routing.objective import RouteObjective
from dashboard import scene as sb
from dashboard.baseline import CentralBaseline, baseline_energy_j
from dashboard.cli import build_parser, flown_scenario, main
from dashboard.ledger_texts import way_home_markdown
from dashboard.tab_view.legend_view import NO_FLY_ENTRY, WIND_ENTRY, entries
from dashboard.texts import comparison_markdown, format_length, ground_tour_length, status_markdown
from tests.helpers import one_torch_thread

WALL = np.array([[3400.0, -100.0], [3600.0, -100.0], [3600.0, 1500.0], [3400.0, 1500.0]])
"""A wall across the lower three quarters of the 7 km x 2 km area: legs across x = 3.5 km go round it."""


def small(seed: int = 0):
    return generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(seed))


def west_to_east(s) -> np.ndarray:
    """The clusters in the order of their central nodes' x: a short tour, one flight of the default UAV."""
    return np.argsort(s.positions[s.central_nodes, 0])


@pytest.fixture(scope="module")
def windy():
    """A game in a wind of 8 m/s from the west around the wall, before any epoch (its first route)."""
    s = dataclasses.replace(small(), wind=Wind(8.0, 270.0), no_fly=NoFlyZones((WALL,), ("wall",)))
    with one_torch_thread():
        game = StackelbergGame(s, "gf-dueling", seed=0, game=GameParams(nop_epochs=40, rounds=1))
    snap = game.snapshot()
    heads, order = snap.scenario.central_nodes, west_to_east(snap.scenario)
    length = snap.scenario.tour_length(heads, order)  # planning length, as the game keeps it
    return dataclasses.replace(snap, best_heads=heads, best_order=order, best_tour_length=length)


def test_the_status_shows_the_ground_distance_flown_not_the_planning_one(windy):
    s = windy
    ground = s.scenario.ground_flight_length(s.best_heads, s.best_order)
    planning = s.scenario.flight_length(s.best_heads, s.best_order)
    assert abs(ground - planning) > 50  # the wind makes them differ by more than the 10 m shown
    text = status_markdown(s)
    assert f"{format_length(ground)} flown" in text and format_length(planning) not in text
    assert f"Best energy: **{float(s.best_energy_j) / 1e3:,.1f} kJ**" in text  # priced from planning lengths


def test_the_comparison_shows_ground_tour_lengths_and_prices_the_central_route_in_the_wind(windy):
    s = windy
    ground_scenario = s.scenario.ground
    central = ground_scenario.central_nodes
    order = np.arange(s.scenario.num_clusters)
    baseline = CentralBaseline(central, order, ground_scenario.tour_length(central, order), "test", 0.0)
    text = comparison_markdown(s, baseline)
    assert ground_tour_length(s) == pytest.approx(ground_scenario.tour_length(s.best_heads, s.best_order))
    assert (
        f"| Tour length | {format_length(baseline.tour_length)} | {format_length(ground_tour_length(s))} |"
        in text
    )
    objective = RouteObjective(s.scenario, s.uav, s.params)
    planned = s.scenario.tour_length(central, order)
    assert planned != pytest.approx(baseline.tour_length)
    assert baseline_energy_j(s, baseline) == pytest.approx(
        float(objective.uav_energy(central, order, planned))
    )


def test_the_per_cluster_breakdown_gives_ground_lengths_in_a_wind(windy):
    s = windy
    ground = s.scenario.ground
    order = np.arange(s.scenario.num_clusters)
    b = cluster_breakdown(s.scenario, s.uav, order, s.best_heads, s.best_order)
    still = cluster_breakdown(ground, s.uav, order, s.best_heads, s.best_order)
    assert b.game_length == pytest.approx(ground.tour_length(s.best_heads, s.best_order))
    assert b.central_length == pytest.approx(still.central_length)
    assert [r.length_saved for r in b.rows] == pytest.approx([r.length_saved for r in still.rows])
    assert b.game_energy_j == pytest.approx(float(s.best_energy_j))  # the wind's energy, not still air's


def test_the_drawn_route_bends_around_the_zone_within_the_node_bound(windy):
    s = windy
    frame = sb.scene_frame(s.scenario, 3.0)
    pts, colors = sb.sortie_route(s.scenario, s.best_heads, s.best_order, s.best_sorties, frame)
    xy = pts[:, :2].astype(float) * frame.units_per_scene + frame.origin
    stops = np.vstack([s.scenario.base_station, s.scenario.positions[s.best_heads[s.best_order]]])
    straight = np.vstack([stops, stops[:1]])
    zone = NoFlyZones((WALL,), clearance_m=1.0)  # float32 scene points sit within 1 mm of the corners
    assert zone.blocked(straight[:-1], straight[1:]).any()  # the straight tour would cross the wall
    assert not zone.blocked(xy[:-1], xy[1:]).any()
    assert len(pts) - 1 <= sb.route_segment_bound(s.scenario) and len(colors) == len(pts) - 1
    corners = sb.detour_corner_bound(s.scenario)
    assert corners == len(s.scenario.no_fly.graph_vertices) > 0
    assert sb.route_segment_bound(s.scenario) == sb.route_segment_bound(small()) + 2 * 8 * corners * 4


def test_prisms_cover_each_zone_and_rise_to_flight_height():
    l_shape = np.array([[0, 0], [400, 0], [400, 100], [100, 100], [100, 300], [0, 300]], dtype=float)
    tri = sb.triangulate(l_shape)

    def area2(a, b, c):
        (x1, y1), (x2, y2) = l_shape[b] - l_shape[a], l_shape[c] - l_shape[a]
        return abs(x1 * y2 - x2 * y1)

    area = sum(area2(*t) for t in tri) / 2
    assert len(tri) == 4 and area == pytest.approx(400 * 100 + 100 * 200)
    frame = sb.scene_frame(small(), 3.0)
    vertices, faces = sb.prism_mesh((l_shape, WALL), frame, 100.0)
    assert vertices.shape == (2 * (6 + 4), 3) and faces.max() < len(vertices)
    assert vertices[:, 2].min() == 0 and vertices[:, 2].max() == pytest.approx(frame.z(100.0))
    assert len(faces) == 2 * 6 + 4 + 2 * 4 + 2


@pytest.mark.parametrize(("from_deg", "yaw_deg"), [(270, 0), (0, -90), (90, 180), (180, 90), (225, 45)])
def test_the_wind_arrow_points_where_the_air_goes(from_deg, yaw_deg):
    frame = sb.scene_frame(small(), 3.0)
    centre, wxyz, length = sb.wind_arrow_pose(frame, Wind(8.0, from_deg), 100.0)
    yaw = math.degrees(2 * math.atan2(wxyz[3], wxyz[0]))
    assert (yaw - yaw_deg + 180) % 360 - 180 == pytest.approx(0, abs=1e-9)
    width, depth = frame.size
    assert 0 < centre[0] < width and 0 < centre[1] < depth and centre[2] == pytest.approx(frame.z(100.0))
    assert length == pytest.approx(0.1 * max(width, depth))
    assert sb.wind_label(Wind(8.0, from_deg)) == f"wind 8 m/s from {from_deg}°"


def test_the_legend_lists_the_wind_and_the_zones_only_when_drawn():
    plain = entries(False)
    assert WIND_ENTRY not in plain and NO_FLY_ENTRY not in plain
    both = entries(True, wind=True, no_fly=True)
    assert both[-2:] == (WIND_ENTRY, NO_FLY_ENTRY) and len(both) == len(plain) + 3


def test_the_way_home_names_the_point_of_no_return():
    s = small()
    heads, order = s.central_nodes, west_to_east(s)
    doc = RouteResult.from_route(
        s, UavParams(), "hand", 0, heads, order, s.tour_length(heads, order)
    ).to_dict()
    assert len(doc["sorties"]) == 1  # one flight with the default battery
    fits = way_home_markdown(sorties_from_result(doc, s, UavParams()), s)
    assert "Home in reach from every sink" in fits and "⚠" not in fits
    (route,) = sorties_from_result(doc, s, UavParams(battery_wh=60.0))  # the same sortie, a smaller battery
    assert route.homing.point_of_no_return is not None
    text = way_home_markdown([route], s)
    assert "Point of no return: sortie 1" in text and "| # | colour | least margin at |" in text
    bad = route.homing.first_out_of_reach()
    assert f"sink {bad + 1} (C{int(s.cluster_ids[order[bad]])}): out of reach" in text


def test_the_launcher_applies_wind_and_zones_as_solve_does(tmp_path):
    zones = tmp_path / "zones.geojson"
    zones.write_text(
        '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"name": "wall"}, '
        '"geometry": {"type": "Polygon", "coordinates": [' + str(WALL.tolist() + [WALL[0].tolist()]) + "]}}]}"
    )
    args = build_parser("t").parse_args(
        ["--wind", "8,270", "--no-fly", str(zones), "--no-fly-clearance", "5"]
    )
    s = flown_scenario(None, args)
    assert s.wind == Wind(8.0, 270.0) and s.no_fly.names == ("wall",) and s.no_fly.clearance_m == 5.0
    assert s.num_clusters == 20  # the paper's setting from --scenario-seed
    any_dir = flown_scenario(small(), build_parser("t").parse_args(["--wind-any", "5"]))
    assert any_dir.wind.any_direction and any_dir.num_clusters == 8


def test_a_wind_the_uav_cannot_fly_in_fails_in_one_line(capsys):
    assert main(["--wind", "15,270", "--no-record"], prog="t") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --wind: wind 15 m/s from 270°") and "maximum 20 m/s" in err
    assert len(err.splitlines()) == 1
    assert main(["--no-fly", "/no/such/zones.geojson"], prog="t") == 2
    err = capsys.readouterr().err.strip()
    assert "/no/such/zones.geojson: cannot read" in err and len(err.splitlines()) == 1


def test_the_argument_namespace_without_wind_changes_nothing():
    args = SimpleNamespace(wind=None, wind_any=None, no_fly=None, no_fly_clearance=2.0, scenario_seed=0)
    s = small()
    assert flown_scenario(s, args) is s
