"""The CHP: batched choosers, marginal rewards and the one-hot fast path."""

import copy

import numpy as np
import pytest
import torch

from core.agents.chp import ClusterHeadProcessor
from core.agents.networks import BatchedQNetwork, QNetwork, masked_argmax
from core.agents.schedule import AnnealedEpsilon
from core.model.params import chp_defaults
from core.model.scenario import Scenario


def _chp(s, greedy=0.9):
    return ClusterHeadProcessor(
        s, chp_defaults(True), AnnealedEpsilon(greedy, 1.000027, 1), np.random.default_rng(0)
    )


def test_marginal_reward_equals_recomputed_tour_saving(tiny_scenario):
    s = tiny_scenario
    chp = _chp(s)
    order = np.array([3, 1, 0, 5, 2, 4])
    chp.set_order(order)
    rng = np.random.default_rng(1)
    state = np.stack([rng.integers(0, s.cluster_sizes) for _ in range(5)])
    action = np.stack([rng.integers(0, s.cluster_sizes) for _ in range(5)])
    r = chp.marginal_rewards(state, action)
    for b in range(5):
        heads = chp.heads_of(state[b])
        base = s.tour_length(heads, order)
        for i in range(s.num_clusters):
            moved = heads.copy()
            moved[i] = chp.heads_of(action[b])[i]
            assert r[b, i] * chp._unit == pytest.approx(base - s.tour_length(moved, order))


def test_index_input_equals_dense_one_hot():
    torch.manual_seed(0)
    net = BatchedQNetwork(3, 12, 4, 8, dueling=True)
    idx = torch.tensor([[[0, 5], [1, 7]], [[2, 11], [3, 4]], [[0, 1], [9, 10]]])
    dense = torch.zeros(3, 2, 12)
    dense.scatter_(2, idx, 1.0)
    assert torch.allclose(net(idx), net(dense), atol=1e-6)


def test_batched_network_groups_are_independent():
    torch.manual_seed(0)
    net = BatchedQNetwork(2, 5, 3, 8)
    x = torch.rand(2, 4, 5)
    y = net(x)
    x2 = x.clone()
    x2[1] += 1.0
    y2 = net(x2)
    assert torch.allclose(y[0], y2[0]) and not torch.allclose(y[1], y2[1])


def test_dueling_mean_advantage_is_removed():
    torch.manual_seed(0)
    net = QNetwork(4, 3, 8, dueling=True)
    x = torch.rand(5, 4)
    h = net.trunk(x)
    assert torch.allclose(net(x).mean(dim=1), net.value(h)[:, 0], atol=1e-6)


def test_masked_argmax_ignores_invalid():
    q = torch.tensor([[5.0, 1.0, 2.0]])
    assert masked_argmax(q, torch.tensor([[False, True, True]])).item() == 2


def test_padding_is_never_chosen():
    from core.model.params import ScenarioParams
    from core.model.scenario import generate_scenario

    s = generate_scenario(ScenarioParams(num_sensors=13, num_clusters=4), np.random.default_rng(0))  # 4,3,3,3
    chp = _chp(s, greedy=0.0)
    for _ in range(50):
        heads, greedy = chp.step()
        assert np.all(s.cluster[heads] == np.arange(4)) and np.all(s.cluster[greedy] == np.arange(4))


def test_chp_improves_heads_for_a_fixed_order(tiny_scenario):
    s = tiny_scenario
    chp = _chp(s)
    order = np.arange(s.num_clusters)
    chp.set_order(order)
    start = s.tour_length(s.central_nodes, order)
    best = start
    for _ in range(200):
        heads, greedy = chp.step()
        best = min(best, s.tour_length(greedy, order))
    assert chp.learn_steps > 100
    assert best < start


def test_all_action_rewards_agree_with_marginal_rewards(tiny_scenario):
    s = tiny_scenario
    chp = _chp(s)
    chp.set_order(np.array([2, 0, 5, 1, 4, 3]))
    state = np.array([[0, 1, 2, 0, 1, 2]])
    r_all = chp.all_action_rewards(state)  # (1, K, n_max)
    for j in range(3):
        action = np.full((1, s.num_clusters), j)
        assert np.allclose(r_all[0, :, j], chp.marginal_rewards(state, action)[0])


