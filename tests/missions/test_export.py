"""Exporting a solved route: QGroundControl .plan, GeoJSON (re-import round trip), waypoint CSV, CLI."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.missions import geo
from core.missions.exporters import write_export
from core.missions.formats.csv import to_waypoints_csv
from core.missions.formats.geojson import to_geojson
from core.missions.formats.plan import to_qgc_plan
from core.missions.importers import import_sensors
from core.missions.routes import ExportError, load_result, route_from_result
from core.model.scenario import Scenario
from core.results import RouteResult
from tests.helpers import EXPORT_UAV, REPO, latlon_csv, make_result, save_result

UAV = EXPORT_UAV


@pytest.fixture
def geo_scenario(tmp_path) -> Scenario:
    return import_sensors(latlon_csv(tmp_path), num_clusters=5, seed=1)


@pytest.fixture
def metric_scenario(tmp_path) -> Scenario:
    p = tmp_path / "metric.csv"
    rng = np.random.default_rng(2)
    p.write_text("x,y\n" + "".join(f"{x},{y}\n" for x, y in rng.uniform(0, 3000, (30, 2))))
    return import_sensors(p, num_clusters=4, base_station=(0.0, 1500.0))


# --------------------------------------------------------------------------------------------- .plan


def validate_qgc_plan(plan: dict, height: float) -> None:
    """QGC's documented plan file structure (docs.qgroundcontrol.com, "Plan File Format")."""
    assert plan["fileType"] == "Plan" and plan["version"] == 1 and plan["groundStation"] == "QGroundControl"
    assert plan["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert plan["rallyPoints"] == {"points": [], "version": 2}
    mission = plan["mission"]
    assert mission["version"] == 2
    assert isinstance(mission["firmwareType"], int) and isinstance(mission["vehicleType"], int)
    assert mission["cruiseSpeed"] > 0 and mission["hoverSpeed"] > 0
    home = mission["plannedHomePosition"]
    assert len(home) == 3 and -90 <= home[0] <= 90 and -180 <= home[1] <= 180
    items = mission["items"]
    assert len(items) >= 1
    for seq, item in enumerate(items, start=1):
        assert set(item) >= {
            "type",
            "autoContinue",
            "command",
            "doJumpId",
            "frame",
            "params",
            "Altitude",
            "AltitudeMode",
            "AMSLAltAboveTerrain",
        }
        assert item["type"] == "SimpleItem" and item["autoContinue"] is True
        assert item["command"] in {16, 20, 22}
        assert item["doJumpId"] == seq
        assert item["frame"] == 3 and item["AltitudeMode"] == 1 and item["AMSLAltAboveTerrain"] is None
        assert item["Altitude"] == height
        params = item["params"]
        assert len(params) == 7 and all(v is None or isinstance(v, (int, float)) for v in params)
        if item["command"] in (16, 22):
            assert -90 <= params[4] <= 90 and -180 <= params[5] <= 180 and params[6] == height
    assert items[0]["command"] == 22
    assert items[-1]["command"] == 20
    assert all(item["command"] == 16 for item in items[1:-1])
    json.dumps(plan, allow_nan=False)  # strict JSON: no NaN


def test_plan_is_a_valid_qgc_plan_with_hold_times(geo_scenario):
    order = np.array([3, 0, 4, 1, 2])
    result = make_result(geo_scenario, order)
    plan = to_qgc_plan(result, geo_scenario, UAV)
    h = geo_scenario.flight_height_m
    validate_qgc_plan(plan, h)
    items = plan["mission"]["items"]
    waypoints = items[1:-1]
    assert len(waypoints) == geo_scenario.num_clusters
    # hold time = the cluster's data volume / r_trans, eq (6), in visiting order
    volumes = geo_scenario.cluster_data_volume(UAV.data_volume_bits)
    hold = volumes[order] / UAV.transmission_rate_bps
    assert [w["params"][0] for w in waypoints] == pytest.approx(hold.tolist())
    assert sum(w["params"][0] for w in waypoints) == pytest.approx(volumes.sum() / UAV.transmission_rate_bps)
    # waypoints sit at the heads, in visiting order; take-off and home at the base station
    heads = geo_scenario.central_nodes[order]
    lat, lon = geo.to_latlon(
        geo_scenario.positions[heads, 0], geo_scenario.positions[heads, 1], geo_scenario.origin_latlon
    )
    assert [w["params"][4] for w in waypoints] == pytest.approx(lat.tolist(), abs=1e-12)
    assert [w["params"][5] for w in waypoints] == pytest.approx(lon.tolist(), abs=1e-12)
    blat, blon = geo.to_latlon(*geo_scenario.base_station, geo_scenario.origin_latlon)
    assert items[0]["params"][4:6] == pytest.approx([float(blat), float(blon)])
    assert plan["mission"]["plannedHomePosition"][:2] == pytest.approx([float(blat), float(blon)])
    assert plan["mission"]["cruiseSpeed"] == UAV.speed_mps


def test_metric_only_scenario_refuses_a_plan(metric_scenario, tmp_path):
    result = make_result(metric_scenario)
    with pytest.raises(
        ExportError,
        match=r"a \.plan needs a geo-referenced scenario \(origin lat/lon\); "
        r"this one is metric-only",
    ):
        to_qgc_plan(result, metric_scenario, UAV)
    out = tmp_path / "mission.plan"
    out.write_text("old")
    with pytest.raises(ExportError):
        write_export(out, "plan", result, metric_scenario, UAV)
    assert out.read_text() == "old"  # untouched, and no temporary file left behind
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_scenario_without_base_starts_at_the_first_sink(geo_scenario):
    doc = geo_scenario.to_dict()
    doc["base_station"] = None
    cycle = Scenario.from_dict(doc)
    result = make_result(cycle, [2, 0, 1, 4, 3])
    route = route_from_result(result, cycle, UAV)
    assert not route.has_base and np.allclose(route.start_xy, route.sink_xy[0])
    plan = to_qgc_plan(result, cycle, UAV)
    validate_qgc_plan(plan, cycle.flight_height_m)
    items = plan["mission"]["items"]
    assert items[0]["params"][4:6] == pytest.approx(items[1]["params"][4:6])
    assert route.flight_length_m == pytest.approx(result["flight_length_m"])


# --------------------------------------------------------------------------------------------- GeoJSON


def _by_id(s: Scenario) -> dict[int, np.ndarray]:
    return {int(i): p for i, p in zip(s.node_ids, s.positions)}


def test_geojson_round_trip_keeps_positions_within_a_centimetre(geo_scenario, tmp_path):
    """lat/lon CSV -> Scenario -> result -> GeoJSON -> re-import the exported sensor Points."""
    result = make_result(geo_scenario)
    out = tmp_path / "route.geojson"
    write_export(out, "geojson", result, geo_scenario, UAV)
    doc = json.loads(out.read_text())
    assert doc["type"] == "FeatureCollection" and "crs" not in doc
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("route") == 1 and kinds.count("sink") == 5 and kinds.count("base") == 1
    assert kinds.count("sensor") == geo_scenario.num_sensors
    sensors_only = {
        "type": "FeatureCollection",
        "features": [f for f in doc["features"] if f["properties"]["kind"] == "sensor"],
    }
    (tmp_path / "sensors.geojson").write_text(json.dumps(sensors_only))
    for path in (tmp_path / "sensors.geojson", out):  # the sensor Points alone, and the whole export
        again = import_sensors(path)
        before, after = _by_id(geo_scenario), _by_id(again)
        assert before.keys() == after.keys()
        # the re-import has its own origin (the centroid of the exported points): compare on the ground
        lat0, lon0 = geo.to_latlon(*np.array(list(before.values())).T, geo_scenario.origin_latlon)
        lat1, lon1 = geo.to_latlon(*np.array([after[i] for i in before]).T, again.origin_latlon)
        x, y = geo.to_local(lat1, lon1, geo_scenario.origin_latlon)
        shift = np.hypot(
            x - geo.to_local(lat0, lon0, geo_scenario.origin_latlon)[0],
            y - geo.to_local(lat0, lon0, geo_scenario.origin_latlon)[1],
        )
        assert shift.max() < 0.01
        assert np.allclose(again.origin_latlon, geo_scenario.origin_latlon, atol=1e-9)
        assert np.abs(np.array([after[i] for i in before]) - np.array(list(before.values()))).max() < 0.01
        # clusters and volumes come back too
        cl0 = {
            int(i): int(geo_scenario.cluster_ids[c])
            for i, c in zip(geo_scenario.node_ids, geo_scenario.cluster)
        }
        cl1 = {int(i): int(again.cluster_ids[c]) for i, c in zip(again.node_ids, again.cluster)}
        assert cl0 == cl1
        assert again.data_volume_bits == pytest.approx(geo_scenario.data_volume_bits)
    assert np.abs(again.base_station - geo_scenario.base_station).max() < 0.01


def test_geojson_route_and_sinks(geo_scenario):
    order = [4, 3, 2, 1, 0]
    result = make_result(geo_scenario, order)
    doc = to_geojson(result, geo_scenario, UAV)
    route = doc["features"][0]
    assert route["geometry"]["type"] == "LineString"
    line = route["geometry"]["coordinates"]
    assert len(line) == geo_scenario.num_clusters + 2 and line[0] == line[-1]
    props = route["properties"]
    assert props["algo"] == "hand" and props["height_m"] == geo_scenario.flight_height_m
    assert props["energy_j"] == pytest.approx(result["energy_j"])
    assert props["flight_length_m"] == pytest.approx(result["flight_length_m"])
    sinks = [f for f in doc["features"] if f["properties"]["kind"] == "sink"]
    assert [s["properties"]["order"] for s in sinks] == list(range(5))
    assert [s["properties"]["cluster"] for s in sinks] == [int(geo_scenario.cluster_ids[c]) for c in order]
    assert [s["geometry"]["coordinates"] for s in sinks] == line[1:-1]
    volumes = geo_scenario.cluster_data_volume(UAV.data_volume_bits)
    assert [s["properties"]["hold_s"] for s in sinks] == pytest.approx(
        (volumes[order] / UAV.transmission_rate_bps).tolist()
    )
    lon, lat = line[1]
    assert -90 <= lat <= 90 and abs(lat - 48.137) < 0.1 and abs(lon - 11.575) < 0.1  # [lon, lat] order


def test_metric_geojson_says_so_and_reimports(metric_scenario, tmp_path):
    result = make_result(metric_scenario)
    out = tmp_path / "route.geojson"
    write_export(out, "geojson", result, metric_scenario, UAV)
    doc = json.loads(out.read_text())
    assert doc["crs"] == "local metric, metres"
    again = import_sensors(out)
    assert again.origin_latlon is None and again.data_volume_bits is None  # the UAV default, as before
    assert np.allclose(again.positions, metric_scenario.positions)
    assert np.allclose(again.base_station, metric_scenario.base_station)


# --------------------------------------------------------------------------------------------- CSV


def test_waypoints_csv(geo_scenario, metric_scenario):
    order = [1, 0, 2, 4, 3]
    result = make_result(geo_scenario, order)
    rows = list(csv.DictReader(io.StringIO(to_waypoints_csv(result, geo_scenario, UAV))))
    assert list(rows[0]) == [
        "seq",
        "kind",
        "cluster",
        "node_id",
        "x_m",
        "y_m",
        "lat",
        "lon",
        "alt_m",
        "hold_s",
        "sortie",
        "site",
        "battery_left_j",
        "return_j",
    ]
    assert {r["sortie"] for r in rows} == {"1"}
    assert [r["kind"] for r in rows] == ["base"] + ["sink"] * 5 + ["base"]
    assert [int(r["seq"]) for r in rows] == list(range(7))
    sinks = rows[1:-1]
    heads = geo_scenario.central_nodes[order]
    assert [int(r["node_id"]) for r in sinks] == geo_scenario.node_ids[heads].tolist()
    assert [int(r["cluster"]) for r in sinks] == [int(geo_scenario.cluster_ids[c]) for c in order]
    assert np.allclose([[float(r["x_m"]), float(r["y_m"])] for r in sinks], geo_scenario.positions[heads])
    assert all(float(r["alt_m"]) == geo_scenario.flight_height_m for r in sinks)
    volumes = geo_scenario.cluster_data_volume(UAV.data_volume_bits)
    hold = volumes[order] / UAV.transmission_rate_bps
    assert [float(r["hold_s"]) for r in sinks] == pytest.approx(hold.tolist())
    assert float(rows[0]["alt_m"]) == 0 and float(rows[0]["hold_s"]) == 0
    lat, lon = geo.to_latlon(float(sinks[0]["x_m"]), float(sinks[0]["y_m"]), geo_scenario.origin_latlon)
    assert float(sinks[0]["lat"]) == pytest.approx(float(lat))
    assert float(sinks[0]["lon"]) == pytest.approx(float(lon))
    text = to_waypoints_csv(make_result(metric_scenario), metric_scenario, UAV)
    metric_rows = list(csv.DictReader(io.StringIO(text)))
    assert "lat" not in metric_rows[0] and len(metric_rows) == metric_scenario.num_clusters + 2


# --------------------------------------------------------------------------------------------- load_result


def test_load_result_round_trip(geo_scenario, tmp_path):
    result = make_result(geo_scenario)
    loaded, scenario, uav = load_result(save_result(tmp_path, result))
    assert loaded == result and uav == UAV
    assert RouteResult.from_dict(result).order == tuple(int(c) for c in geo_scenario.cluster_ids)
    assert np.allclose(scenario.positions, geo_scenario.positions)
    assert scenario.origin_latlon == pytest.approx(geo_scenario.origin_latlon)


def _edit(result: dict, **changes) -> dict:
    return {**result, **changes}


BAD_RESULTS = [
    (lambda r: "{not json", "not valid JSON"),
    (lambda r: [1, 2], "a result must be a JSON object"),
    (lambda r: {k: v for k, v in r.items() if k != "tour"}, "not a solver result: no 'tour'"),
    (lambda r: _edit(r, scenario=None), "has no scenario (an explicit-distance instance)"),
    (lambda r: _edit(r, algo=3), "'algo' must be a string"),
    (lambda r: _edit(r, heads=r["heads"][:-1]), "'heads' must be a list of K=5 integer node ids"),
    (lambda r: _edit(r, heads=[r["heads"][1]] + r["heads"][1:]), "is not in cluster"),
    (lambda r: _edit(r, heads=[424242] + r["heads"][1:]), "head 424242 of cluster 0 is not a sensor"),
    (lambda r: _edit(r, tour=[r["tour"][0]] * 5), "tour visits node"),
    (
        lambda r: _edit(r, tour=r["tour"][:-1] + [1001 if r["heads"][0] != 1001 else 1002]),
        "which is not one of the heads",
    ),
    (lambda r: _edit(r, tour=r["tour"][:-1] + [True]), "'tour' must be a list"),
    (lambda r: _edit(r, uav={**r["uav"], "wings": 2}), "uav has an unknown field 'wings'"),
    (lambda r: _edit(r, uav={**r["uav"], "speed_mps": -1.0}), "uav: speed_mps must be a finite number > 0"),
    (lambda r: _edit(r, uav=None), "'uav' must be an object"),
    (lambda r: _edit(r, cluster_ids=[9, 8, 7, 6, 5]), "'cluster_ids' differ"),
    (lambda r: _edit(r, seed="0"), "'seed' must be an integer"),
    (lambda r: _edit(r, scenario={"sensors": []}), "'sensors' must be a non-empty list"),
]


@pytest.mark.parametrize("edit, message", BAD_RESULTS, ids=[m[:30] for _, m in BAD_RESULTS])
def test_bad_result_is_refused_in_one_line(geo_scenario, tmp_path, edit, message):
    bad = edit(make_result(geo_scenario))
    p = tmp_path / "result.json"
    p.write_text(bad if isinstance(bad, str) else json.dumps(bad))
    with pytest.raises(ExportError) as info:
        load_result(p)
    assert message in str(info.value) and "\n" not in str(info.value)


# --------------------------------------------------------------------------------------------- CLI


def run_cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "core", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )


