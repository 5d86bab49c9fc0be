"""The NOP: its batched tour environment (the only definition of the tour MDP) and the learner's masks."""

import copy

import numpy as np
import pytest
import torch

from core.agents.nop import NavigationOrderProcessor, TourEnv, leg_reward
from core.agents.schedule import AnnealedEpsilon
from core.model.params import nop_defaults


def test_episodes_are_closed_tours_with_negative_length_reward(tiny_scenario):
    """Three tours in lockstep, each in its own random order: the rewards sum to minus each tour's length."""
    s = tiny_scenario
    heads = s.central_nodes
    env = TourEnv(s.head_distances(heads))
    rng = np.random.default_rng(0)
    orders = np.array([rng.permutation(s.num_clusters) for _ in range(3)])
    pos, visited = env.reset(3)
    assert np.all(pos == s.num_clusters) and not visited.any()
    total = np.zeros(3)
    for t in range(env.moves):
        assert np.all(env.action_mask()[np.arange(3), orders[:, t]])
        total += env.step(orders[:, t])
        assert np.all(env.pos == orders[:, t]) and env.visited.sum() == 3 * (t + 1)
    assert env.visited.all()
    for order, r in zip(orders, total):
        assert r * env.scale == pytest.approx(-s.tour_length(heads, order))


def test_the_replay_recomputes_the_env_reward(tiny_scenario):
    env = TourEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes), reward="paper", power_ratio=1.3)
    env.reset(2)
    first = env.step(np.array([3, 1]))
    start = np.full(2, env.k)
    np.testing.assert_array_equal(first, env.rewards(start, np.array([3, 1]), np.array([False, False])))


def test_invalid_actions_are_refused_and_change_nothing(tiny_scenario):
    env = TourEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
    env.reset(2)
    env.step(np.array([2, 3]))
    before = env.state_dict()
    for bad in ([2, 4], [4, 6], [-1, 0], [0]):  # a revisit, out of range, negative, wrong count
        with pytest.raises(ValueError):
            env.step(np.array(bad))
        assert env.steps == before["steps"] and np.array_equal(env.visited, before["visited"])
    for _ in range(env.moves - 1):
        env.step(np.argmax(env.action_mask(), axis=1))
    with pytest.raises(ValueError, match="reset first"):
        env.step(np.array([0, 0]))


def test_env_state_dict_round_trip(tiny_scenario):
    s = tiny_scenario
    env = TourEnv(s.head_distances(s.central_nodes), reward="paper")
    env.reset(4)
    env.step(np.array([0, 1, 2, 3]))
    env.set_power_ratio(0.7)
    other = TourEnv(s.head_distances(np.array([m[-1] for m in s.members])), reward="paper")
    other.load_state_dict(copy.deepcopy(env.state_dict()))
    assert all(np.array_equal(v, other.state_dict()[k]) for k, v in env.state_dict().items())
    np.testing.assert_array_equal(env.step(np.array([4, 4, 4, 4])), other.step(np.array([4, 4, 4, 4])))


def test_paper_reward_is_inverse_distance():
    r = leg_reward(np.array([1.0, 2.0]), "paper", scale=1.0)
    assert r[0] == pytest.approx(2 * r[1])


def test_masks_never_allow_a_revisit(tiny_scenario):
    """Fully random and fully greedy tours both visit every cluster exactly once."""
    env = TourEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
    for greedy_prob in (0.0, 1.0):
        nop = NavigationOrderProcessor(
            env, nop_defaults(True), AnnealedEpsilon(greedy_prob, 1.0, 1), np.random.default_rng(0)
        )
        orders = nop.run_episodes(64, train=True)
        k = tiny_scenario.num_clusters
        assert np.all(np.sort(orders, axis=1) == np.arange(k))


def test_no_base_station_tours_start_at_cluster_zero(instances_dir):
    from core.model.gtsplib import read_gtsp

    s = read_gtsp(instances_dir / "11eil51.gtsp")
    env = TourEnv(s.head_distances(s.central_nodes), has_base=False)
    nop = NavigationOrderProcessor(
        env, nop_defaults(False), AnnealedEpsilon(0.5, 1.0, 1), np.random.default_rng(0)
    )
    orders = nop.run_episodes(8)
    assert np.all(orders[:, 0] == 0)
    assert np.all(np.sort(orders, axis=1) == np.arange(s.num_clusters))


def test_learning_finds_a_near_optimal_order(tiny_scenario):
    """A few hundred tours of training: the greedy tour is far better than a random order and near the
    brute-force best order for these sinks."""
    import itertools

    s = tiny_scenario
    heads = s.central_nodes
    lengths = [s.tour_length(heads, np.array(p)) for p in itertools.permutations(range(s.num_clusters))]
    env = TourEnv(s.head_distances(heads))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        nop = NavigationOrderProcessor(
            env, nop_defaults(True), AnnealedEpsilon(0.9, 1.00014, 1), np.random.default_rng(0)
        )
    for _ in range(60):
        nop.run_episodes(16)
    after = s.tour_length(heads, nop.greedy_order())
    assert nop.learn_steps > 100
    assert after < np.mean(lengths)
    assert after <= min(lengths) * 1.10


def test_learner_state_dict_round_trip(tiny_scenario):
    """A NOP loaded with another's state flies and learns exactly as that one does from then on."""

    def make(seed):
        env = TourEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            return NavigationOrderProcessor(
                env, nop_defaults(True), AnnealedEpsilon(0.5, 1.001, 1), np.random.default_rng(seed)
            )

    a, b = make(0), make(1)
    for _ in range(3):
        a.run_episodes(8)
    a.set_learning_rate(0.003)
    a.set_param("batch_size", 64)
    b.load_state_dict(copy.deepcopy(a.state_dict()))
    b.epsilon.load_state_dict(a.epsilon.state_dict())
    b.rng.bit_generator.state = a.rng.bit_generator.state  # the game owns and saves the generator
    assert b.params == a.params and b.optimizer.param_groups[0]["lr"] == 0.003
    for _ in range(3):
        np.testing.assert_array_equal(a.run_episodes(8), b.run_episodes(8))
    assert a.last_loss == b.last_loss and a.learn_steps == b.learn_steps


def test_one_copy_of_the_learning_rate_and_epsilon_growth(tiny_scenario):
    env = TourEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
    eps = AnnealedEpsilon(0.9, 1.00014, 1)
    nop = NavigationOrderProcessor(env, nop_defaults(False), eps, np.random.default_rng(0))
    nop.set_learning_rate(0.02)
    nop.set_epsilon_growth(1.01)
    assert nop.optimizer.param_groups[0]["lr"] == 0.02 == nop.params.learning_rate
    assert eps.growth == 1.01 == nop.params.epsilon_growth
    with pytest.raises(ValueError, match="learning_rate"):
        nop.set_learning_rate(2.0)
    with pytest.raises(ValueError, match="cannot change"):
        nop.set_param("hidden", 8)
    assert nop.params.learning_rate == 0.02  # a refused value changes nothing
