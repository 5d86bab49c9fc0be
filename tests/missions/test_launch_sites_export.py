"""Launch sites in the exports: every .plan takes off from its sortie's site, GeoJSON and CSV name the sites
(and the GeoJSON reads back with them), a result's bad ``sorties[i].site`` is refused, MAVSDK reads a
launch-site plan."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import re

import numpy as np
import pytest

from core.cli import main
from core.missions import geo
from core.missions.exporters import write_export
from core.missions.formats.csv import to_waypoints_csv
from core.missions.formats.geojson import to_geojson
from core.missions.importers import import_sensors
from core.missions.routes import ExportError, load_result, sorties_from_result
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import split_route
from core.results import RouteResult
from tests.helpers import check_mavsdk_items, make_result, plan_energy, save_result

ORIGIN = (47.37, 8.54)
UAV = UavParams(battery_wh=60.0)  # 172.8 kJ usable: about 9 km of flight

# Clusters 5 and 6 within 1.5 km of the base, 7 and 8 about 12 km east (each with a member facing the base
# and one facing launch site 1 at 14 km east); launch site 2 far west helps no one.
DESIGN_SENSORS = [
    (800.0, 600.0, 5),
    (1300.0, 900.0, 5),
    (900.0, -700.0, 6),
    (1400.0, -500.0, 6),
    (11_500.0, 1000.0, 7),
    (12_500.0, 1200.0, 7),
    (11_600.0, -900.0, 8),
    (12_600.0, -1100.0, 8),
]
DESIGN_BASE = (0.0, 0.0)
DESIGN_SITES = [(14_000.0, 0.0), (-5000.0, 5000.0)]


def _local(scenario_origin, points) -> np.ndarray:
    """Design points (metres around ORIGIN) in the imported scenario's frame (around the sensors'
    centroid)."""
    pts = np.asarray(points, dtype=float)
    lat, lon = geo.to_latlon(pts[:, 0], pts[:, 1], ORIGIN)
    x, y = geo.to_local(lat, lon, scenario_origin)
    return np.column_stack([x, y])


@pytest.fixture
def sited(tmp_path) -> Scenario:
    """The design imported from a lat/lon CSV (so that its origin is the sensors' centroid, as a re-import
    computes it), with the base and two launch sites."""
    xy = np.array([s[:2] for s in DESIGN_SENSORS])
    lat, lon = geo.to_latlon(xy[:, 0], xy[:, 1], ORIGIN)
    rows = "".join(
        f"{100 + i},{float(a)!r},{float(b)!r},{c}\n"
        for i, (a, b, (_, _, c)) in enumerate(zip(lat, lon, DESIGN_SENSORS))
    )
    p = tmp_path / "design.csv"
    p.write_text("id,lat,lon,cluster\n" + rows)
    s = import_sensors(p, seed=0)
    return dataclasses.replace(
        s,
        base_station=_local(s.origin_latlon, [DESIGN_BASE])[0],
        launch_sites=_local(s.origin_latlon, DESIGN_SITES),
    )


def _route(s: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The best route: the near clusters from the base, the far ones from site 1 with their site-side
    sinks."""
    index = {int(n): i for i, n in enumerate(s.node_ids)}
    return np.array([index[100], index[102], index[105], index[107]]), np.arange(4)


@pytest.fixture
def result(sited) -> dict:
    heads, order = _route(sited)
    doc = RouteResult.from_route(
        sited, UAV, "hand", 0, heads, order, sited.tour_length(heads, order)
    ).to_dict()
    assert [x["site"] for x in doc["sorties"]] == [0, 1]
    return doc


def _latlon(s: Scenario, xy) -> tuple[float, float]:
    lat, lon = geo.to_latlon(float(xy[0]), float(xy[1]), s.origin_latlon)
    return float(lat), float(lon)


# --------------------------------------------------------------------------------------------- .plan


def test_every_plan_takes_off_from_its_sorties_site(sited, result, tmp_path):
    written = write_export(tmp_path / "mission.plan", "plan", result, sited, UAV)
    assert [p.name for p in written] == ["mission-1.plan", "mission-2.plan"]
    for p, sortie in zip(written, result["sorties"]):
        plan = json.loads(p.read_text())
        home = plan["mission"]["plannedHomePosition"]
        items = plan["mission"]["items"]
        lat, lon = _latlon(sited, sited.sites[sortie["site"]])
        assert abs(home[0] - lat) <= 1e-7 and abs(home[1] - lon) <= 1e-7 and home[2] == 0
        assert items[0]["command"] == 22
        assert abs(items[0]["params"][4] - lat) <= 1e-7 and abs(items[0]["params"][5] - lon) <= 1e-7
        assert [it["command"] for it in items] == [22] + [16] * len(sortie["tour"]) + [20]
        # the sinks, in the sortie's order
        index = {int(n): i for i, n in enumerate(sited.node_ids)}
        for it, node in zip(items[1:-1], sortie["tour"]):
            a, b = _latlon(sited, sited.positions[index[node]])
            assert abs(it["params"][4] - a) <= 1e-7 and abs(it["params"][5] - b) <= 1e-7
        # the energy recomputed from the file's own coordinates and hold times is the sortie's
        energy = plan_energy(plan, sited.origin_latlon, UAV)
        assert energy == pytest.approx(sortie["energy_j"], rel=1e-6)
        assert energy <= UAV.usable_energy_j
    # the second plan's home is launch site 1, about 14 km east of the base
    far = json.loads(written[1].read_text())["mission"]["plannedHomePosition"]
    x, y = geo.to_local(far[0], far[1], sited.origin_latlon)
    assert [x, y] == pytest.approx(sited.launch_sites[0].tolist(), abs=1e-3)
    assert np.hypot(x - sited.base_station[0], y - sited.base_station[1]) == pytest.approx(14_000.0, abs=1.0)


