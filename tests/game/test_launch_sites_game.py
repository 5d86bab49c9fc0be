"""Launch sites in the game: the exact sinks of a sortie, the per-sortie polish, the game's cost, PyVRP's
multi-depot reference and the game itself, all against brute force on a tiny instance."""

import itertools
import json

import numpy as np
import pytest

from core.model.energy import flight_power, hover_power
from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.model.sorties import split_route
from core.results import RouteResult
from core.routing.localsearch import best_heads
from core.routing.makespan_reference import solve_makespan_reference
from core.routing.objective import RouteObjective
from core.routing.sortie_reference import solve_sortie_reference
from core.routing.sortie_search import polish_sorties, sortie_sinks
from core.solve import solve

TINY = GameParams(nop_epochs=48, rounds=2, chp_max_epochs=20, chp_patience=5)
UAV = UavParams(battery_wh=60.0)  # 172.8 kJ usable: about 9 km of flight


def _far_pair(launch_sites=((14_000.0, 0.0),)) -> Scenario:
    """Clusters 0, 1 within 1.5 km of the base; clusters 2, 3 about 12 km east, each with one member facing
    the base and one facing the launch site at (14 km, 0). From the base alone they are out of reach."""
    positions = np.array(
        [
            [800.0, 600.0],
            [1300.0, 900.0],  # cluster 0 (id 5)
            [900.0, -700.0],
            [1400.0, -500.0],  # cluster 1 (id 6)
            [11_500.0, 1000.0],
            [12_500.0, 1200.0],  # cluster 2 (id 7): the base's side, the site's side
            [11_600.0, -900.0],
            [12_600.0, -1100.0],  # cluster 3 (id 8)
        ]
    )
    return Scenario(
        positions=positions,
        cluster=np.repeat(np.arange(4), 2),
        node_ids=np.arange(11, 19),
        cluster_ids=np.array([5, 6, 7, 8]),
        base_station=np.zeros(2),
        flight_height_m=100.0,
        launch_sites=None if launch_sites is None else np.array(launch_sites),
    )


def _sortie_energy(scenario: Scenario, uav: UavParams, stops: list[int], clusters: list[int], site: int):
    """One sortie site -> stops -> site, climb and hover included, from the positions alone."""
    pts = np.vstack([scenario.sites[site], scenario.positions[stops], scenario.sites[site]])
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) + 2 * scenario.flight_height_m
    hold = scenario.cluster_data_volume(uav.data_volume_bits)[clusters].sum() / uav.transmission_rate_bps
    return flight_power(uav) / uav.speed_mps * length + hover_power(uav) * hold


def _brute_force(scenario: Scenario, uav: UavParams) -> float:
    """Every sink choice, every order, every cut into sorties and every site for every sortie: the least
    energy with each sortie within the usable battery."""
    k, sites = scenario.num_clusters, scenario.num_sites
    memo: dict[tuple, float] = {}

    def energy(stops: tuple, site: int) -> float:
        if (stops, site) not in memo:
            clusters = [int(scenario.cluster[n]) for n in stops]
            memo[stops, site] = _sortie_energy(scenario, uav, list(stops), clusters, site)
        return memo[stops, site]

    best = np.inf
    for heads in itertools.product(*scenario.members):
        for order in itertools.permutations(range(k)):
            for cuts in itertools.product((False, True), repeat=k - 1):
                starts = [0] + [g + 1 for g, cut in enumerate(cuts) if cut]
                bounds = list(zip(starts, starts[1:] + [k]))
                for where in itertools.product(range(sites), repeat=len(bounds)):
                    energies = [
                        energy(tuple(int(heads[c]) for c in order[i:j]), site)
                        for (i, j), site in zip(bounds, where)
                    ]
                    if max(energies) <= uav.usable_energy_j:
                        best = min(best, sum(energies))
    return best


@pytest.fixture(scope="module")
def optimum() -> float:
    return _brute_force(_far_pair(), UAV)


# --------------------------------------------------------------------------------------------- sinks


def _three_clusters() -> Scenario:
    rng = np.random.default_rng(7)
    centres = rng.uniform(-3000, 3000, size=(4, 2))
    return Scenario(
        positions=np.repeat(centres, 3, axis=0) + rng.normal(0, 400, size=(12, 2)),
        cluster=np.repeat(np.arange(4), 3),
        node_ids=np.arange(12),
        cluster_ids=np.arange(4),
        base_station=np.zeros(2),
        flight_height_m=100.0,
        launch_sites=rng.uniform(-3000, 3000, size=(2, 2)),
    )


