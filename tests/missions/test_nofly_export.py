"""Exports around no-fly zones: every leg's detour corners become waypoints at h, the .plan carries the zones
as geofence exclusion polygons, and no segment of any exported file enters a zone (checked from the file's
own coordinates)."""

from __future__ import annotations

import csv
import dataclasses
import io
import json

import numpy as np
import pytest

from core.missions import geo
from core.missions.exporters import render_files, sorties_from_result, write_export
from core.model.nofly import NoFlyZones
from core.model.params import ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from core.solve import solve

ORIGIN = (52.52, 13.40)
UAV = UavParams()
WALLS = (
    np.array([[900.0, -100.0], [1000.0, -100.0], [1000.0, 1500.0], [900.0, 1500.0]]),
    np.array([[2000.0, 500.0], [2100.0, 500.0], [2100.0, 2200.0], [2000.0, 2200.0]]),
)


@pytest.fixture(scope="module")
def zoned():
    """A generated 3 km x 2 km deployment, geo-referenced, with two walls across it; cluster members that
    fall inside a wall stay (they send, but are never sinks)."""
    params = ScenarioParams(
        num_clusters=8, num_sensors=40, width_m=3000.0, depth_m=2000.0, cluster_spread_m=60.0
    )
    base = generate_scenario(params, np.random.default_rng(3), name="walls")
    s = dataclasses.replace(base, origin_latlon=ORIGIN, no_fly=NoFlyZones(WALLS, ("west", "east")))
    return s


@pytest.fixture(scope="module")
def result(zoned):
    return solve(zoned, "reference", 0, time_limit_s=1.0, uav=UAV).to_dict()


def _enters(points_xy: np.ndarray, clearance: float) -> bool:
    """Whether a polyline comes closer than ``clearance`` to a wall (or crosses one)."""
    z = NoFlyZones(WALLS, clearance_m=clearance)
    return bool(z.blocked(points_xy[:-1], points_xy[1:]).any())


def _local(lat, lon) -> np.ndarray:
    x, y = geo.to_local(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float), ORIGIN)
    return np.column_stack([x, y])


def test_the_route_goes_around_and_the_straight_one_would_not(zoned, result):
    (route,) = sorties_from_result(result, zoned, UAV)
    straight = np.vstack([route.start_xy, route.sink_xy, route.start_xy])
    assert _enters(straight, 0.0)  # the walls are in the way of the straight legs
    flown = route.flown_xy()
    assert len(flown) > len(straight)
    assert not _enters(flown, 1.99)  # keeps the 2 m clearance
    length = np.linalg.norm(np.diff(flown, axis=0), axis=1).sum()
    assert length == pytest.approx(route.tour_length_m, abs=1e-6)  # the exported path is what was priced
    assert not zoned.in_no_fly[route.nodes].any()


def test_plan_has_detour_waypoints_and_the_geofence(zoned, result, tmp_path):
    ((path, text),) = render_files("plan", result, zoned, UAV, tmp_path / "m.plan")
    doc = json.loads(text)
    items = doc["mission"]["items"]
    (route,) = sorties_from_result(result, zoned, UAV)
    waypoints = [it for it in items if it["command"] == 16]
    assert len(waypoints) == len(route.waypoints()) > len(route.nodes)
    assert all(it["params"][6] == zoned.flight_height_m for it in waypoints)
    holds = [it["params"][0] for it in waypoints]
    assert sum(h > 0 for h in holds) == len(route.nodes)  # detour corners do not hold
    home = doc["mission"]["plannedHomePosition"]
    xy = _local(
        [home[0]] + [it["params"][4] for it in waypoints] + [home[0]],
        [home[1]] + [it["params"][5] for it in waypoints] + [home[1]],
    )
    assert not _enters(xy, 1.99)
    fence = doc["geoFence"]["polygons"]
    assert [f["inclusion"] for f in fence] == [False, False]
    for f, wall in zip(fence, WALLS):
        back = _local(*np.array(f["polygon"]).T)
        assert np.abs(back - wall).max() < 1e-6


def test_waypoints_geojson_and_csv_keep_out_too(zoned, result, tmp_path):
    ((_, wpl),) = render_files("waypoints", result, zoned, UAV, tmp_path / "m.waypoints")
    rows = [line.split("\t") for line in wpl.splitlines()[1:]]
    flown = [(float(r[8]), float(r[9])) for r in rows if r[3] in ("16", "22")]
    xy = _local(*np.array(flown).T)
    assert not _enters(np.vstack([xy, xy[:1]]), 1.99)

    ((_, gj),) = render_files("geojson", result, zoned, UAV, tmp_path / "m.geojson")
    doc = json.loads(gj)
    (line,) = [f for f in doc["features"] if f["properties"]["kind"] == "route"]
    lon, lat = np.array(line["geometry"]["coordinates"]).T
    assert not _enters(_local(lat, lon), 1.99)
    zones = [f for f in doc["features"] if f["properties"]["kind"] == "no_fly"]
    assert [z["properties"]["name"] for z in zones] == ["west", "east"]

    ((_, text),) = render_files("csv", result, zoned, UAV, tmp_path / "m.csv")
    table = list(csv.DictReader(io.StringIO(text)))
    xy = np.array([[float(r["x_m"]), float(r["y_m"])] for r in table])
    assert not _enters(xy, 1.99)
    assert {r["kind"] for r in table} == {"base", "sink", "detour"}
    assert all(float(r["alt_m"]) == zoned.flight_height_m for r in table if r["kind"] == "detour")


def test_geojson_reimports_with_the_zones_beside_it(zoned, result, tmp_path):
    from core.missions.importers import import_sensors

    p = write_export(tmp_path / "m.geojson", "geojson", result, zoned, UAV)[0]
    back = import_sensors(p)
    assert back.num_sensors == zoned.num_sensors


def test_mavsdk_reads_the_plan(zoned, result, tmp_path, mavsdk_mission):
    (path,) = write_export(tmp_path / "m.plan", "plan", result, zoned, UAV)
    items = mavsdk_mission.import_qgroundcontrol_mission(str(path)).mission_items
    (route,) = sorties_from_result(result, zoned, UAV)
    assert [it.command for it in items] == [22] + [16] * len(route.waypoints()) + [20]
    xy = _local([it.x * 1e-7 for it in items[:-1]], [it.y * 1e-7 for it in items[:-1]])
    assert not _enters(np.vstack([xy, xy[:1]]), 1.9)  # degrees x 1e7: centimetres
