"""The game on battery sorties, with a radio range and with the sensors' energy in its objective."""

import itertools

import numpy as np
import pytest

from core.game.game import StackelbergGame
from core.model.params import GameParams, UavParams
from core.model.radio import RadioParams, sink_candidates, sink_costs
from core.model.scenario import Scenario, paper_scenario
from core.model.sorties import split_route
from core.routing.objective import RouteObjective, central_candidates
from tests.helpers import brute_force_optimum

QUICK = GameParams(nop_epochs=480, rounds=3, chp_max_epochs=60, chp_patience=10, tolerance=0.01)


def _small():
    """5 clusters of 2 sensors 2-3 km around a central base station: a tour needs several batteries."""
    rng = np.random.default_rng(3)
    angles = np.linspace(0, 2 * np.pi, 5, endpoint=False) + rng.uniform(0, 0.5, 5)
    centres = rng.uniform(2000, 3000, 5)[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    return Scenario(
        positions=np.repeat(centres, 2, axis=0) + rng.normal(0, 150, (10, 2)),
        cluster=np.repeat(np.arange(5), 2),
        node_ids=np.arange(10),
        cluster_ids=np.arange(5),
        base_station=np.zeros(2),
        flight_height_m=100.0,
    )


def _sortie_optimum(scenario, uav):
    """Brute force: every sink choice and order, split exactly; the least energy of feasible sorties."""
    best = np.inf
    for heads in itertools.product(*scenario.members):
        heads = np.array(heads)
        for order in itertools.permutations(range(scenario.num_clusters)):
            plan = split_route(scenario, heads, np.array(order), uav)
            if plan.feasible:
                best = min(best, plan.energy_j)
    return best


@pytest.mark.slow
def test_game_plays_on_the_split_routes_energy():
    scenario = _small()
    big = UavParams(battery_wh=1e4)
    _, heads, order = brute_force_optimum(scenario)  # the shortest single tour
    one = split_route(scenario, heads, order, big).energy_j
    alone = max(split_route(scenario, scenario.central_nodes, np.array([c]), big).energy_j for c in range(5))
    uav = UavParams(battery_wh=max(1.15 * alone, one / 2.5) / 3600 / 0.8)
    game = StackelbergGame(scenario, "gf-dueling", seed=0, uav=uav, game=QUICK)
    result = game.run()
    plan = split_route(scenario, result.heads, result.order, uav)
    assert plan.feasible and len(plan.sorties) >= 2
    assert result.energy_j == pytest.approx(plan.energy_j)  # the result reports the sorties' energy
    assert game.snapshot().best_energy_j == pytest.approx(plan.energy_j)  # and so does the snapshot
    assert len(game.snapshot().best_sorties.sorties) == len(plan.sorties)
    assert result.energy_j <= _sortie_optimum(scenario, uav) * 1.02


def test_default_battery_at_paper_scale_is_the_paper_objective():
    """While a route fits one battery, its cost is eq (1)'s one-flight energy."""
    scenario = paper_scenario(0)
    objective = RouteObjective(scenario, UavParams(), GameParams())
    heads, order = scenario.central_nodes, np.arange(20)
    from core.routing.localsearch import descend

    heads, order, length = descend(scenario, heads, order)
    plan = split_route(scenario, heads, order, UavParams())
    assert len(plan.sorties) == 1 and plan.feasible
    assert objective.cost(heads, order, length) == pytest.approx(plan.energy_j)
    assert 0.5 < plan.sorties[0].battery_used < 0.8


@pytest.mark.slow
def test_radio_range_keeps_every_chosen_sink_in_reach_of_its_members():
    scenario = paper_scenario(0)
    params = GameParams(
        nop_epochs=320, rounds=2, chp_max_epochs=40, chp_patience=10, tolerance=0.01, radio_range_m=480.0
    )
    game = StackelbergGame(scenario, "gf-dueling", seed=1, game=params)
    seen = []
    game.subscribe(lambda snap: seen.append(snap.heads))
    result = game.run()
    for heads in [*seen, result.heads]:
        for c, members in enumerate(scenario.members):
            d = np.linalg.norm(scenario.positions[members] - scenario.positions[heads[c]], axis=1)
            assert d.max() <= 480.0  # checked independently of the mask
    # The baselines' "central node" becomes the in-range node nearest the centroid.
    mask = sink_candidates(scenario, 480.0).mask
    central = central_candidates(scenario, mask)
    assert mask[central].all()
    assert (central == scenario.central_nodes)[mask[scenario.central_nodes]].all()
    baseline = StackelbergGame(scenario, "dueling", seed=1, game=params).run()
    assert baseline.heads.tolist() == central.tolist()


def test_uncovered_cluster_is_refused_in_one_line():
    with pytest.raises(ValueError, match="no node reaches all members of cluster"):
        StackelbergGame(paper_scenario(0), "gf-dueling", game=GameParams(radio_range_m=100.0))


@pytest.mark.slow
def test_sensor_weight_trades_uav_energy_for_sensor_energy():
    scenario = paper_scenario(2)
    costs = sink_costs(scenario, UavParams(), RadioParams())
    base = dict(nop_epochs=320, rounds=2, chp_max_epochs=40, chp_patience=10, tolerance=0.01)
    plain = StackelbergGame(scenario, "gf-dueling", seed=0, game=GameParams(**base)).run()
    weighted = StackelbergGame(
        scenario, "gf-dueling", seed=0, game=GameParams(**base, sensor_weight=50.0)
    ).run()
    assert costs[weighted.heads].sum() < costs[plain.heads].sum()
    assert weighted.energy_j >= plain.energy_j * 0.999


@pytest.mark.parametrize("battery_wh", [30.0, 60.0, 100.0])
def test_fast_split_energy_equals_the_plans(battery_wh):
    """The game's fast pricing of a split is the exact split's energy (core.model.sorties)."""
    scenario = paper_scenario(0)
    objective = RouteObjective(scenario, UavParams(battery_wh=battery_wh), GameParams())
    rng = np.random.default_rng(int(battery_wh))
    for _ in range(50):
        heads = np.array([rng.choice(m) for m in scenario.members])
        order = rng.permutation(scenario.num_clusters)
        plan = objective.plan(heads, order)
        assert objective.split_energy(heads, order) == pytest.approx(plan.energy_j, rel=1e-12)
        length = scenario.tour_length(heads, order)
        assert objective.cost(heads, order, length) == pytest.approx(
            objective.uav_energy(heads, order, length)
        )


def test_paper_method_plays_the_one_flight_energy_whatever_the_battery():
    """--paper-method is the paper's objective: a battery too small for its routes changes nothing it
    learns (same route as with an unlimited battery), while the default game prices the sorties."""
    scenario = _small()
    tiny, huge = UavParams(battery_wh=40.0), UavParams(battery_wh=1e6)
    heads, order = scenario.central_nodes, np.arange(5)
    length = scenario.tour_length(heads, order)
    paper = RouteObjective(scenario, tiny, GameParams.paper_method())
    default = RouteObjective(scenario, tiny, GameParams())
    assert not paper.fits_one_flight(length)
    assert paper.cost(heads, order, length) == pytest.approx(paper.single_flight_j(length))
    assert default.cost(heads, order, length) > paper.cost(heads, order, length)
    quick = GameParams.paper_method(nop_epochs=240, rounds=2, chp_max_epochs=40, chp_patience=10)
    runs = [StackelbergGame(scenario, "gf-dueling", seed=1, uav=u, game=quick).run() for u in (tiny, huge)]
    assert list(runs[0].order) == list(runs[1].order) and list(runs[0].heads) == list(runs[1].heads)
    assert runs[0].epochs == runs[1].epochs