def test_a_result_without_sorties_is_split_over_the_sites(sited, tmp_path):
    heads, order = _route(sited)
    doc = make_result(sited, order=order, uav=UAV)
    doc["heads"] = [int(sited.node_ids[h]) for h in heads]
    doc["tour"] = [int(sited.node_ids[heads[c]]) for c in order]
    routes = sorties_from_result(doc, sited, UAV)
    plan = split_route(sited, heads, order, UAV)
    assert [r.site for r in routes] == [x.site for x in plan.sorties] == [0, 1]
    for r, x in zip(routes, plan.sorties):
        assert r.start_xy.tolist() == sited.sites[x.site].tolist()
        assert r.energy_j == pytest.approx(x.energy_j) and r.flight_length_m == pytest.approx(x.length_m)
    written = write_export(tmp_path / "m.plan", "plan", doc, sited, UAV)
    energies = [plan_energy(json.loads(p.read_text()), sited.origin_latlon, UAV) for p in written]
    assert energies == pytest.approx([x.energy_j for x in plan.sorties], rel=1e-6)


def test_the_results_own_sites_are_flown_as_given(sited, result, tmp_path):
    # one sortie per sink: the near ones from the base, the far ones from launch site 1 and 2
    own = dict(
        result,
        sorties=[
            {**result["sorties"][0], "tour": [t], "site": s} for t, s in zip(result["tour"], [0, 0, 1, 2])
        ],
    )
    routes = sorties_from_result(own, sited, UAV)
    assert [r.site for r in routes] == [0, 0, 1, 2]
    for r in routes:
        assert r.start_xy.tolist() == sited.sites[r.site].tolist()
        d = np.linalg.norm(r.sink_xy[0] - r.start_xy)
        assert r.tour_length_m == pytest.approx(2 * d)
    assert routes[3].over_battery  # from far west the far cluster is out of reach
    with pytest.raises(ExportError, match="sortie 4 needs"):
        write_export(tmp_path / "own.plan", "plan", own, sited, UAV)


def test_mavsdk_reads_a_launch_site_plan(sited, result, tmp_path, mavsdk_mission):  # noqa: F811
    written = write_export(tmp_path / "mission.plan", "plan", result, sited, UAV)
    routes = sorties_from_result(result, sited, UAV)
    assert [r.site for r in routes] == [0, 1]
    for p, route in zip(written, routes):
        assert route.start_xy.tolist() == sited.sites[route.site].tolist()  # take-off at the sortie's site
        check_mavsdk_items(mavsdk_mission.import_qgroundcontrol_mission(str(p)).mission_items, route, sited)


# --------------------------------------------------------------------------------------------- GeoJSON, CSV


def test_geojson_names_the_sites_and_reads_back_with_them(sited, result, tmp_path):
    doc = to_geojson(result, sited, UAV)
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("base") == 1 and kinds.count("launch_site") == 2
    sites = [f for f in doc["features"] if f["properties"]["kind"] == "launch_site"]
    assert [f["properties"]["site"] for f in sites] == [1, 2]
    for f, xy in zip(sites, sited.launch_sites):
        lon, lat = f["geometry"]["coordinates"]
        assert (lat, lon) == pytest.approx(_latlon(sited, xy), abs=1e-9)
    routes = [f for f in doc["features"] if f["properties"]["kind"] == "route"]
    assert [f["properties"]["site"] for f in routes] == [0, 1]
    for f in routes:
        start = f["geometry"]["coordinates"][0]
        lat, lon = _latlon(sited, sited.sites[f["properties"]["site"]])
        assert start == pytest.approx([lon, lat], abs=1e-9) and f["geometry"]["coordinates"][-1] == start
    assert sum(f["properties"]["energy_j"] for f in routes) == pytest.approx(result["energy_j"])
    # read back: the same sensors, base and launch sites (the importer reprojects around the same centroid)
    p = tmp_path / "mission.geojson"
    p.write_text(json.dumps(doc))
    back = import_sensors(p)
    assert back.num_sites == 3
    assert np.abs(back.launch_sites - sited.launch_sites).max() <= 1e-6
    assert np.abs(back.base_station - sited.base_station).max() <= 1e-6
    assert np.abs(back.positions - sited.positions).max() <= 1e-6
    assert back.node_ids.tolist() == sited.node_ids.tolist()
    assert back.cluster_ids.tolist() == sited.cluster_ids.tolist()


