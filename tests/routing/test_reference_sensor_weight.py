"""The reference honours --sensor-weight: node costs folded into PyVRP's edges, against brute force."""

import itertools

import numpy as np
import pytest

from core.model.params import GameParams, UavParams
from core.model.radio import sink_costs
from core.model.scenario import Scenario
from core.model.sorties import split_route
from core.routing.objective import RouteObjective
from core.routing.reference import folded_weights, solve_reference
from core.solve import reference_route


def _tiny(seed: int) -> Scenario:
    """4 clusters of 3 sensors, 400 m apart within a cluster (the sink's place matters to the sensors)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-3000, 3000, size=(4, 2))
    pts = np.repeat(centres, 3, axis=0) + rng.normal(0, 400, size=(12, 2))
    return Scenario(
        positions=pts,
        cluster=np.repeat(np.arange(4), 3),
        node_ids=np.arange(1, 13),
        cluster_ids=np.arange(4),
        base_station=np.zeros(2),
        flight_height_m=100.0,
    )


def _brute_force(scenario: Scenario, objective: RouteObjective) -> tuple[float, tuple[int, ...]]:
    """The least game cost over every sink choice and visiting order, and its sinks."""
    best = (np.inf, ())
    for heads in itertools.product(*scenario.members):
        h = np.array(heads)
        for order in itertools.permutations(range(scenario.num_clusters)):
            o = np.array(order)
            cost = objective.cost(h, o, scenario.tour_length(h, o))
            if cost < best[0]:
                best = (cost, heads)
    return best


def test_folded_edges_add_each_visited_node_cost_once():
    s = _tiny(0)
    cost = np.arange(1.0, 13.0) * 10
    w, scale = folded_weights(s, cost)
    plain = np.rint(s.distance_matrix * scale)
    heads, order = s.central_nodes, np.array([2, 0, 3, 1])
    route = np.concatenate([[s.base_index], heads[order], [s.base_index]])
    extra = w[route[:-1], route[1:]].sum() - plain[route[:-1], route[1:]].sum()
    assert extra == pytest.approx(cost[heads].sum() * scale, abs=len(route))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_reference_reaches_the_brute_force_cost_with_a_sensor_weight(seed):
    s = _tiny(seed)
    uav = UavParams(battery_wh=1e4)  # one flight
    game = GameParams(sensor_weight=20.0)
    objective = RouteObjective(s, uav, game)
    optimum, optimum_heads = _brute_force(s, objective)
    heads, order, length = reference_route(s, uav, game, time_limit_s=0.5, seed=0)
    assert objective.cost(heads, order, length) == pytest.approx(optimum, rel=1e-6)
    # The weight matters here: the UAV-only optimum chooses other sinks, which cost more with it.
    plain = RouteObjective(s, uav, GameParams())
    _, plain_heads = _brute_force(s, plain)
    assert plain_heads != optimum_heads
    uav_only = solve_reference(s, time_limit_s=0.5)
    assert objective.cost(uav_only.heads, uav_only.order, uav_only.tour_length) > optimum * (1 + 1e-6)


@pytest.mark.slow
def test_the_multi_sortie_reference_reaches_the_brute_force_cost_with_a_sensor_weight():
    from core.routing.sortie_reference import solve_sortie_reference

    s = _tiny(1)
    big = UavParams(battery_wh=1e4)
    plain = RouteObjective(s, big, GameParams())
    one = plain.single_flight_j(s.tour_length(s.central_nodes, np.arange(4)))
    # The farthest node, alone, out and back (hover included): every sortie of one stop fits.
    alone = 0.0
    for j in range(12):
        heads = s.central_nodes.copy()
        heads[s.cluster[j]] = j
        alone = max(alone, split_route(s, heads, np.array([s.cluster[j]]), big).energy_j)
    uav = UavParams(battery_wh=max(1.1 * alone, one / 2.2) / 3600 / 0.8)  # two or three sorties
    game = GameParams(sensor_weight=20.0)
    objective = RouteObjective(s, uav, game)
    optimum, _ = _brute_force(s, objective)
    node_j = 20.0 * sink_costs(s, uav, objective.radio)
    ref = solve_sortie_reference(s, uav, time_limit_s=1.0, node_cost_j=node_j)
    assert len(ref.plan.sorties) >= 2 and ref.plan.feasible
    length = s.tour_length(ref.heads, ref.order)
    assert objective.cost(ref.heads, ref.order, length) == pytest.approx(optimum, rel=1e-6)
    heads, order, length = reference_route(s, uav, game, time_limit_s=0.5, seed=0)
    assert objective.cost(heads, order, length) == pytest.approx(optimum, rel=1e-6)