@pytest.mark.slow
def test_cli_import_then_export(tmp_path):
    src = latlon_csv(tmp_path)
    out = tmp_path / "scenario.json"
    done = run_cli(
        "import",
        str(src),
        "--out",
        str(out),
        "--clusters",
        "4",
        "--balanced",
        "--seed",
        "3",
        "--height",
        "60",
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("\n") == 1 and "40 sensors, 4 clusters" in done.stdout
    assert "geo-referenced" in done.stdout
    scenario = Scenario.load(out)
    assert scenario.num_clusters == 4 and scenario.flight_height_m == 60.0
    assert scenario.origin_latlon is not None
    sizes = scenario.cluster_sizes
    assert sizes.max() - sizes.min() <= 1
    result = save_result(tmp_path, make_result(scenario))
    for fmt, name in (("plan", "m.plan"), ("geojson", "m.geojson"), ("csv", "m.csv")):
        done = run_cli("export", str(result), "--format", fmt, "--out", str(tmp_path / name))
        assert done.returncode == 0, done.stderr
        assert (tmp_path / name).is_file()
    validate_qgc_plan(json.loads((tmp_path / "m.plan").read_text()), 60.0)
    done = run_cli("export", str(result), "--out", str(tmp_path / "inferred.plan"))  # format from the suffix
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "inferred.plan").read_text())["fileType"] == "Plan"