def test_geojson_without_launch_sites_has_none(sited, result, tmp_path):
    plain = dataclasses.replace(sited, launch_sites=None)
    heads, order = _route(plain)
    doc = RouteResult.from_route(
        plain, UAV, "hand", 0, heads, order, plain.tour_length(heads, order)
    ).to_dict()
    features = to_geojson(doc, plain, UAV)["features"]
    assert not [f for f in features if f["properties"]["kind"] == "launch_site"]
    assert {f["properties"]["site"] for f in features if f["properties"]["kind"] == "route"} == {0}
    p = tmp_path / "plain.geojson"
    p.write_text(json.dumps(to_geojson(doc, plain, UAV)))
    assert import_sensors(p).launch_sites is None


def test_csv_has_a_site_column_and_launch_site_rows(sited, result):
    rows = list(csv.DictReader(io.StringIO(to_waypoints_csv(result, sited, UAV))))
    assert "site" in rows[0]
    by_sortie = {}
    for r in rows:
        by_sortie.setdefault(r["sortie"], []).append(r)
    assert sorted(by_sortie) == ["1", "2"]
    near, far = by_sortie["1"], by_sortie["2"]
    assert [r["kind"] for r in near] == ["base", "sink", "sink", "base"]
    assert [r["kind"] for r in far] == ["launch_site", "sink", "sink", "launch_site"]
    assert {r["site"] for r in near} == {"0"} and {r["site"] for r in far} == {"1"}
    for r in (far[0], far[-1]):
        assert float(r["x_m"]) == pytest.approx(sited.launch_sites[0][0])
        assert float(r["y_m"]) == pytest.approx(sited.launch_sites[0][1])
        lat, lon = _latlon(sited, sited.launch_sites[0])
        assert float(r["lat"]) == pytest.approx(lat, abs=1e-9) and float(r["lon"]) == pytest.approx(
            lon, abs=1e-9
        )
        assert float(r["alt_m"]) == 0.0 and float(r["hold_s"]) == 0.0
    assert [int(r["node_id"]) for r in far if r["kind"] == "sink"] == result["sorties"][1]["tour"]


# --------------------------------------------------------------------------------------------- bad sites


def _with_site(result: dict, site) -> dict:
    sorties = [dict(x) for x in result["sorties"]]
    sorties[1]["site"] = site
    return dict(result, sorties=sorties)


@pytest.mark.parametrize("site", [3, 7])
def test_a_site_the_scenario_lacks_is_refused(sited, result, tmp_path, capsys, site):
    with pytest.raises(
        ExportError, match=rf"sorties\[1\]\.site must be 0 \(the base\) or a launch site 1\.\.2 .*got {site}"
    ):
        write_export(tmp_path / "m.plan", "plan", _with_site(result, site), sited, UAV)
    path = save_result(tmp_path, _with_site(result, site))
    with pytest.raises(
        ExportError, match=rf"^{re.escape(str(path))}: sorties\[1\]\.site must be 0 .*got {site}$"
    ):
        load_result(path)
    assert main(["export", str(path), "--out", str(tmp_path / "m.geojson")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "sorties[1].site" in err
    assert not list(tmp_path.glob("m*"))


def test_a_site_without_launch_sites_is_refused(sited, result, tmp_path):
    plain = dataclasses.replace(sited, launch_sites=None)
    doc = dict(_with_site(result, 1), scenario=plain.to_dict())
    with pytest.raises(
        ExportError, match=r"sorties\[1\]\.site must be 0 \(the base; its scenario has no launch sites\)"
    ):
        sorties_from_result(doc, plain, UAV)


@pytest.mark.parametrize("site", [-1, 1.5, "1", True, None])
def test_a_site_that_is_not_an_integer_from_zero_is_refused(sited, result, tmp_path, capsys, site):
    path = save_result(tmp_path, _with_site(result, site))
    with pytest.raises(ExportError) as e:
        load_result(path)
    text = str(e.value)
    assert "\n" not in text and text.startswith(str(path))
    assert "sorties[1].site" in text or "sorties[1]: 'site'" in text
    assert "integer" in text
    assert main(["export", str(path), "--out", str(tmp_path / "m.plan")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "sorties[1]" in err and "site" in err
    assert not list(tmp_path.glob("m*.plan"))


def test_the_cli_export_says_where_the_sorties_fly_from(result, tmp_path, capsys):
    path = save_result(tmp_path, result)
    assert main(["export", str(path), "--out", str(tmp_path / "mission.plan")]) == 0
    out = capsys.readouterr().out
    assert "2 sorties from 2 sites (base, launch site 1)" in out and "mission-2.plan" in out
