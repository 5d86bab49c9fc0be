"""Sorties in the exports: one .plan/.waypoints per sortie, loaded by real consumers (MAVSDK, pymavlink).

MAVSDK's QGroundControl importer (``mission_raw.import_qgroundcontrol_mission``) needs a connected system; a
pymavlink heartbeat sent to MAVSDK over the loopback stands in for the vehicle.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from core.missions import geo
from core.missions.exporters import render, write_export
from core.missions.formats.geojson import to_geojson
from core.missions.formats.plan import to_qgc_plan
from core.missions.importers import import_sensors
from core.missions.routes import ExportError, sorties_from_result
from core.model.params import UavParams
from core.model.sorties import split_route
from tests.helpers import REPO, check_mavsdk_items, latlon_csv, make_result, plan_energy, save_result

BASE = UavParams(transmission_rate_bps=2.0e5, speed_mps=12.0)


@pytest.fixture
def wide(tmp_path):
    """A geo-referenced deployment near Munich (about 4 km across) and a battery that needs 3+ sorties."""
    scenario = import_sensors(latlon_csv(tmp_path, n=60, seed=3), num_clusters=8, seed=1)
    order = np.arange(scenario.num_clusters)
    one = split_route(
        scenario, scenario.central_nodes, order, UavParams(**{**BASE.__dict__, "battery_wh": 1e4})
    )
    single = max(
        split_route(scenario, scenario.central_nodes, order[i : i + 1], BASE).energy_j for i in order
    )
    usable = max(1.05 * single, one.energy_j / 3.2)
    uav = UavParams(**{**BASE.__dict__, "battery_wh": usable / 0.8 / 3600, "reserve_percent": 20.0})
    return scenario, uav


def test_sorties_partition_the_route_and_fit_the_battery(wide):
    scenario, uav = wide
    result = make_result(scenario, uav=uav)
    routes = sorties_from_result(result, scenario, uav)
    assert len(routes) >= 3
    assert np.concatenate([r.nodes for r in routes]).tolist() == scenario.central_nodes.tolist()
    for r in routes:
        assert r.energy_j <= uav.usable_energy_j and not r.over_battery
        assert r.battery_used == pytest.approx(r.energy_j / uav.battery_j)
    # The result's own sorties are used as given: here one sink per sortie.
    own = dict(result, sorties=[{"tour": [t]} for t in result["tour"]])
    assert len(sorties_from_result(own, scenario, uav)) == scenario.num_clusters
    with pytest.raises(ExportError, match="one after the other"):
        sorties_from_result(dict(result, sorties=[{"tour": result["tour"][::-1]}]), scenario, uav)


def test_one_plan_per_sortie_and_none_exceeds_the_battery(wide, tmp_path):
    scenario, uav = wide
    result = make_result(scenario, uav=uav)
    written = write_export(tmp_path / "mission.plan", "plan", result, scenario, uav)
    routes = sorties_from_result(result, scenario, uav)
    assert [p.name for p in written] == [f"mission-{n}.plan" for n in range(1, len(routes) + 1)]
    assert not (tmp_path / "mission.plan").exists()
    for p, route in zip(written, routes):
        plan = json.loads(p.read_text())
        items = plan["mission"]["items"]
        assert [it["command"] for it in items] == [22] + [16] * len(route.nodes) + [20]
        energy = plan_energy(plan, scenario.origin_latlon, uav)
        assert energy == pytest.approx(route.energy_j, rel=1e-6)
        assert energy <= uav.usable_energy_j
    # A single-sortie route keeps the plain name.
    big = UavParams(**{**uav.__dict__, "battery_wh": 1e4})
    assert [p.name for p in write_export(tmp_path / "one.plan", "plan", result, scenario, big)] == [
        "one.plan"
    ]
    with pytest.raises(ExportError, match="sorties"):
        render("plan", result, scenario, uav)


def test_geojson_holds_every_sortie(wide):
    scenario, uav = wide
    result = make_result(scenario, uav=uav)
    doc = to_geojson(result, scenario, uav)
    routes = [f for f in doc["features"] if f["properties"]["kind"] == "route"]
    n = len(sorties_from_result(result, scenario, uav))
    assert [f["properties"]["sortie"] for f in routes] == list(range(1, n + 1))
    assert all(f["geometry"]["coordinates"][0] == f["geometry"]["coordinates"][-1] for f in routes)
    sinks = [f for f in doc["features"] if f["properties"]["kind"] == "sink"]
    assert [s["properties"]["order"] for s in sinks] == list(range(scenario.num_clusters))
    assert sum(f["properties"]["energy_j"] for f in routes) == pytest.approx(
        sum(r.energy_j for r in sorties_from_result(result, scenario, uav))
    )


@pytest.mark.slow
def test_over_battery_is_refused_unless_allowed(wide, tmp_path):
    scenario, uav = wide
    tiny = UavParams(**{**uav.__dict__, "battery_wh": 1.0})
    result = make_result(scenario, uav=tiny)
    with pytest.raises(ExportError, match="more than the usable"):
        write_export(tmp_path / "m.plan", "plan", result, scenario, tiny)
    assert not list(tmp_path.glob("m*.plan"))
    path = save_result(tmp_path, result)
    cli = [sys.executable, "-m", "core", "export", str(path), "--out", str(tmp_path / "m.plan")]
    proc = subprocess.run(cli, capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "more than the usable" in proc.stderr and not list(tmp_path.glob("m*.plan"))
    proc = subprocess.run(cli + ["--allow-over-battery"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stderr and list(tmp_path.glob("m*.plan"))


def test_cli_export_says_how_much_battery_each_sortie_uses(wide, tmp_path):
    scenario, uav = wide
    path = save_result(tmp_path, make_result(scenario, uav=uav))
    out = tmp_path / "mission.plan"
    proc = subprocess.run(
        [sys.executable, "-m", "core", "export", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr
    n = len(sorties_from_result(make_result(scenario, uav=uav), scenario, uav))
    assert f"{n} sorties" in proc.stdout and "% of a" in proc.stdout and "mission-1.plan" in proc.stdout


# --------------------------------------------------------------------------------------------- consumers


def test_every_plan_loads_in_mavsdk_with_matching_items(wide, tmp_path, mavsdk_mission):
    scenario, uav = wide
    result = make_result(scenario, uav=uav)
    written = write_export(tmp_path / "mission.plan", "plan", result, scenario, uav)
    routes = sorties_from_result(result, scenario, uav)
    assert len(written) == len(routes) >= 3
    for p, route in zip(written, routes):
        check_mavsdk_items(
            mavsdk_mission.import_qgroundcontrol_mission(str(p)).mission_items, route, scenario
        )


def test_single_sortie_plan_loads_in_mavsdk(tmp_path, mavsdk_mission):
    scenario = import_sensors(latlon_csv(tmp_path), num_clusters=5, seed=1)
    result = make_result(scenario, order=[4, 2, 0, 1, 3])
    plan = to_qgc_plan(result, scenario, BASE)
    p = tmp_path / "mission.plan"
    p.write_text(json.dumps(plan))
    items = mavsdk_mission.import_qgroundcontrol_mission(str(p)).mission_items
    assert len(items) == 7 and [it.command for it in items][1:-1] == [16] * 5


def test_waypoints_round_trip_through_pymavlink(wide, tmp_path):
    from pymavlink import mavwp

    scenario, uav = wide
    result = make_result(scenario, uav=uav)
    written = write_export(tmp_path / "mission.waypoints", "waypoints", result, scenario, uav)
    routes = sorties_from_result(result, scenario, uav)
    assert [p.name for p in written] == [f"mission-{n}.waypoints" for n in range(1, len(routes) + 1)]
    for p, route in zip(written, routes):
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(p)) == len(route.nodes) + 3  # home, takeoff, sinks, return
        wps = [loader.wp(i) for i in range(loader.count())]
        assert [w.command for w in wps] == [16, 22] + [16] * len(route.nodes) + [20]
        assert [w.seq for w in wps] == list(range(len(wps)))
        lat, lon = geo.to_latlon(route.sink_xy[:, 0], route.sink_xy[:, 1], scenario.origin_latlon)
        for w, a, b, hold in zip(wps[2:-1], lat, lon, route.hold_s):
            assert w.frame == 3 and abs(w.x - a) <= 1e-7 and abs(w.y - b) <= 1e-7
            assert w.z == pytest.approx(scenario.flight_height_m)
            assert w.param1 == pytest.approx(hold, rel=1e-6)
        assert wps[0].frame == 0 and wps[0].current == 1