@pytest.mark.parametrize("site", [0, 1, 2])
@pytest.mark.parametrize("weighted", [False, True])
def test_sortie_sinks_equal_brute_force(site, weighted):
    s = _three_clusters()
    clusters = np.array([2, 0, 3])
    node_cost = np.random.default_rng(site).uniform(0, 800, s.num_sensors) if weighted else None
    mask = np.ones(s.num_sensors, dtype=bool)
    mask[s.members[0][0]] = False  # cluster 0 may not use its first member
    for candidates in (None, mask):
        best = (np.inf, None)
        layers = [
            s.members[c] if candidates is None else s.members[c][candidates[s.members[c]]] for c in clusters
        ]
        for sinks in itertools.product(*layers):
            pts = np.vstack([s.sites[site], s.positions[list(sinks)], s.sites[site]])
            value = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            if node_cost is not None:
                value += float(node_cost[list(sinks)].sum())
            best = min(best, (value, sinks), key=lambda b: b[0])
        sinks, value = sortie_sinks(s, site, clusters, candidates, node_cost)
        assert value == pytest.approx(best[0], rel=1e-12)
        assert sinks.tolist() == list(best[1])
        assert [int(s.cluster[n]) for n in sinks] == clusters.tolist()


# --------------------------------------------------------------------------------------------- polish


def test_polish_improves_sinks_chosen_for_the_base_tour(optimum):
    s = _far_pair()
    objective = RouteObjective(s, UAV, GameParams())
    order = np.array([0, 1, 2, 3])
    heads = best_heads(s, order)  # the best sinks for ONE tour from the base: the far clusters' base side
    assert heads[2] == 4 and heads[3] == 6
    before = objective.cost(heads, order, s.tour_length(heads, order))
    new_heads, new_order, cost = polish_sorties(objective, heads, order)
    assert cost < before - 1.0
    assert cost == pytest.approx(objective.cost(new_heads, new_order, s.tour_length(new_heads, new_order)))
    assert sorted(new_order.tolist()) == [0, 1, 2, 3]
    assert all(s.cluster[new_heads[c]] == c for c in range(4))
    # the far clusters now use their members facing the launch site, and the route is the optimum
    assert new_heads[2] == 5 and new_heads[3] == 7
    assert cost == pytest.approx(optimum, rel=1e-9)
    plan = split_route(s, new_heads, new_order, UAV)
    assert plan.feasible and {x.site for x in plan.sorties} == {0, 1}
    # the input is not modified
    assert heads[2] == 4 and order.tolist() == [0, 1, 2, 3]


@pytest.mark.parametrize("weight", [0.0, 30.0])
def test_polish_never_returns_a_costlier_route(weight):
    s = _three_clusters()
    rng = np.random.default_rng(int(weight))
    for battery in (15.0, 40.0, 1e4):
        uav = UavParams(battery_wh=battery)
        objective = RouteObjective(s, uav, GameParams(sensor_weight=weight))
        for _ in range(8):
            heads = np.array([rng.choice(m) for m in s.members])
            order = rng.permutation(4)
            before = objective.cost(heads, order, s.tour_length(heads, order))
            new_heads, new_order, cost = polish_sorties(objective, heads, order)
            assert cost <= before + 1e-9 * before
            assert cost == pytest.approx(
                objective.cost(new_heads, new_order, s.tour_length(new_heads, new_order)), rel=1e-12
            )
            assert sorted(new_order.tolist()) == [0, 1, 2, 3]
            assert all(s.cluster[new_heads[c]] == c for c in range(4))


def test_polish_without_a_base_returns_the_route():
    s = _three_clusters()
    from dataclasses import replace

    cycle = replace(s, base_station=None, launch_sites=None)
    objective = RouteObjective(cycle, UAV, GameParams())
    heads, order = cycle.central_nodes, np.array([3, 1, 0, 2])
    new_heads, new_order, cost = polish_sorties(objective, heads, order)
    assert new_heads.tolist() == heads.tolist() and new_order.tolist() == order.tolist()
    assert cost == pytest.approx(objective.cost(heads, order, cycle.tour_length(heads, order)))


