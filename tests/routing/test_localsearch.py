"""Local search: 2-opt / Or-opt never lengthen a tour and leave no improving move; the exact best sinks for
an order match enumeration; the game with local search finds the brute-force optimum."""

import itertools

import numpy as np
import pytest

from core.game.game import StackelbergGame
from core.game.lookahead import SinkLookahead
from core.model.params import GameParams
from core.model.scenario import Scenario, cycle_lengths
from core.routing.localsearch import best_heads, double_bridge, improve_order, or_opt, two_opt
from tests.helpers import brute_force_optimum, limbic_scenario


def _random_matrix(n: int, seed: int) -> np.ndarray:
    pts = np.random.default_rng(seed).uniform(0, 1000, size=(n, 2))
    return np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))


def _cycle_scenario(seed: int, clusters: int = 5, per_cluster: int = 3) -> Scenario:
    s = limbic_scenario(seed=seed, clusters=clusters, per_cluster=per_cluster)
    return Scenario(
        positions=s.positions,
        cluster=s.cluster,
        node_ids=s.node_ids,
        cluster_ids=s.cluster_ids,
        base_station=None,
        name="cycle",
    )


@pytest.mark.parametrize("seed", range(5))
def test_two_opt_and_or_opt_shorten_and_keep_a_permutation_with_a_fixed_start(seed):
    d = _random_matrix(30, seed)
    start = np.random.default_rng(seed).permutation(30)
    for move in (two_opt, or_opt):
        out = move(d, start)
        assert sorted(out) == list(range(30))
        assert out[0] == start[0]
        assert cycle_lengths(d, out) < cycle_lengths(d, start)  # a random tour always has an improving move


@pytest.mark.parametrize("seed", range(5))
def test_no_improving_two_opt_or_single_node_move_is_left(seed):
    """Check the numpy pricing against plain loops over every 2-opt and every single-node relocation."""
    d = _random_matrix(14, seed)
    k = 13
    order = improve_order(d, np.random.default_rng(seed).permutation(k), has_base=True)
    assert sorted(order) == list(range(k))
    tour = np.concatenate([[k], order])
    best = cycle_lengths(d, tour)
    n = len(tour)
    for i, j in itertools.combinations(range(n), 2):
        cand = tour.copy()
        cand[i + 1 : j + 1] = cand[i + 1 : j + 1][::-1]
        if cand[0] == k:
            assert cycle_lengths(d, cand) >= best - 1e-9
    for i in range(1, n):
        rest = np.delete(tour, i)
        for p in range(1, n):
            cand = np.insert(rest, p, tour[i])
            assert cycle_lengths(d, cand) >= best - 1e-9


def test_improve_order_on_a_cycle_keeps_cluster_zero_first():
    d = _random_matrix(21, 3)  # row 20 plays the start (a copy of cluster 0's head, as in head_distances)
    d[20], d[:, 20] = d[0], d[0]
    order = np.concatenate([[0], np.random.default_rng(1).permutation(np.arange(1, 20))])
    out = improve_order(d, order, has_base=False)
    assert out[0] == 0 and sorted(out) == list(range(20))
    assert cycle_lengths(d[:20, :20], out) < cycle_lengths(d[:20, :20], order)


