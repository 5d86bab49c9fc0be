"""The finish of a large game: cluster reinsertion in still air, then an iterated local search of
double-bridge kicks, one kick per call of ``step`` after the budget (Model note 37)."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

import core.game.game as game_module
from core.game.events import Pause, Resume
from core.game.game import StackelbergGame, finish_kicks
from core.model.params import GameParams, ScenarioParams
from core.model.scenario import generate_scenario
from core.routing.localsearch import descend
from core.runs.checkpoint import game_state, load_checkpoint, restore_game, save_checkpoint

PARAMS = GameParams(nop_epochs=100, rounds=2, chp_max_epochs=20, chp_patience=5)


def _scenario(k: int = 9, seed: int = 3):
    return generate_scenario(ScenarioParams(num_sensors=4 * k, num_clusters=k), np.random.default_rng(seed))


@pytest.fixture
def small_finish(monkeypatch):
    """The finish from 6 clusters on, 2 kicks per cluster (the shipped values apply from 100)."""
    monkeypatch.setattr(game_module, "FINISH_FROM_CLUSTERS", 6)
    monkeypatch.setattr(game_module, "FINISH_KICKS_PER_CLUSTER", 2)


def _play(game: StackelbergGame) -> list[tuple[int, tuple[int, int] | None, float, bool]]:
    seen = []
    game.subscribe(lambda snap: seen.append((snap.epoch, snap.finish, snap.best_tour_length, snap.done)))
    while game.step():
        pass
    return seen


def test_below_the_size_there_is_no_finish():
    assert finish_kicks(99) == 0 and finish_kicks(100) == 100 * game_module.FINISH_KICKS_PER_CLUSTER
    seen = _play(StackelbergGame(_scenario(), "gf-dueling", 0, game=PARAMS))
    assert all(finish is None for _, finish, _, _ in seen)


def test_the_finish_kicks_after_the_budget_without_epochs_and_never_lengthens(small_finish):
    s = _scenario()
    game = StackelbergGame(s, "gf-dueling", 0, game=PARAMS)
    seen = _play(game)
    during = [(e, f, b, d) for e, f, b, d in seen if f is not None]
    kicks = 2 * s.num_clusters
    assert [f for _, f, _, _ in during] == [(i, kicks) for i in range(kicks)]
    assert len({e for e, *_ in during}) == 1  # no epoch during the finish
    assert game.nop_epochs == PARAMS.nop_epochs
    lengths = [b for *_, b, _ in during] + [game.best_length]
    assert all(b <= a + 1e-9 for a, b in zip(lengths, lengths[1:]))
    assert not any(d for *_, d in during) and game.done and game.finish_left is None
    # The route it ends on is a fixed point of the descent with reinsertion.
    _, _, length = descend(s, game.best_heads, game.best_order, reinsertion=True)
    assert length == pytest.approx(game.best_length)


def test_the_kicks_shorten_routes_the_descent_alone_leaves(small_finish):
    """From random routes of a 12-cluster cycle the descent with reinsertion stops at a local optimum; the
    finish's kicks go below it on some, and never above."""
    gains = []
    for seed in range(4):
        s = _scenario(12, seed)
        game = StackelbergGame(s, "gf-dueling", 0, game=PARAMS)
        rng = np.random.default_rng(seed)
        game.best_heads = np.array([rng.choice(m) for m in s.members])
        game.best_order = rng.permutation(s.num_clusters)
        game.best_length = s.tour_length(game.best_heads, game.best_order)
        game.best_cost = game.objective.cost(game.best_heads, game.best_order, game.best_length)
        game._move_both()
        descended = game.best_length
        game.finish_left = finish_kicks(s.num_clusters)
        while game.finish_left is not None:
            game._finish_step()
        assert game.done and game.best_length <= descended + 1e-9
        gains.append(descended - game.best_length)
    assert max(gains) > 1.0


def test_the_learners_alone_have_no_finish(small_finish):
    seen = _play(
        StackelbergGame(_scenario(), "gf-dueling", 0, game=dataclasses.replace(PARAMS, local_search=False))
    )
    assert all(finish is None for _, finish, _, _ in seen)


def test_a_pause_holds_between_kicks_and_a_checkpoint_in_the_finish_resumes_exactly(small_finish, tmp_path):
    s = _scenario()
    plain = StackelbergGame(s, "gf-dueling", 0, game=PARAMS).run()

    game = StackelbergGame(s, "gf-dueling", 0, game=PARAMS)
    posted = []

    def pause_in_finish(snap):
        if snap.finish is not None and snap.finish[0] == 3 and not posted:
            posted.append(snap.best_tour_length)
            game.post(Pause())

    game.subscribe(pause_in_finish)
    results = []
    thread = threading.Thread(target=lambda: results.append(game.run()))
    thread.start()
    deadline = time.monotonic() + 120
    while not (game.paused and posted) and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)  # paused: the game waits for a command and stays where it is
    assert game.paused and game.finish_left == 2 * s.num_clusters - 3 and not game.done
    path = tmp_path / "finish.pt"
    save_checkpoint(path, game_state(game))
    game.post(Resume())
    thread.join(120)
    a = results[0]
    b = restore_game(load_checkpoint(path)).run()
    assert a.tour_length == b.tour_length == plain.tour_length
    np.testing.assert_array_equal(a.order, b.order)
    np.testing.assert_array_equal(a.heads, plain.heads)
