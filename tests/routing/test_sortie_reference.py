"""PyVRP's multi-sortie reference against brute force over sinks, orders and splits on a tiny instance."""

import itertools

import numpy as np
import pytest

from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import split_route
from core.routing.sortie_reference import solve_sortie_reference


def _tiny(seed: int) -> Scenario:
    """4 clusters of 2 sensors within a few km of the base."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-4000, 4000, size=(4, 2))
    pts = np.repeat(centres, 2, axis=0) + rng.normal(0, 300, size=(8, 2))
    return Scenario(
        positions=pts,
        cluster=np.repeat(np.arange(4), 2),
        node_ids=np.arange(1, 9),
        cluster_ids=np.arange(4),
        base_station=np.zeros(2),
        flight_height_m=100.0,
    )


def _brute_force(scenario: Scenario, uav: UavParams, mask=None) -> float:
    """Every sink choice and visiting order, each split exactly: the least energy of feasible sorties."""
    best = np.inf
    members = [m if mask is None else m[mask[m]] for m in scenario.members]
    for heads in itertools.product(*members):
        heads = np.array(heads)
        for order in itertools.permutations(range(scenario.num_clusters)):
            plan = split_route(scenario, heads, np.array(order), uav)
            if plan.feasible:
                best = min(best, plan.energy_j)
    return best


@pytest.mark.parametrize("seed", [0, 1])
def test_reference_reaches_the_brute_force_optimum(seed):
    scenario = _tiny(seed)
    big = UavParams(battery_wh=1e4)
    one_tour = split_route(scenario, scenario.central_nodes, np.arange(4), big).energy_j
    alone = max(split_route(scenario, scenario.central_nodes, np.array([c]), big).energy_j for c in range(4))
    usable = max(1.1 * alone, one_tour / 2.5)  # every cluster in reach, but not all on one battery
    uav = UavParams(battery_wh=usable / 3600 / 0.8)
    ref = solve_sortie_reference(scenario, uav, time_limit_s=1.0)
    optimum = _brute_force(scenario, uav)
    assert ref.plan.feasible and len(ref.plan.sorties) >= 2
    assert ref.plan.energy_j == pytest.approx(optimum, rel=1e-6)
    assert ref.pyvrp_energy_j >= ref.plan.energy_j - 1e-6
    assert all(s.energy_j <= uav.usable_energy_j for s in ref.plan.sorties)


def test_reference_respects_the_candidate_mask():
    scenario = _tiny(2)
    uav = UavParams(battery_wh=200.0)
    mask = np.ones(8, dtype=bool)
    mask[[0, 3]] = False  # cluster 0 may use only node 1, cluster 1 only node 2
    ref = solve_sortie_reference(scenario, uav, candidates=mask, time_limit_s=1.0)
    assert mask[ref.heads].all()
    assert ref.plan.energy_j == pytest.approx(_brute_force(scenario, uav, mask), rel=1e-6)


def test_out_of_reach_and_no_base_are_refused():
    scenario = _tiny(0)
    with pytest.raises(ValueError, match="out of reach"):
        solve_sortie_reference(scenario, UavParams(battery_wh=1.0), time_limit_s=0.5)
    with pytest.raises(ValueError, match="no sink candidate"):
        solve_sortie_reference(scenario, UavParams(), candidates=np.zeros(8, bool), time_limit_s=0.5)


@pytest.mark.slow
def test_single_tour_reference_keeps_to_the_radio_range_candidates():
    from core.model.radio import sink_candidates
    from core.model.scenario import paper_scenario
    from core.routing.reference import solve_reference

    scenario = paper_scenario(0)
    cands = sink_candidates(scenario, 480.0)
    assert not cands.uncovered and not cands.mask.all()
    free = solve_reference(scenario, time_limit_s=1.0)
    ref = solve_reference(scenario, time_limit_s=1.0, candidates=cands.mask)
    assert cands.mask[ref.heads].all()
    # Independently: every member of every cluster lies within range of its chosen sink.
    for c, members in enumerate(scenario.members):
        d = np.linalg.norm(scenario.positions[members] - scenario.positions[ref.heads[c]], axis=1)
        assert d.max() <= 480.0
    assert ref.tour_length >= free.tour_length - 1e-6
