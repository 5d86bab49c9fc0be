"""Hand-picked sinks: the route keeps them and matches brute force; the per-cluster breakdown adds up."""

import itertools

import numpy as np
import pytest

from core.game.compare import cluster_breakdown, route_for_sinks
from core.game.events import route_energy
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.routing.localsearch import best_heads
from tests.helpers import limbic_scenario

UAV = UavParams()


def _orders(s: Scenario):
    k = s.num_clusters
    if s.has_base:
        yield from (np.array(p) for p in itertools.permutations(range(k)))
    else:
        yield from (np.array((0, *p)) for p in itertools.permutations(range(1, k)))


def _brute_force_with_fixed(s: Scenario, fixed: dict[int, int]) -> float:
    """Every order, every sink of the free clusters (the fixed ones pinned): the exact optimum."""
    choices = [[fixed[c]] if c in fixed else list(m) for c, m in enumerate(s.members)]
    best = np.inf
    for heads in itertools.product(*choices):
        heads = np.array(heads)
        d = s.head_distances(heads)
        for order in _orders(s):
            best = min(best, s.tour_length(heads, order))
        del d
    return best


def _brute_force_order(s: Scenario, heads: np.ndarray) -> float:
    return min(s.tour_length(heads, o) for o in _orders(s))


def _cycle(s: Scenario) -> Scenario:
    return Scenario(
        positions=s.positions, cluster=s.cluster, node_ids=s.node_ids, cluster_ids=s.cluster_ids, name="cycle"
    )


def _far_member(s: Scenario, c: int) -> int:
    """The member of cluster c farthest from its central node (a sink nobody would pick)."""
    m = s.members[c]
    return int(m[np.argmax(s.distance_matrix[s.central_nodes[c], m])])


