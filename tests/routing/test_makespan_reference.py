"""The makespan reference (bisection on PyVRP's duration limit) against brute force on tiny instances."""

import itertools

import numpy as np
import pytest

from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.model.sorties import split_route
from core.routing.makespan_reference import solve_makespan_reference
from core.routing.objective import RouteObjective
from core.solve import reference_route


def _tiny(seed: int, k: int = 5) -> Scenario:
    """``k`` clusters of 2 sensors within a few km of the base."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-4000, 4000, size=(k, 2))
    pts = np.repeat(centres, 2, axis=0) + rng.normal(0, 300, size=(2 * k, 2))
    return Scenario(
        positions=pts,
        cluster=np.repeat(np.arange(k), 2),
        node_ids=np.arange(1, 2 * k + 1),
        cluster_ids=np.arange(k),
        base_station=np.zeros(2),
        flight_height_m=100.0,
    )


def _brute_force(scenario: Scenario, uav: UavParams, uavs: int) -> float:
    """Every sink choice and visiting order, each split exactly for the makespan: the shortest longest UAV."""
    best = np.inf
    for heads in itertools.product(*scenario.members):
        heads = np.array(heads)
        for order in itertools.permutations(range(scenario.num_clusters)):
            plan = split_route(scenario, heads, np.array(order), uav, uavs=uavs, objective="makespan")
            if plan.feasible:
                best = min(best, plan.makespan_s)
    return best


@pytest.mark.parametrize(("seed", "uavs"), [(0, 2), (1, 3), (2, 2)])
@pytest.mark.slow
def test_reaches_the_brute_force_makespan(seed, uavs):
    scenario = _tiny(seed)
    uav = UavParams(battery_wh=1e4)  # the battery never binds: the bisection alone decides
    ref = solve_makespan_reference(scenario, uav, uavs, time_limit_s=1.0)
    assert ref.plan.makespan_s == pytest.approx(_brute_force(scenario, uav, uavs), rel=1e-6)
    assert ref.plan.uavs == uavs and ref.plan.objective == "makespan"
    assert ref.lower_bound_s <= ref.plan.makespan_s + 1e-3


def test_beats_the_energy_tour_re_split_where_that_is_unbalanced():
    """Seed 2: the least-total-time routes, cut for 2 UAVs, are 15 % longer than the bisection's."""
    scenario = _tiny(2)
    uav = UavParams(battery_wh=1e4)
    ref = solve_makespan_reference(scenario, uav, 2, time_limit_s=1.0)
    unlimited = ref.probes[0]
    assert unlimited.limit_s is None
    assert ref.plan.makespan_s < 0.9 * unlimited.makespan_s
    assert any(p.limit_s is not None and not p.feasible for p in ref.probes)  # the bisection probed below


@pytest.mark.parametrize("seed", [2, 3])
@pytest.mark.slow
def test_with_battery_sorties_stays_feasible_and_near_brute_force(seed):
    scenario = _tiny(seed)
    big = UavParams(battery_wh=1e4)
    alone = max(split_route(scenario, scenario.central_nodes, np.array([c]), big).energy_j for c in range(5))
    one = split_route(scenario, scenario.central_nodes, np.arange(5), big).energy_j
    usable = max(1.1 * alone, one / 5)  # every UAV's share needs more than one battery
    uav = UavParams(battery_wh=usable / 3600 / 0.8)
    ref = solve_makespan_reference(scenario, uav, 2, time_limit_s=1.0)
    optimum = _brute_force(scenario, uav, 2)
    assert ref.plan.feasible and len(ref.plan.sorties) > 2
    assert optimum - 1e-6 <= ref.plan.makespan_s <= optimum * 1.01


@pytest.mark.slow
def test_the_cli_reference_uses_it_for_the_makespan_objective():
    scenario = _tiny(2)
    uav = UavParams(battery_wh=1e4)
    game = GameParams(uavs=2, objective="makespan")
    heads, order, _ = reference_route(scenario, uav, game, time_limit_s=1.0, seed=0)
    plan = RouteObjective(scenario, uav, game).plan(heads, order)
    assert plan.makespan_s == pytest.approx(_brute_force(scenario, uav, 2), rel=1e-6)


def test_bad_input_is_refused():
    scenario = _tiny(0)
    with pytest.raises(ValueError, match="uavs"):
        solve_makespan_reference(scenario, UavParams(), 0)
    with pytest.raises(ValueError, match="no sink candidate"):
        solve_makespan_reference(scenario, UavParams(), 2, candidates=np.zeros(10, bool))
    with pytest.raises(ValueError, match="node_cost_j"):
        solve_makespan_reference(scenario, UavParams(), 2, node_cost_j=np.ones(3))
