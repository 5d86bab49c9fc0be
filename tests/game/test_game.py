"""The Stackelberg game: finds the optimum of a tiny instance, beats central sinks, is reproducible,
and applies commands between epochs."""

import copy
import itertools
import threading
import time

import numpy as np
import pytest

from core.game.events import (
    Pause,
    Resume,
    SetEpsilonGrowth,
    SetFlightHeight,
    SetLearningRate,
    SetUavParams,
    Stop,
)
from core.game.game import StackelbergGame
from core.model.params import GameParams, UavParams
from tests.helpers import brute_force_optimum, limbic_scenario

# The learning tests play the paper's method alone (no local search, stop at the first equilibrium), so they
# test the learners; tests/game/test_localsearch.py covers the default game with local search.
SMALL = GameParams.paper_method(nop_epochs=1000, rounds=5, chp_max_epochs=200, chp_patience=30)


def _central_optimum(s):
    heads = s.central_nodes
    return min(s.tour_length(heads, np.array(p)) for p in itertools.permutations(range(s.num_clusters)))


@pytest.mark.slow
def test_gf_dueling_finds_the_brute_force_optimum():
    s = limbic_scenario(seed=7)
    opt, _, _ = brute_force_optimum(s)
    result = StackelbergGame(s, "gf-dueling", seed=0, game=SMALL).run()
    assert result.tour_length == pytest.approx(opt, rel=1e-9)
    assert result.equilibrium


@pytest.mark.parametrize("scenario_seed", [0, 1, 4])
@pytest.mark.slow
def test_gf_dueling_is_near_optimal_on_other_tiny_instances(scenario_seed):
    """Within 1.5 % of the optimum. (On scenario seeds 0-7 the gaps are 0.9, 0.2, 0.5, 5.9, 0.7, 3.6, 0.8
    and 0.0 %: the game can stop at a local Nash equilibrium; see bench/README.md.)"""
    s = limbic_scenario(seed=scenario_seed)
    opt, _, _ = brute_force_optimum(s)
    result = StackelbergGame(s, "gf-dueling", seed=0, game=SMALL).run()
    assert result.tour_length <= opt * 1.015


@pytest.mark.parametrize("scenario_seed", [0, 2])
@pytest.mark.slow
def test_game_beats_central_sinks_even_with_their_optimal_order(scenario_seed):
    """Where limbic sinks matter, the game's route is shorter than ANY tour through the central nodes."""
    s = limbic_scenario(seed=scenario_seed)
    central_best = _central_optimum(s)
    gf = StackelbergGame(s, "gf-dueling", seed=0, game=SMALL).run()
    baseline = StackelbergGame(s, "dueling", seed=0, game=SMALL).run()
    assert np.all(baseline.heads == s.central_nodes)
    assert baseline.tour_length >= central_best - 1e-9
    assert gf.tour_length < central_best
    assert np.any(gf.heads != s.central_nodes)


def test_identical_seeds_give_identical_games(tiny_scenario):
    game = GameParams(nop_epochs=200, rounds=2, chp_max_epochs=60, chp_patience=20)
    a = StackelbergGame(tiny_scenario, "gf-dqn", seed=5, game=game).run()
    b = StackelbergGame(tiny_scenario, "gf-dqn", seed=5, game=game).run()
    c = StackelbergGame(tiny_scenario, "gf-dqn", seed=6, game=game).run()
    assert a.tour_length == b.tour_length and np.array_equal(a.order, b.order)
    assert np.array_equal(a.history.column("tour_length"), b.history.column("tour_length"))
    assert not np.array_equal(a.history.column("tour_length"), c.history.column("tour_length"))


def test_history_and_best_are_consistent(tiny_scenario):
    game = GameParams(nop_epochs=160, rounds=2, chp_max_epochs=50, chp_patience=20)
    g = StackelbergGame(tiny_scenario, "gf-dueling", seed=0, game=game)
    r = g.run()
    h = r.history
    assert h.n == r.epochs == r.chp_epochs + r.nop_epochs
    assert np.array_equal(h.column("epoch"), np.arange(1, h.n + 1))
    best = h.column("best_tour_length")
    assert np.all(np.diff(best) <= 1e-9)  # best so far never gets worse
    assert best[-1] == pytest.approx(r.tour_length)
    assert r.tour_length == pytest.approx(tiny_scenario.tour_length(r.heads, r.order))
    assert set(np.unique(h.column("partner"))) == {0.0, 1.0}
    assert r.nop_epochs == 160 or r.equilibrium


def test_snapshots_are_published_and_immutable(tiny_scenario):
    snaps = []
    g = StackelbergGame(
        tiny_scenario,
        "gf-dueling",
        seed=0,
        game=GameParams(nop_epochs=64, rounds=2, chp_max_epochs=30, chp_patience=10),
    )
    g.subscribe(snaps.append)
    for _ in range(20):
        g.step()
    assert len(snaps) == 20
    first = snaps[0]
    n0 = first.history.n
    g.run()
    assert first.history.n == n0 and len(first.history.column("epoch")) == n0
    with pytest.raises(ValueError):
        first.history.column("epoch")[0] = 99.0
    assert snaps[-1].epoch > first.epoch