# --------------------------------------------------------------------------------------------- the cost


def test_the_games_cost_flies_every_sortie_from_its_best_site():
    s = _three_clusters()
    rng = np.random.default_rng(3)
    for battery in (15.0, 40.0, 1e4):
        uav = UavParams(battery_wh=battery)
        objective = RouteObjective(s, uav, GameParams())
        for _ in range(10):
            heads = np.array([rng.choice(m) for m in s.members])
            order = rng.permutation(4)
            length = s.tour_length(heads, order)
            plan = split_route(s, heads, order, uav)
            assert objective.split_energy(heads, order) == pytest.approx(plan.energy_j, rel=1e-12)
            assert objective.cost(heads, order, length) == pytest.approx(plan.energy_j, rel=1e-12)
            assert objective.lower_bound(heads, length) <= objective.cost(heads, order, length) + 1e-6
            assert not objective.fits_one_flight(length)  # a site might make even one flight cheaper
    # A launch site halfway to the far clusters: even the route one battery flies is cheaper from there.
    near_site = _far_pair(launch_sites=((6000.0, 0.0),))
    big = UavParams(battery_wh=1e4)
    objective = RouteObjective(near_site, big, GameParams())
    heads, order = near_site.central_nodes, np.array([0, 1, 3, 2])
    length = near_site.tour_length(heads, order)
    single = objective.single_flight_j(length)
    assert objective.cost(heads, order, length) < single
    assert objective.cost(heads, order, length) == pytest.approx(
        split_route(near_site, heads, order, big).energy_j
    )
    base_only = RouteObjective(_far_pair(launch_sites=None), big, GameParams())
    assert base_only.fits_one_flight(length)
    assert base_only.cost(heads, order, length) == pytest.approx(single)


# --------------------------------------------------------------------------------------------- references


def test_multi_depot_reference_equals_brute_force_and_uses_the_site(optimum):
    s = _far_pair()
    ref = solve_sortie_reference(s, UAV, time_limit_s=1.0)
    assert ref.plan.feasible
    assert ref.plan.energy_j == pytest.approx(optimum, rel=1e-6)
    assert ref.pyvrp_energy_j >= ref.plan.energy_j - 1e-6
    assert any(x.site == 1 for x in ref.plan.sorties)
    assert all(s.cluster[ref.heads[c]] == c for c in range(4))
    # each sortie's energy from its own site, recomputed from the positions
    for x in ref.plan.sorties:
        clusters = ref.order[x.start : x.stop].tolist()
        e = _sortie_energy(s, UAV, ref.heads[clusters].tolist(), clusters, x.site)
        assert x.energy_j == pytest.approx(e, rel=1e-9)
    # from the base alone the far clusters are out of reach; the message counts the sites
    with pytest.raises(ValueError, match=r"cluster 7 is out of reach: no sink can be visited from the base "):
        solve_sortie_reference(_far_pair(launch_sites=None), UAV, time_limit_s=0.5)
    with pytest.raises(ValueError, match=r"from the base or any of its 1 launch site\(s\)"):
        solve_sortie_reference(s, UavParams(battery_wh=5.0), time_limit_s=0.5)
    with pytest.raises(ValueError, match="launch sites"):
        solve_makespan_reference(s, UAV, 2, time_limit_s=0.5)


def test_solve_reference_plans_from_the_sites(optimum):
    r = solve(_far_pair(), "reference", 0, time_limit_s=0.5, uav=UAV)
    assert r.feasible and r.energy_j == pytest.approx(optimum, rel=1e-6)
    assert {x.site for x in r.sorties} == {0, 1}