@pytest.mark.parametrize("cycle", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_best_heads_match_enumeration_of_every_sink_combination(seed, cycle):
    s = _cycle_scenario(seed) if cycle else limbic_scenario(seed=seed, clusters=5, per_cluster=3)
    order = np.random.default_rng(seed).permutation(s.num_clusters)
    heads = best_heads(s, order)
    assert all(s.cluster[h] == c for c, h in enumerate(heads))
    exhaustive = min(s.tour_length(np.array(h), order) for h in itertools.product(*s.members))
    assert s.tour_length(heads, order) == pytest.approx(exhaustive, rel=1e-12)


def test_double_bridge_is_a_permutation_that_keeps_the_root():
    rng = np.random.default_rng(0)
    order = np.arange(12)
    kicked = double_bridge(order, rng, fixed_first=True)
    assert kicked[0] == 0 and sorted(kicked) == list(range(12)) and not np.array_equal(kicked, order)


SMALL = GameParams(nop_epochs=400, rounds=4, chp_max_epochs=100, chp_patience=20)


@pytest.mark.slow
def test_game_with_local_search_finds_the_brute_force_optimum():
    """Exact on 7 of the 8 tiny instances and within 0.5 % on the other (measured: seed 6 at 0.11 %). The
    paper's learners alone miss by up to 5.9 % on the same instances (tests/game/test_game.py)."""
    exact = 0
    for scenario_seed in range(8):
        s = limbic_scenario(seed=scenario_seed)
        opt, _, _ = brute_force_optimum(s)
        result = StackelbergGame(s, "gf-dueling", seed=0, game=SMALL).run()
        assert result.equilibrium
        assert result.tour_length <= opt * 1.005
        exact += result.tour_length == pytest.approx(opt, rel=1e-9)
    assert exact >= 7


@pytest.mark.slow
def test_restart_at_equilibrium_plays_on_and_the_switch_stops_at_the_first(tiny_scenario):
    on = StackelbergGame(tiny_scenario, "gf-dueling", seed=0, game=SMALL).run()
    off = StackelbergGame(
        tiny_scenario,
        "gf-dueling",
        seed=0,
        game=GameParams(**{**SMALL.__dict__, "restart_at_equilibrium": False}),
    ).run()
    assert off.equilibria == 1 and off.nop_epochs < SMALL.nop_epochs
    assert on.equilibria >= 1 and on.nop_epochs > off.nop_epochs  # it played on after the first one
    assert on.tour_length <= off.tour_length + 1e-9  # it keeps the best route across restarts


def test_paper_method_switches_both_off():
    p = GameParams.paper_method(nop_epochs=10)
    assert (p.local_search, p.restart_at_equilibrium, p.nop_epochs) == (False, False, 10)
    with pytest.raises(ValueError, match="local_search_tours"):
        GameParams(local_search_tours=-1)
    with pytest.raises(ValueError, match="local_search must be True or False"):
        GameParams(local_search="yes")


def _anticipating_game(s, params):
    game = StackelbergGame(s, "gf-dueling", 0, game=params)
    while not isinstance(game.lookahead, SinkLookahead):
        assert game.step()
    return game


@pytest.mark.slow
def test_the_look_ahead_plays_in_steps_a_pause_holds_it_and_a_checkpoint_resumes_it(tmp_path, monkeypatch):
    """The local search's look-ahead prices its candidates a share per call of ``step`` (no epoch of its
    own): a Pause posted when it starts holds the game there, a checkpoint taken between two of its steps
    continues exactly, and however the candidates are split over the calls the game is the same."""
    from core.game import lookahead as lookahead_module
    from core.game.events import Pause, Resume
    from core.model.params import ScenarioParams
    from core.model.scenario import generate_scenario
    from core.runs.checkpoint import game_state, load_checkpoint, restore_game, save_checkpoint

    s = generate_scenario(ScenarioParams(num_sensors=60, num_clusters=15), np.random.default_rng(3))
    params = GameParams(nop_epochs=160, rounds=2, chp_max_epochs=30, chp_patience=5, tolerance=0.01)
    plain = StackelbergGame(s, "gf-dueling", 0, game=params).run()  # all candidates in one call, if quick

    monkeypatch.setattr(lookahead_module, "ANTICIPATION_STEP_S", 0.0)  # one candidate per call
    game = _anticipating_game(s, params)
    queued = len(game.lookahead.queue)
    assert queued > 2 and game.phase == "CHP"
    epoch = game.epoch
    game.step()
    assert game.epoch == epoch and len(game.lookahead.queue) == queued - 1  # no epoch, one priced
    game.post(Pause())
    game.run(time_limit_s=1.0)
    assert game.paused and game.epoch == epoch and len(game.lookahead.queue) == queued - 1
    path = tmp_path / "ck.pt"
    save_checkpoint(path, game_state(game))
    game.post(Resume())
    a = game.run()
    b = restore_game(load_checkpoint(path))
    assert len(b.lookahead.queue) == queued - 1 and b.epoch == epoch
    b = b.run()
    for r in (a, b):
        assert r.tour_length == plain.tour_length and r.epochs == plain.epochs
        np.testing.assert_array_equal(r.heads, plain.heads)
        np.testing.assert_array_equal(r.order, plain.order)
