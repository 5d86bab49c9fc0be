"""The NOP: its Gymnasium environment and the learner's masks."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from core.agents.nop import NavigationOrderEnv, NavigationOrderProcessor, leg_reward
from core.agents.schedule import AnnealedEpsilon
from core.model.params import nop_defaults


def test_check_env(tiny_scenario):
    env = NavigationOrderEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
    check_env(env, skip_render_check=True)


def test_episode_is_a_closed_tour_with_negative_length_reward(tiny_scenario):
    s = tiny_scenario
    heads = s.central_nodes
    env = NavigationOrderEnv(s.head_distances(heads))
    obs, info = env.reset(seed=0)
    order, total, done = [], 0.0, False
    while not done:
        a = int(np.flatnonzero(info["action_mask"])[0])
        obs, r, done, truncated, info = env.step(a)
        total += r
        order.append(a)
    assert sorted(order) == list(range(s.num_clusters))
    assert total * env.scale == pytest.approx(-s.tour_length(heads, np.array(order)))


def test_invalid_action_does_not_change_the_tour(tiny_scenario):
    env = NavigationOrderEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
    obs, info = env.reset()
    obs, _, _, _, info = env.step(2)
    obs2, r, done, _, info2 = env.step(2)  # revisit
    assert info2["invalid_action"] and not done and r < 0
    assert np.array_equal(obs, obs2)


def test_paper_reward_is_inverse_distance():
    r = leg_reward(np.array([1.0, 2.0]), "paper", scale=1.0)
    assert r[0] == pytest.approx(2 * r[1])


def test_masks_never_allow_a_revisit(tiny_scenario):
    """Fully random and fully greedy tours both visit every cluster exactly once."""
    env = NavigationOrderEnv(tiny_scenario.head_distances(tiny_scenario.central_nodes))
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
    env = NavigationOrderEnv(s.head_distances(s.central_nodes), has_base=False)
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

    import torch

    s = tiny_scenario
    heads = s.central_nodes
    lengths = [s.tour_length(heads, np.array(p)) for p in itertools.permutations(range(s.num_clusters))]
    env = NavigationOrderEnv(s.head_distances(heads))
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