def test_cli_import_with_base_and_metric_summary(tmp_path):
    src = tmp_path / "m.csv"
    src.write_text("x,y,cluster\n0,0,1\n10,0,1\n500,500,2\n510,500,2\n")
    out = tmp_path / "scenario.json"
    done = run_cli("import", str(src), "--out", str(out), "--base=-5,3")
    assert done.returncode == 0, done.stderr
    assert "metric-only" in done.stdout
    assert Scenario.load(out).base_station.tolist() == [-5.0, 3.0]


@pytest.mark.parametrize(
    "args, content, message",
    [
        (
            ["import", "{src}", "--out", "{out}", "--clusters", "2"],
            "x,y\n0,0\n1,abc\n",
            "line 3: column 'y' is not a number",
        ),
        (["import", "{src}", "--out", "{out}"], "x,y\n0,0\n1,1\n", "give num_clusters"),
        (["import", "{src}", "--out", "{out}", "--clusters", "2", "--base", "1;2"], "x,y\n0,0\n1,1\n", "X,Y"),
        (["import", "{src}", "--out", "{out}", "--clusters", "2"], b"\xff\xfe\x00", "not UTF-8"),
    ],
)
def test_cli_import_bad_file_exits_2_with_one_line(tmp_path, args, content, message):
    src = tmp_path / "bad.csv"
    src.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = tmp_path / "scenario.json"
    done = run_cli(*[a.format(src=src, out=out) for a in args])
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and message in done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    assert not out.exists()


@pytest.mark.slow
def test_cli_export_metric_plan_exits_2(metric_scenario, tmp_path):
    result = save_result(tmp_path, make_result(metric_scenario))
    done = run_cli("export", str(result), "--format", "plan", "--out", str(tmp_path / "m.plan"))
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "needs a geo-referenced scenario" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "m.plan").exists()
    done = run_cli("export", str(tmp_path / "missing.json"), "--out", str(tmp_path / "m.csv"))
    assert done.returncode == 2 and "cannot read" in done.stderr and "Traceback" not in done.stderr
    done = run_cli("export", str(result), "--out", str(tmp_path / "m.kml"))
    assert done.returncode == 2 and "--format" in done.stderr