@pytest.mark.parametrize("cycle", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_picked_sinks_stay_and_the_route_is_the_brute_force_optimum_for_them(seed, cycle):
    s = limbic_scenario(seed=seed, clusters=5, per_cluster=3)
    s = _cycle(s) if cycle else s
    rng = np.random.default_rng(seed)
    fixed = {1: _far_member(s, 1), 3: int(rng.choice(s.members[3]))}
    start = np.arange(s.num_clusters)
    picked = route_for_sinks(s, UAV, fixed, s.central_nodes, start)
    assert all(picked.heads[c] == n for c, n in fixed.items())
    assert picked.fixed == (1, 3)
    assert sorted(picked.order.tolist()) == list(range(s.num_clusters))
    assert picked.tour_length == pytest.approx(s.tour_length(picked.heads, picked.order))
    assert picked.energy_j == pytest.approx(route_energy(s, UAV, picked.tour_length))
    assert picked.tour_length == pytest.approx(_brute_force_with_fixed(s, fixed), rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_keep_leaves_the_other_sinks_and_finds_the_best_order_through_them(seed):
    s = limbic_scenario(seed=seed, clusters=6, per_cluster=3)
    rng = np.random.default_rng(seed)
    heads = np.array([int(rng.choice(m)) for m in s.members])
    order = rng.permutation(s.num_clusters)
    fixed = {0: _far_member(s, 0)}
    picked = route_for_sinks(s, UAV, fixed, heads, order, others="keep")
    expect = heads.copy()
    expect[0] = fixed[0]
    assert np.array_equal(picked.heads, expect)
    assert picked.tour_length == pytest.approx(_brute_force_order(s, expect), rel=1e-9)


def test_nothing_fixed_never_loses_to_the_route_it_starts_from():
    s = limbic_scenario(seed=3, clusters=6, per_cluster=3)
    order = np.random.default_rng(0).permutation(6)
    heads = best_heads(s, order)
    given = s.tour_length(heads, order)
    for others in ("keep", "best"):
        picked = route_for_sinks(s, UAV, {}, heads, order, others=others)
        assert picked.tour_length <= given + 1e-9
        assert picked.fixed == ()


def test_more_starting_orders_can_only_help():
    s = limbic_scenario(seed=2, clusters=6, per_cluster=3)
    rng = np.random.default_rng(5)
    orders = [rng.permutation(6) for _ in range(4)]
    fixed = {2: _far_member(s, 2)}
    one = route_for_sinks(s, UAV, fixed, s.central_nodes, orders[0])
    many = route_for_sinks(s, UAV, fixed, s.central_nodes, orders[0], more_orders=orders[1:])
    assert many.tour_length <= one.tour_length + 1e-9


def test_bad_picks_are_refused_naming_the_problem():
    s = limbic_scenario(seed=0, clusters=5, per_cluster=3)
    other = int(s.members[2][0])
    with pytest.raises(ValueError, match=f"not a sensor of cluster {int(s.cluster_ids[1])}"):
        route_for_sinks(s, UAV, {1: other}, s.central_nodes, np.arange(5))
    with pytest.raises(ValueError, match="cluster index 9"):
        route_for_sinks(s, UAV, {9: other}, s.central_nodes, np.arange(5))
    with pytest.raises(ValueError, match="permutation"):
        route_for_sinks(s, UAV, {}, s.central_nodes, np.array([0, 0, 1, 2, 3]))
    with pytest.raises(ValueError, match="others"):
        route_for_sinks(s, UAV, {}, s.central_nodes, np.arange(5), others="free")


# ---------------------------------------------------------------------------------------------- breakdown


def test_breakdown_of_the_central_route_itself_is_all_zero():
    s = limbic_scenario(seed=1)
    order = np.arange(s.num_clusters)
    b = cluster_breakdown(s, UAV, order, s.central_nodes, order)
    assert b.moved_count == 0
    assert all(r.moved == 0 and r.length_saved == 0 and r.energy_saved_j == 0 for r in b.rows)
    assert b.length_saved == 0 and b.rest_length == 0 and b.energy_saved_j == 0


def test_under_a_radio_range_the_central_side_is_the_candidate_nearest_each_centroid():
    from core.model.radio import sink_candidates
    from core.routing.objective import central_candidates

    s = limbic_scenario(seed=2, per_cluster=12)
    need = sink_candidates(s, None).reach_m
    r = float(max(need[m].min() for m in s.members)) + 1.0  # the smallest range: every cluster has one
    mask = sink_candidates(s, r).mask
    central = central_candidates(s, mask)
    assert not np.array_equal(central, s.central_nodes)  # some central node is out of range
    order = np.arange(s.num_clusters)
    b = cluster_breakdown(s, UAV, order, central, order, central_heads=central)
    assert b.moved_count == 0 and b.rest_length == 0 and b.energy_saved_j == 0  # the same route: nothing
    assert [r.central_node for r in b.rows] == [int(s.node_ids[h]) for h in central]
    assert b.central_length == pytest.approx(s.tour_length(central, order))


def test_one_moved_sink_in_the_same_order_explains_the_whole_saving():
    s = limbic_scenario(seed=4)
    order = np.random.default_rng(1).permutation(s.num_clusters)
    heads = s.central_nodes.copy()
    c = 2
    # the member of cluster c that shortens this route most
    heads[c] = min(
        s.members[c], key=lambda n: s.tour_length(np.where(np.arange(len(heads)) == c, n, heads), order)
    )
    b = cluster_breakdown(s, UAV, order, heads, order)
    row = b.rows[c]
    pos = s.positions
    assert row.moved == pytest.approx(np.linalg.norm(pos[heads[c]] - pos[s.central_nodes[c]]))
    assert row.length_saved == pytest.approx(
        s.tour_length(s.central_nodes, order) - s.tour_length(heads, order)
    )
    assert row.length_saved >= 0
    assert row.sink_node == int(s.node_ids[heads[c]]) and row.central_node == int(
        s.node_ids[s.central_nodes[c]]
    )
    assert b.rest_length == pytest.approx(0, abs=1e-6)
    assert b.energy_saved_j == pytest.approx(
        route_energy(s, UAV, b.central_length) - route_energy(s, UAV, b.game_length)
    )
    assert row.energy_saved_j == pytest.approx(b.energy_saved_j)
    assert all(r.length_saved == 0 for r in b.rows if r.cluster != c)


def test_breakdown_of_a_real_limbic_route_adds_up_and_sorts():
    s = limbic_scenario(seed=0, clusters=6, per_cluster=4)
    central_order = min(_orders(s), key=lambda o: s.tour_length(s.central_nodes, o))
    picked = route_for_sinks(s, UAV, {}, s.central_nodes, central_order)  # the best limbic route it finds
    b = cluster_breakdown(s, UAV, central_order, picked.heads, picked.order)
    assert b.game_length == pytest.approx(picked.tour_length)
    assert b.length_saved > 0 and b.moved_count > 0
    total = sum(r.length_saved for r in b.rows) + b.rest_length
    assert total == pytest.approx(b.central_length - b.game_length)
    assert sum(r.energy_saved_j for r in b.rows) + b.rest_energy_j == pytest.approx(b.energy_saved_j)
    # the game's route visits every cluster once: positions 1..K
    assert sorted(r.position for r in b.rows) == list(range(1, s.num_clusters + 1))
    by_energy = b.sorted("energy_saved_j")
    assert [r.energy_saved_j for r in by_energy] == sorted((r.energy_saved_j for r in b.rows), reverse=True)
    by_moved = b.sorted("moved", descending=False)
    assert [r.moved for r in by_moved] == sorted(r.moved for r in b.rows)
    with pytest.raises(ValueError, match="sort key"):
        b.sorted("colour")


def test_picks_keep_to_the_radio_range_and_are_priced_by_sorties():
    from core.model.params import GameParams
    from core.model.radio import sink_candidates
    from core.routing.objective import RouteObjective

    s = limbic_scenario(seed=2, clusters=5, per_cluster=3)
    need = sink_candidates(s, None).reach_m
    r = float(max(need[m].min() for m in s.members)) + 1.0  # every cluster keeps at least one candidate
    objective = RouteObjective(s, UAV, GameParams(radio_range_m=r))
    mask = objective.mask
    assert not mask.all()
    out = int(np.flatnonzero(~mask)[0])
    with pytest.raises(ValueError, match="beyond the radio range"):
        route_for_sinks(
            s, UAV, {int(s.cluster[out]): out}, s.central_nodes, np.arange(5), objective=objective
        )
    inside = int(np.flatnonzero(mask)[0])
    picked = route_for_sinks(
        s, UAV, {int(s.cluster[inside]): inside}, objective.central, np.arange(5), objective=objective
    )
    assert mask[picked.heads].all()  # the free clusters' sinks keep to the range too
    # Brute force over the candidates with that pick pinned.
    choices = [
        [inside] if c == s.cluster[inside] else [n for n in m if mask[n]] for c, m in enumerate(s.members)
    ]
    best = min(s.tour_length(np.array(h), o) for h in itertools.product(*choices) for o in _orders(s))
    assert picked.tour_length == pytest.approx(best, rel=1e-9)
    assert picked.energy_j == pytest.approx(
        objective.uav_energy(picked.heads, picked.order, picked.tour_length)
    )


def test_with_a_sensor_weight_the_picks_route_minimises_the_games_cost():
    """W > 0: the other sinks and the order minimise tour length + the sensors' term, as the game does
    (brute force over every sink and order); with W = 0 the same picks give another route."""
    from core.model.params import GameParams
    from core.routing.objective import RouteObjective

    s = limbic_scenario(seed=2, clusters=5, per_cluster=3)
    objective = RouteObjective(s, UAV, GameParams(sensor_weight=100.0))
    cost = objective.node_cost_m
    fixed = {1: int(s.members[1][0])}
    choices = [[fixed[c]] if c in fixed else list(m) for c, m in enumerate(s.members)]
    best = min(
        s.tour_length(np.array(h), o) + cost[list(h)].sum()
        for h in itertools.product(*choices)
        for o in _orders(s)
    )
    picked = route_for_sinks(s, UAV, fixed, s.central_nodes, np.arange(5), objective=objective)
    assert picked.tour_length + cost[picked.heads].sum() == pytest.approx(best, rel=1e-9)
    assert picked.cost_j == pytest.approx(objective.cost(picked.heads, picked.order, picked.tour_length))
    assert picked.cost_j > picked.energy_j  # the sensors' term is in the cost, not in the UAV's energy
    unweighted = route_for_sinks(
        s, UAV, fixed, s.central_nodes, np.arange(5), objective=RouteObjective(s, UAV, GameParams())
    )
    assert not np.array_equal(unweighted.heads, picked.heads)  # the weight changes the answer here
    assert unweighted.cost_j == pytest.approx(unweighted.energy_j)
