"""The CHP's preferences: each candidate sink's Q-value in the present state, read from the online network's
forward pass, NaN exactly for the nodes that may not be sinks, and reading them changes nothing in the game
(the same seed gives the same route, epochs and networks with and without them)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from core.game.events import ReportPreferences
from core.game.game import StackelbergGame
from core.model.radio import reach
from core.model.scenario import generate_scenario
from tests.helpers import TINY_GAME, TINY_SCENARIO, one_torch_thread

LONG_CHP = dataclasses.replace(TINY_GAME, chp_max_epochs=60, chp_patience=60)
"""CHP phases long enough to learn (32 joint choices in memory before the first step)."""


@pytest.fixture(scope="module")
def scenario():
    return generate_scenario(TINY_SCENARIO, np.random.default_rng(0), name="tiny")


def direct_q(chp) -> np.ndarray:
    """(K, n_max) the online network's Q-values for the CHP's present state, called directly."""
    with torch.no_grad():
        return chp.online(chp._encode(chp.state[None]))[:, 0].numpy()


@pytest.mark.parametrize("algo", ["gf-dueling", "gf-dqn"])
def test_the_scores_are_the_online_networks_q_values_for_the_present_state(scenario, algo):
    with one_torch_thread():
        game = StackelbergGame(scenario, algo, 3, game=LONG_CHP)
        for _ in range(40):  # CHP epochs: the network has learnt and the state has moved
            game.step()
        chp = game.chp
        assert chp.learn_steps > 0
        scores = chp.preferences()
        q = direct_q(chp)
    assert scores.shape == (scenario.num_sensors,)
    assert not np.isnan(scores).any()  # no radio range: every node is a candidate
    for i, members in enumerate(scenario.members):
        np.testing.assert_array_equal(scores[members], q[i, : len(members)].astype(float))
    # The greedy choice is the cluster's highest score, as the chooser's own argmax says.
    greedy = chp.heads_of(chp.greedy())
    for i, members in enumerate(scenario.members):
        assert greedy[i] == members[np.argmax(scores[members])]


def test_nan_exactly_for_the_nodes_that_may_not_be_sinks(scenario):
    need = reach(scenario)
    radio = max(float(need[m].min()) for m in scenario.members) * 1.0001  # every cluster keeps one
    game_params = dataclasses.replace(TINY_GAME, radio_range_m=radio)
    with one_torch_thread():
        game = StackelbergGame(scenario, "gf-dueling", 0, game=game_params)
        for _ in range(5):
            game.step()
        scores = game.chp.preferences()
        q = direct_q(game.chp)
    candidates = game.objective.mask
    assert 0 < candidates.sum() < scenario.num_sensors
    np.testing.assert_array_equal(np.isnan(scores), ~candidates)
    for i, members in enumerate(scenario.members):
        ok = candidates[members]
        np.testing.assert_array_equal(scores[members[ok]], q[i, : len(members)][ok].astype(float))


def test_the_snapshot_carries_them_only_when_asked_and_they_move_as_the_chp_learns(scenario):
    with one_torch_thread():
        game = StackelbergGame(scenario, "gf-dueling", 1, game=LONG_CHP)
        seen = []
        game.subscribe(seen.append)
        for _ in range(33):
            game.step()
        assert seen[-1].chp_preferences is None
        game.post(ReportPreferences(True))
        game.step()
        first = seen[-1].chp_preferences
        np.testing.assert_array_equal(first, game.chp.preferences())
        assert not first.flags.writeable
        for _ in range(5):
            game.step()
        assert seen[-1].partner == "CHP"
        later = seen[-1].chp_preferences
        assert game.chp.learn_steps >= 5
        assert not np.array_equal(first, later)  # the network learnt
        game.post(ReportPreferences(False))
        game.step()
        assert seen[-1].chp_preferences is None


def test_a_baseline_has_no_chp_and_so_no_scores(scenario):
    with one_torch_thread():
        game = StackelbergGame(scenario, "dueling", 0, game=TINY_GAME)
        game.post(ReportPreferences(True))
        game.step()
        assert game.chp is None and game.snapshot().chp_preferences is None


def _play(scenario, algo: str, read: bool):
    """A tiny game played to its end; with ``read`` every snapshot carries the Q-values and a listener reads
    them (asked for at the start and again half way)."""
    with one_torch_thread():
        torch.manual_seed(1234)
        game = StackelbergGame(scenario, algo, 7, game=LONG_CHP)
        read_values = []
        if read:
            game.subscribe(lambda s: read_values.append(s.chp_preferences))
            game.post(ReportPreferences(True))
        while game.step():
            if read and game.epoch == 20:
                game.post(ReportPreferences(False))
                game.post(ReportPreferences(True))
        torch_after = torch.rand(3)
        return game, game.result(), read_values, torch_after, game.rng.random()


@pytest.mark.parametrize("algo", ["gf-dueling", "gf-attention"])
def test_reading_them_changes_nothing(scenario, algo):
    _play(scenario, algo, read=False)  # the first game loads the pretrained attention policy once
    plain, plain_result, _, plain_torch, plain_rng = _play(scenario, algo, read=False)
    read, read_result, values, read_torch, read_rng = _play(scenario, algo, read=True)
    assert sum(v is not None for v in values) > 10
    assert read_result.epochs == plain_result.epochs
    np.testing.assert_array_equal(read_result.heads, plain_result.heads)
    np.testing.assert_array_equal(read_result.order, plain_result.order)
    assert read_result.tour_length == plain_result.tour_length
    for name in ("tour_length", "greedy_tour_length", "best_tour_length", "epsilon", "loss", "partner"):
        np.testing.assert_array_equal(read_result.history.column(name), plain_result.history.column(name))
    assert read.chp.learn_steps == plain.chp.learn_steps > 0
    for a, b in zip(read.chp.online.parameters(), plain.chp.online.parameters()):
        assert torch.equal(a, b)
    assert torch.equal(read_torch, plain_torch) and read_rng == plain_rng  # no random number drawn