def test_commands_apply_between_epochs(tiny_scenario):
    g = StackelbergGame(tiny_scenario, "gf-dueling", seed=0, game=GameParams(nop_epochs=400, rounds=2))
    g.post(SetLearningRate("NOP", 0.0004))
    g.post(SetLearningRate("CHP", 0.002))
    g.post(SetEpsilonGrowth("NOP", 1.001))
    g.step()
    assert g.nop.optimizer.param_groups[0]["lr"] == 0.0004
    assert g.chp.optimizer.param_groups[0]["lr"] == 0.002
    assert g.eps_nop.growth == 1.001
    before = g.snapshot()
    g.post(SetUavParams(UavParams(mass_kg=4.0)))
    g.post(SetFlightHeight(150.0))
    g.step()
    after = g.snapshot()
    assert after.scenario.flight_height_m == 150.0
    assert after.energy(before.best_tour_length) > before.energy(before.best_tour_length)


def test_bad_command_is_refused_and_changes_nothing(tiny_scenario):
    g = StackelbergGame(tiny_scenario, "gf-dueling", seed=0)
    g.post(SetLearningRate("NOP", -1.0))
    g.step()
    assert g.nop.optimizer.param_groups[0]["lr"] == pytest.approx(0.01)
    assert "learning_rate" in g.snapshot().notice


def test_pause_resume_stop_from_another_thread(tiny_scenario):
    g = StackelbergGame(tiny_scenario, "gf-dueling", seed=0, game=GameParams(nop_epochs=100_000, rounds=1))
    t = threading.Thread(target=g.run)
    t.start()
    time.sleep(0.3)
    g.post(Pause())
    time.sleep(0.3)
    e1 = g.epoch
    time.sleep(0.3)
    assert g.epoch == e1 and g.paused
    g.post(Resume())
    time.sleep(0.3)
    assert g.epoch > e1
    g.post(Stop())
    t.join(timeout=5)
    assert not t.is_alive()


def test_a_published_pause_is_the_last_epoch(tiny_scenario):
    """Once a snapshot says "paused", no epoch runs until Resume (else the status said "paused"
    for one more epoch, with a count one epoch short). The click lands just after ``run`` read the queue."""
    g = StackelbergGame(tiny_scenario, "gf-dueling", seed=0, game=GameParams(nop_epochs=100_000, rounds=1))
    snaps = []
    g.subscribe(snaps.append)
    reads = {"n": 0}
    read_queue = g._apply_commands  # noqa: SLF001

    def read_then_click():
        read_queue()
        reads["n"] += 1
        if reads["n"] == 5:
            g.post(Pause())

    g._apply_commands = read_then_click  # noqa: SLF001
    g.run(time_limit_s=0.5)
    paused = [i for i, snap in enumerate(snaps) if snap.paused]
    assert paused, "the Pause was applied"
    first = paused[0]
    assert all(snap.epoch == snaps[first].epoch for snap in snaps[first:])
    assert g.epoch == snaps[first].epoch


def test_unknown_algorithm(tiny_scenario):
    with pytest.raises(ValueError, match="algo"):
        StackelbergGame(tiny_scenario, "ppo")


def test_state_dict_round_trip():
    """A game built with the same arguments and loaded with another's state goes on exactly as it does."""
    s = limbic_scenario(seed=3)
    params = GameParams(nop_epochs=200, rounds=3, chp_max_epochs=40, chp_patience=5, nop_parallel_tours=8)
    a = StackelbergGame(s, "gf-dqn", seed=1, game=params)
    a.run(max_epochs=70)
    b = StackelbergGame(s, "gf-dqn", seed=1, game=params)
    b.load_state_dict(copy.deepcopy(a.state_dict()))
    ra, rb = a.run(max_epochs=60), b.run(max_epochs=60)
    for name in ("epoch", "partner", "tour_length", "best_tour_length", "loss", "epsilon"):
        np.testing.assert_array_equal(a.history.view().column(name), b.history.view().column(name))
    assert ra.tour_length == rb.tour_length and ra.epochs == rb.epochs > 70
    with pytest.raises(ValueError, match="CHP state"):
        StackelbergGame(s, "dqn", seed=1, game=params).load_state_dict(a.state_dict())


def test_the_snapshot_names_the_central_nodes_the_game_counts_under_a_radio_range():
    """Under a radio range a cluster's central node may not be a sink candidate; the snapshot's central
    heads are then the candidates nearest the centroids (what the baseline flies), else the central nodes."""
    from core.model.radio import sink_candidates
    from core.model.scenario import paper_scenario
    from core.routing.objective import central_candidates

    s = paper_scenario(0)
    plain = StackelbergGame(s, "gf-dueling", 0, game=GameParams(nop_epochs=16, rounds=1)).snapshot()
    np.testing.assert_array_equal(plain.central_heads, s.central_nodes)
    ranged = GameParams(nop_epochs=16, rounds=1, radio_range_m=500.0)
    mask = sink_candidates(s, 500.0).mask
    expected = central_candidates(s, mask)
    assert (expected != s.central_nodes).any()  # the range moves some clusters' central node
    snap = StackelbergGame(s, "gf-dueling", 0, game=ranged).snapshot()
    np.testing.assert_array_equal(snap.central_heads, expected)
    assert mask[snap.central_heads].all()