@pytest.mark.slow
def test_all_action_chp_reaches_the_exact_best_heads_for_an_order():
    """For a fixed order the best heads are a layered shortest path; the CHP must find that value."""
    from core.model.params import ScenarioParams
    from core.model.scenario import generate_scenario

    s = generate_scenario(
        ScenarioParams(num_sensors=80, num_clusters=8, cluster_spread_m=300.0), np.random.default_rng(3)
    )
    order = np.arange(8)
    d, mem, b = s.distance_matrix, s.members, s.base_index
    cost = d[b, mem[order[0]]]
    for c_prev, c in zip(order[:-1], order[1:]):
        cost = (cost[:, None] + d[np.ix_(mem[c_prev], mem[c])]).min(axis=0)
    exact = float((cost + d[mem[order[-1]], b]).min())
    chp = _chp(s)
    chp.set_order(order)
    best = np.inf
    for _ in range(250):
        _, greedy = chp.step()
        best = min(best, s.tour_length(greedy, order))
    assert best <= exact * 1.001


def test_state_dict_round_trip(tiny_scenario):
    """A CHP loaded with another's state (mid-phase, after learning) decides and learns exactly as it does."""
    s = tiny_scenario
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        a = _chp(s, greedy=0.5)
        torch.manual_seed(1)
        b = _chp(s, greedy=0.1)  # same architecture, other weights, schedule, order and state
    a.begin_phase(np.array([3, 1, 0, 5, 2, 4]))
    for _ in range(40):
        a.step(train=True)
    a.set_heads(a.heads_of(a.greedy()))
    b.load_state_dict(copy.deepcopy(a.state_dict()))
    b.epsilon.load_state_dict(a.epsilon.state_dict())
    b.rng.bit_generator.state = a.rng.bit_generator.state  # the game owns and saves the generator
    assert b._unit == a._unit and np.array_equal(b.order, a.order) and np.array_equal(b.state, a.state)
    for _ in range(20):
        for x, y in zip(a.step(train=True), b.step(train=True)):
            np.testing.assert_array_equal(x, y)
    assert a.last_loss == b.last_loss and a.learn_steps == b.learn_steps > 0


def test_epsilon_state_dict_round_trip():
    a = AnnealedEpsilon(0.9, 1.01, 5)
    a.restart(2)
    a.advance(7)
    b = AnnealedEpsilon(0.9, 1.2, 5)
    b.load_state_dict(a.state_dict())
    assert (b.value, b.growth) == (a.value, a.growth)
    a.advance(3)
    b.advance(3)
    assert b.value == a.value


def test_all_valid_learning_step_is_bitwise_the_masked_one():
    """Equal cluster sizes (every slot valid): the loss without the mask's gathers, the same bits."""
    rng = np.random.default_rng(5)
    k, size = 12, 6
    cluster = np.repeat(np.arange(k), size)
    pos = rng.uniform(0, 200, (k, 2))[cluster] * 10 + rng.normal(0, 30, (k * size, 2))
    s = Scenario(
        positions=pos,
        cluster=cluster,
        node_ids=np.arange(k * size),
        cluster_ids=np.arange(k),
        base_station=np.array([0.0, 0.0]),
        flight_height_m=100.0,
        name="equal-sizes",
    )
    chps = []
    for all_valid in (True, False):
        torch.manual_seed(0)
        chp = _chp(s, greedy=0.5)
        assert chp._all_valid
        chp._all_valid = all_valid
        for _ in range(40):
            chp.step(train=True)
        chps.append(chp)
    a, b = chps
    assert a.learn_steps == b.learn_steps > 0 and a.last_loss == b.last_loss
    for x, y in zip(a.online.parameters(), b.online.parameters()):
        assert torch.equal(x.detach().view(torch.int32), y.detach().view(torch.int32))