# --------------------------------------------------------------------------------------------- the game


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_game_reaches_the_brute_force_optimum_from_the_sites(seed, optimum):
    s = _far_pair()
    result = solve(s, "gf-dueling", seed, uav=UAV, game=TINY)
    assert result.feasible
    assert result.energy_j == pytest.approx(optimum, rel=1e-6)
    sites = [x.site for x in result.sorties]
    assert sorted(sites) == [0, 1]
    plan = split_route(s, np.array([list(s.node_ids).index(h) for h in result.heads]), _order(s, result), UAV)
    assert [x.site for x in plan.sorties] == sites
    for x, record in zip(plan.sorties, result.sorties):
        assert record.energy_j == pytest.approx(x.energy_j) and record.length_m == pytest.approx(x.length_m)
    # the far clusters' sortie flies from the launch site
    far = next(x for x in result.sorties if x.site == 1)
    assert sorted(far.tour) == [16, 18]
    assert result.battery_line.startswith("2 sorties from 2 sites (base, launch site 1), ")
    # the document keeps each sortie's site, and reads back to the same result
    doc = result.to_dict()
    assert [x["site"] for x in doc["sorties"]] == sites
    back = RouteResult.from_dict(json.loads(json.dumps(doc)))
    assert back == result and [x.site for x in back.sorties] == sites
    assert back.to_dict() == doc
    # an older document without sites reads as flown from the base
    old = {**doc, "sorties": [{k: v for k, v in x.items() if k != "site"} for x in doc["sorties"]]}
    assert [x.site for x in RouteResult.from_dict(old).sorties] == [0, 0]


def _order(s: Scenario, result: RouteResult) -> np.ndarray:
    """The result's visiting order as cluster indices."""
    return np.array([list(s.cluster_ids).index(c) for c in result.order])


def test_moving_and_cutting_sorties_finds_what_the_split_of_the_order_cannot():
    """The base's loop A C D E B: A and B near the base, C, D, E near the launch site. Any split of that
    order flies A and B apart (or everything from one site); the best plan flies A, B from the base and
    C, D, E from the site, which only moving a sortie next to another (or cutting a loop) reaches. One
    sensor per cluster: the sinks are fixed, so every order can be priced by its exact split (the
    brute-force optimum)."""
    positions = np.array(
        [[500.0, 300.0], [10_300.0, 400.0], [10_600.0, 0.0], [10_300.0, -400.0], [500.0, -300.0]]
    )
    s = Scenario(
        positions=positions,
        cluster=np.arange(5),
        node_ids=np.arange(5),
        cluster_ids=np.arange(5),
        base_station=np.array([0.0, 0.0]),
        flight_height_m=100.0,
        launch_sites=np.array([[10_000.0, 0.0]]),
    )
    uav = UavParams(battery_wh=1000.0)  # the battery never binds: every plan is one of energy alone
    objective = RouteObjective(s, uav, GameParams())
    heads = np.arange(5)
    best = min(split_route(s, heads, np.array(o), uav).energy_j for o in itertools.permutations(range(5)))
    loop = np.array([0, 1, 2, 3, 4])
    _, _, descended = polish_sorties(objective, heads, loop, cuts=False)
    h, o, cut = polish_sorties(objective, heads, loop)
    assert descended > best * 1.01  # the descent alone keeps A and B apart
    assert cut == pytest.approx(best, rel=1e-9)
    plan = objective.plan(h, o)
    assert sorted((x.site, sorted(o[x.start : x.stop].tolist())) for x in plan.sorties) == [
        (0, [0, 4]),
        (1, [1, 2, 3]),
    ]


@pytest.mark.slow
def test_at_paper_scale_the_polish_reaches_pyvrps_multi_depot_plan():
    """Paper seed 0 with launch sites at the sensors nearest the middle of the area and of its right edge:
    PyVRP flies 4 clusters from the base, 4 from the middle and 12 from the right. From PyVRP's single tour
    the descent alone flies 16 clusters from the middle (3.9 % more); cutting that loop in two, each part
    with its own sinks, comes within 1 %."""
    import dataclasses

    from core.model.scenario import paper_scenario
    from core.routing.reference import solve_reference

    s = paper_scenario(0)
    width, depth = s.positions.max(axis=0)
    near = [
        int(np.argmin(np.linalg.norm(s.positions - p, axis=1)))
        for p in ([width / 2, depth / 2], [width, depth / 2])
    ]
    s = dataclasses.replace(s, launch_sites=s.positions[near])
    uav = UavParams()
    objective = RouteObjective(s, uav, GameParams())
    tour = solve_reference(s, time_limit_s=1.0)
    _, _, descended = polish_sorties(objective, tour.heads, tour.order, cuts=False)
    h, o, cost = polish_sorties(objective, tour.heads, tour.order)
    pyvrp = solve_sortie_reference(s, uav, time_limit_s=2.0).plan.energy_j
    assert cost <= descended and cost <= pyvrp * 1.01
    assert descended > pyvrp * 1.02  # the moves are what closes it
    assert len(objective.plan(h, o).sorties) == 3
