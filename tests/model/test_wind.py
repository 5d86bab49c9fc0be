"""Wind: one leg's energy at its airspeed (by hand), tours that depend on direction, still air unchanged."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario, ScenarioError, cycle_lengths
from core.model.sorties import split_route
from core.model.wind import Wind, WindError, in_wind, leg_energy
from core.routing.localsearch import or_opt, two_opt
from core.routing.objective import RouteObjective
from tests.helpers import brute_force_optimum, limbic_scenario

UAV = UavParams()


def hand_hover_power() -> float:
    """P_hover of the default UAV, eq (4), written out: sqrt((m g)^3 / (2 pi r^2 n rho))."""
    return math.sqrt((2.0 * 9.81) ** 3 / (2 * math.pi * 0.2**2 * 4 * 1.225))


def test_one_legs_energy_matches_a_hand_computation():
    # 1000 m due east at 10 m/s over the ground, 100 s; the wind blows from the west (270°) at 8 m/s.
    # With the wind (east): airspeed 10 - 8 = 2 m/s; P_move = (200 - 20) / 20 * 2 + 20 = 38 W.
    # Against it (west): airspeed 18 m/s; P_move = 9 * 18 + 20 = 182 W.
    # Across it (north): airspeed sqrt(10^2 + 8^2) = 12.81 m/s.
    wind = Wind(8.0, 270.0)
    ph = hand_hover_power()
    assert leg_energy([0, 0], [1000, 0], UAV, wind) == pytest.approx(100 * (ph + 38.0), rel=1e-12)
    assert leg_energy([1000, 0], [0, 0], UAV, wind) == pytest.approx(100 * (ph + 182.0), rel=1e-12)
    assert leg_energy([0, 0], [0, 1000], UAV, wind) == pytest.approx(
        100 * (ph + 9 * math.sqrt(164.0) + 20.0), rel=1e-12
    )
    # still air: the paper's eq (2), 100 s at P_hover + P_move(10) = P_hover + 110 W
    assert leg_energy([0, 0], [1000, 0], UAV, None) == pytest.approx(100 * (ph + 110.0), rel=1e-12)
    # any direction: every heading priced as a head wind
    assert leg_energy([0, 0], [0, 1000], UAV, Wind(8.0, 0.0, any_direction=True)) == pytest.approx(
        100 * (ph + 182.0), rel=1e-12
    )


def test_the_wind_blows_from_where_weather_reports_say():
    assert np.allclose(Wind(8.0, 270.0).velocity, [8.0, 0.0])  # from the west, towards the east
    assert np.allclose(Wind(8.0, 0.0).velocity, [0.0, -8.0])  # from the north, towards the south
    assert Wind(5.0, -90.0).from_deg == 270.0


def test_a_scenarios_legs_become_planning_lengths_that_price_the_wind():
    s = dataclasses.replace(limbic_scenario(), wind=Wind(6.0, 200.0))
    air = in_wind(s, UAV)
    assert air is not s and air.air is not None and air.ground.air is None
    ground = s.distance_matrix
    j_per_m = (hand_hover_power() + 110.0) / 10.0
    n = s.num_sensors
    pts = np.vstack([s.positions, s.base_station])
    for i, j in [(0, 5), (5, 0), (3, n), (n, 3)]:
        planned_j = air.distance_matrix[i, j] * j_per_m
        assert planned_j == pytest.approx(leg_energy(pts[i], pts[j], UAV, s.wind), rel=1e-12)
    assert not np.allclose(air.distance_matrix, air.distance_matrix.T)
    assert np.array_equal(air.ground.distance_matrix, ground)
    assert in_wind(air, UAV) is air and in_wind(s, UAV) is air  # cached per UAV


def test_a_tour_and_its_reverse_differ_in_a_wind_and_not_in_still_air():
    still = limbic_scenario()
    windy = dataclasses.replace(still, wind=Wind(7.0, 90.0))
    heads = still.central_nodes
    order = np.arange(still.num_clusters)
    for scenario, differ in ((still, False), (windy, True)):
        forward = split_route(scenario, heads, order, UAV).energy_j
        backward = split_route(scenario, heads, order[::-1], UAV).energy_j
        assert (abs(forward - backward) > 1.0) is differ
    # the hover over each sink costs more in a wind: the rotor holds the UAV still at airspeed |w|
    hover_s = still.cluster_data_volume(UAV.data_volume_bits).sum() / UAV.transmission_rate_bps
    calm = split_route(dataclasses.replace(still, wind=Wind(0.0, 90.0)), heads, order, UAV).energy_j
    assert calm == split_route(still, heads, order, UAV).energy_j
    assert (
        split_route(
            dataclasses.replace(still, wind=Wind(7.0, 0.0, any_direction=True)), heads, order, UAV
        ).energy_j
        > calm + 9.0 * 7.0 * hover_s
    )


def test_still_air_and_a_calm_wind_keep_the_scenario_itself():
    s = limbic_scenario()
    assert in_wind(s, UAV) is s
    calm = dataclasses.replace(s, wind=Wind(0.0, 45.0))
    assert in_wind(calm, UAV) is calm
    assert np.array_equal(calm.distance_matrix, s.distance_matrix)


def test_a_wind_the_uav_cannot_hold_its_ground_speed_in_is_refused_in_one_line():
    s = dataclasses.replace(limbic_scenario(), wind=Wind(12.0, 90.0))
    with pytest.raises(WindError) as e:
        in_wind(s, UAV)
    message = str(e.value)
    assert "\n" not in message and "airspeed 22.0 m/s" in message and "maximum 20 m/s" in message
    with pytest.raises(ValueError, match="airspeed"):
        RouteObjective(s, UAV, GameParams())


@pytest.mark.parametrize(
    "text, problem",
    [
        ("8", "SPEED,FROM_DEG"),
        ("a,b", "two numbers"),
        ("-1,90", ">= 0"),
        ("nan,90", "finite"),
        ("8,inf", "finite"),
    ],
)
def test_bad_wind_text_is_named(text, problem):
    with pytest.raises(WindError, match=problem):
        Wind.parse(text)


def test_a_scenario_json_carries_its_wind_and_one_without_stays_as_it_was():
    s = limbic_scenario()
    before = json.dumps(s.to_dict())
    assert "wind" not in before
    windy = dataclasses.replace(s, wind=Wind(8.0, 270.0, any_direction=True))
    back = Scenario.from_dict(json.loads(json.dumps(windy.to_dict())))
    assert back.wind == windy.wind
    assert json.dumps(in_wind(windy, UAV).to_dict()) == json.dumps(windy.to_dict())  # never the legs
    with pytest.raises(ScenarioError, match="wind"):
        Scenario.from_dict({**s.to_dict(), "wind": {"speed_mps": -3}})


def _random_asymmetric(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    d = rng.uniform(1.0, 10.0, size=(n, n))
    np.fill_diagonal(d, 0.0)
    return d


def _two_opt_moves(t: np.ndarray):
    n = len(t)
    for i in range(n - 1):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            u = t.copy()
            u[i + 1 : j + 1] = u[i + 1 : j + 1][::-1]
            yield u


def test_two_opt_on_an_asymmetric_matrix_prices_the_reversed_legs_exactly():
    for seed in range(5):
        d = _random_asymmetric(9, seed)
        t = two_opt(d, np.arange(9), asymmetric=True)
        length = cycle_lengths(d, t)
        assert length <= cycle_lengths(d, np.arange(9)) + 1e-9
        # a 2-opt local optimum by brute force over every move, reversed legs priced as flown
        assert all(cycle_lengths(d, u) >= length - 1e-9 for u in _two_opt_moves(t))
        o = or_opt(d, t, asymmetric=True)
        assert cycle_lengths(d, o) <= length + 1e-9 and sorted(o) == list(range(9))


def test_the_game_finds_the_brute_force_optimum_in_a_wind():
    from core.game.game import StackelbergGame

    s = dataclasses.replace(limbic_scenario(seed=2, clusters=5), wind=Wind(7.0, 240.0))
    air = in_wind(s, UAV)
    best, _, _ = brute_force_optimum(air)  # directed: legs priced from row to column
    game = StackelbergGame(s, "gf-dueling", 0, uav=UAV, game=GameParams(nop_epochs=300, rounds=3))
    result = game.run()
    assert result.tour_length == pytest.approx(best, rel=1e-9)  # the game's lengths are planning lengths
    objective = RouteObjective(s, UAV, GameParams())
    reverse = result.order[::-1]
    assert objective.cost(result.heads, result.order, result.tour_length) < objective.cost(
        result.heads, reverse, air.tour_length(result.heads, reverse)
    )


def test_the_attention_policy_compares_its_greedy_tours_as_flown():
    from core.agents.attention import point_nodes, points_for, policy_tour
    from core.agents.attention_nop import pretrained_policy

    s = limbic_scenario(seed=1, clusters=8)
    policy = pretrained_policy()
    pts = points_for(s, s.central_nodes)
    straight = np.linalg.norm(pts[:, None] - pts[None, :], axis=-1)
    tour, length = policy_tour(policy, pts)
    same, same_length = policy_tour(policy, pts, legs=straight)  # straight legs: the same choice
    assert np.array_equal(tour, same) and same_length == pytest.approx(length, rel=1e-6)
    air = in_wind(dataclasses.replace(s, wind=Wind(9.0, 90.0)), UAV)
    nodes = point_nodes(air, s.central_nodes)
    legs = air.distance_matrix[np.ix_(nodes, nodes)]
    windy, windy_length = policy_tour(policy, pts, legs=legs)
    seq = np.concatenate([[0], windy, [0]])
    assert windy_length == pytest.approx(legs[seq[:-1], seq[1:]].sum())
    back = np.concatenate([[0], tour, [0]])
    assert (
        windy_length <= legs[back[:-1], back[1:]].sum() + 1e-6
    )  # never worse, as flown, than the straight pick
