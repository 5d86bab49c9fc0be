"""The energy to come home at every waypoint: checked from the exported file's own coordinates, in a wind."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math

import numpy as np
import pytest

from core.missions.exporters import ExportError, render_files
from core.missions.formats.csv import to_waypoints_csv
from core.missions.homing import homing
from core.missions.routes import homing_line, sorties_from_result
from core.model.params import ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from core.model.wind import Wind
from tests.helpers import make_result

UAV = UavParams(battery_wh=100.0)
WIND = Wind(7.0, 300.0)


def windy_scenario():
    s = generate_scenario(ScenarioParams(num_sensors=60, num_clusters=12), np.random.default_rng(4))
    return dataclasses.replace(s, wind=WIND)


def power(airspeed: float, uav: UavParams) -> float:
    """P_hover + P_move(airspeed), eqs (4)-(5), written out."""
    hover = math.sqrt(
        (uav.mass_kg * uav.gravity) ** 3 / (2 * math.pi * uav.propeller_radius_m**2 * 4 * 1.225)
    )
    return hover + (uav.max_power_w - uav.idle_power_w) / uav.max_speed_mps * airspeed + uav.idle_power_w


def leg_j(a, b, uav: UavParams, wind: Wind) -> float:
    """A straight leg's energy from the file's coordinates: ground time at the airspeed's power."""
    d = np.subtract(b, a)
    length = float(np.hypot(*d))
    if length == 0:
        return 0.0
    air = uav.speed_mps * d / length - wind.velocity
    return length / uav.speed_mps * power(float(np.hypot(*air)), uav)


def test_every_waypoints_battery_and_way_home_match_the_files_own_coordinates():
    s = windy_scenario()
    result = make_result(s, uav=UAV)
    text = to_waypoints_csv(result, s, UAV)
    rows = list(csv.DictReader(io.StringIO(text)))
    sorties = sorted({int(r["sortie"]) for r in rows})
    assert len(sorties) > 1  # a 100 Wh battery: several sorties, each within it
    h = s.flight_height_m
    climb_j = h / UAV.speed_mps * power(UAV.speed_mps, UAV)  # climbs and descents as in still air
    hover_w = (
        power(0.0, UAV) - UAV.idle_power_w + (UAV.max_power_w - UAV.idle_power_w) / UAV.max_speed_mps * 7.0
    )
    for n in sorties:
        part = [r for r in rows if int(r["sortie"]) == n]
        xy = [(float(r["x_m"]), float(r["y_m"])) for r in part]
        site = xy[0]
        left = UAV.usable_energy_j - climb_j
        assert float(part[0]["battery_left_j"]) == pytest.approx(UAV.usable_energy_j)
        for i in range(1, len(part) - 1):
            left -= leg_j(xy[i - 1], xy[i], UAV, WIND)
            assert float(part[i]["battery_left_j"]) == pytest.approx(left, rel=1e-9)
            home = leg_j(xy[i], site, UAV, WIND) + climb_j
            assert float(part[i]["return_j"]) == pytest.approx(home, rel=1e-9)
            assert home <= left  # the way home never needs more than is left
            left -= hover_w * float(part[i]["hold_s"])
        left -= leg_j(xy[-2], site, UAV, WIND) + climb_j
        assert float(part[-1]["battery_left_j"]) == pytest.approx(left, rel=1e-9)
    assert homing_line(sorties_from_result(result, s, UAV)).startswith("home in reach from every sink")


def test_the_point_of_no_return_is_named_and_such_a_plan_is_refused_on_export():
    s = windy_scenario()
    small = UavParams(battery_wh=100.0)
    one = make_result(s, uav=small)
    one["sorties"] = [{"tour": one["tour"], "uav": 0, "site": 0}]  # all in one flight: over the battery
    routes = sorties_from_result(one, s, small)
    home = routes[0].homing
    bad = home.first_out_of_reach()
    assert bad is not None and home.point_of_no_return == bad - 1
    assert np.all(home.margin_j[:bad] >= 0) and home.margin_j[bad] < 0
    assert "point of no return: sortie 1 at its sink" in homing_line(routes)
    with pytest.raises(ExportError, match="over-battery|more than the usable"):
        render_files("csv", one, s, small, "x.csv")
    texts = render_files("geojson", one, s, small, "x.geojson", allow_over_battery=True)
    doc = json.loads(texts[0][1])
    route = next(f for f in doc["features"] if f["properties"]["kind"] == "route")
    assert route["properties"]["point_of_no_return"] == bad - 1


def test_home_in_reach_needs_no_base_for_a_cycle():
    s = windy_scenario()
    assert (
        homing(dataclasses.replace(s, base_station=None, wind=None), UAV, s.central_nodes, np.arange(12))
        is None
    )


def test_the_landing_leaves_the_usable_battery_less_the_sorties_energy():
    s = windy_scenario()
    result = make_result(s, uav=UAV)
    routes = sorties_from_result(result, s, UAV)
    for r in routes:
        m = r.homing
        assert m.landing_left_j == pytest.approx(UAV.usable_energy_j - r.energy_j, rel=1e-9)
