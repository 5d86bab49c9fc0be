"""PlayOn: a game that has ended plays more game rounds, past the budget it was built with."""

import dataclasses

import numpy as np
import pytest

from core.agents.schedule import AnnealedEpsilon
from core.game.events import PlayOn
from core.game.game import StackelbergGame
from core.model.params import GameParams, ScenarioParams
from core.model.scenario import generate_scenario
from core.runs.checkpoint import game_state, restore_game

PARAMS = GameParams(nop_epochs=65, rounds=2, chp_max_epochs=20, chp_patience=5, nop_parallel_tours=8)
"""65 NOP epochs over 2 rounds: a share of 32, and the last round plays the remaining 33."""


def small_game(params: GameParams = PARAMS, seed: int = 4) -> StackelbergGame:
    s = generate_scenario(ScenarioParams(num_sensors=30, num_clusters=6), np.random.default_rng(seed))
    return StackelbergGame(s, "gf-dueling", seed, game=params)


def finished_game(params: GameParams = PARAMS) -> StackelbergGame:
    game = small_game(params)
    game.run()
    assert game.done and game.nop_epochs == params.nop_epochs
    return game


def play_on(game: StackelbergGame, rounds: int = 1) -> None:
    game.post(PlayOn(rounds))
    game.step()  # applies it, then plays the first epoch of the new round


def test_a_finished_game_plays_one_more_round_of_the_nop_share():
    game = finished_game()
    chp, nop, best_cost, epochs = game.chp, game.nop, game.best_cost, game.epoch
    play_on(game)
    assert game.notice is None and not game.done and game.round == PARAMS.rounds
    assert game.params == dataclasses.replace(PARAMS, rounds=3, nop_epochs=65 + 32)
    # The new round's ε restarts as the larger game's would (greedy probability for R = 3, not R = 2).
    larger = AnnealedEpsilon(game.chp_params.epsilon_start, game.chp_params.epsilon_growth, 3)
    assert game.eps_chp.rounds == game.eps_nop.rounds == 3
    assert game.eps_chp.restart_value(2) == larger.restart_value(2) < 1.0  # it explores again
    game.run()
    assert game.done and game.nop_epochs == 65 + 32 and game.round == 2  # the larger budget, exactly
    assert game.epoch > epochs and game.best_cost <= best_cost
    assert game.chp is chp and game.nop is nop  # the same learners trained on
    assert game.snapshot().nop_epoch_budget == 97


def test_playing_on_several_rounds_at_once():
    game = finished_game()
    play_on(game, rounds=2)
    game.run()
    assert game.params.rounds == 4 and game.nop_epochs == game.params.nop_epochs == 65 + 2 * 32
    partner = game.history.view().column("partner")
    rounds = game.history.view().column("round")
    nop_per_round = [int(((rounds == r) & (partner == 1)).sum()) for r in range(4)]
    assert nop_per_round == [32, 33, 32, 32]  # each new round its share, the last the rest of the budget


def test_a_played_on_game_resumes_from_its_checkpoint_exactly():
    """The budget, the ε schedule and the round are all in the checkpoint: a played-on game restored from
    it continues exactly as the game itself does."""
    game = finished_game()
    play_on(game)
    copy = restore_game(game_state(game))
    a, b = game.run(), copy.run()
    assert a.energy_j == b.energy_j and a.epochs == b.epochs and a.nop_epochs == b.nop_epochs
    np.testing.assert_array_equal(a.order, b.order)
    np.testing.assert_array_equal(a.heads, b.heads)
    np.testing.assert_array_equal(a.history.column("tour_length"), b.history.column("tour_length"))


def test_a_game_stopped_at_an_equilibrium_plays_on_from_a_perturbed_copy():
    params = dataclasses.replace(PARAMS, nop_epochs=400, rounds=10, restart_at_equilibrium=False)
    game = small_game(params)
    game.run()
    assert game.done and game.equilibrium and game.round < params.rounds - 1  # stopped early
    best = game.best_order.copy()
    play_on(game)
    assert game.notice is None and not game.equilibrium and game.params.rounds == 11
    assert not np.array_equal(game.order, best)  # a double-bridge kick of the best order
    game.run()
    assert game.done


@pytest.mark.parametrize("rounds", [0, -1, 1.5, True])
def test_a_bad_number_of_rounds_is_refused(rounds):
    game = finished_game()
    game.post(PlayOn(rounds))
    game.step()
    assert game.done and game.params == PARAMS and "rounds must be an integer >= 1" in game.notice


def test_play_on_is_refused_while_the_game_trains_or_after_an_error():
    game = small_game()
    for _ in range(3):
        game.step()
    epoch = game.epoch
    game.post(PlayOn())
    game.step()
    assert "has not finished its last round" in game.notice and game.params == PARAMS
    assert game.epoch == epoch + 1  # the epoch of that step, nothing else
    failed = finished_game()
    failed.fail("RuntimeError: boom")
    failed.post(PlayOn())
    failed.step()
    assert "stopped by an error" in failed.notice and failed.done and failed.params == PARAMS
