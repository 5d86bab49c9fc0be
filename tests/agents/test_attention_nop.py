"""The attention NOP in the game: fine-tuning, zero-shot, gf-attention games, checkpoints, weights errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.agents import attention_nop
from core.agents.attention import AttentionPolicy, load_policy, save_policy
from core.agents.attention_nop import AttentionNOP, pretrained_policy, zero_shot
from core.agents.schedule import AnnealedEpsilon
from core.cli import main
from core.game.events import SetAgentParam, SetLearningRate
from core.game.game import StackelbergGame
from core.game.lookahead import ReplyLookahead
from core.model.params import AgentParams, GameParams, ScenarioParams
from core.model.scenario import Scenario, generate_scenario
from core.routing.localsearch import best_heads
from core.runs.checkpoint import game_state, load_checkpoint, restore_game, save_checkpoint
from core.solve import solve


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def weights(tmp_path, monkeypatch):
    """An untrained (seeded) policy as the game's weights: fast, and fine-tuning has much to learn."""
    torch.manual_seed(0)
    path = tmp_path / "policy.pt"
    save_policy(AttentionPolicy(), path)
    monkeypatch.setenv(attention_nop.WEIGHTS_ENV, str(path))
    monkeypatch.setattr(attention_nop, "_POLICIES", {})
    return path


def scenario(k=10, seed=4):
    return generate_scenario(ScenarioParams(num_sensors=4 * k, num_clusters=k), np.random.default_rng(seed))


def tiny_params(**kw):
    return GameParams(nop_epochs=480, rounds=3, chp_max_epochs=40, chp_patience=5, tolerance=0.01, **kw)


def test_fine_tuning_lowers_the_tour_length(weights):
    s = scenario(12)
    nop = AttentionNOP(s, AgentParams(learning_rate=3e-3), AnnealedEpsilon(0.9, 1.0, 1), None)
    heads = s.central_nodes
    nop.begin_phase(heads)

    def mean_sampled_length():
        orders = nop.run_episodes(nop.batch_tours)
        assert all(sorted(o.tolist()) == list(range(12)) for o in orders)
        return np.mean([s.tour_length(heads, o) for o in orders])

    before = mean_sampled_length()
    for _ in range(30):
        mean_sampled_length()
    after = mean_sampled_length()
    assert after < 0.9 * before
    # The pretrained weights themselves are frozen: only the instance layer learnt.
    fresh, _ = load_policy(weights)
    assert all(
        torch.equal(a, b) for a, b in zip(fresh.state_dict().values(), nop.policy.state_dict().values())
    )


def test_temperature_follows_epsilon():
    assert attention_nop.temperature_for(0.9) == pytest.approx(1.0)
    assert attention_nop.temperature_for(0.95) == pytest.approx(0.5)
    assert attention_nop.temperature_for(1.0) == attention_nop.MIN_TEMPERATURE


def test_zero_shot_is_a_fixed_point_of_the_exact_sinks(weights):
    s = scenario(9)
    heads, order, length, rounds = zero_shot(s)
    assert sorted(order.tolist()) == list(range(9)) and rounds >= 1
    assert length == pytest.approx(s.tour_length(heads, order))
    assert s.tour_length(best_heads(s, order), order) == pytest.approx(length)
    res = solve(s, "attention")
    assert res.tour_length == pytest.approx(length)


@pytest.mark.parametrize("local_search", [True, False])
def test_gf_attention_game_plays_and_keeps_its_start(weights, local_search):
    s = scenario(10)
    g = StackelbergGame(s, "gf-attention", 1, game=tiny_params(local_search=local_search))
    start = g.best_length
    res = g.run()
    assert g.done and res.nop_epochs >= 480 and res.chp_epochs > 0
    assert res.tour_length <= start
    assert sorted(res.order.tolist()) == list(range(10))
    assert res.tour_length == pytest.approx(s.tour_length(res.heads, res.order))
    if local_search:
        assert start == pytest.approx(zero_shot(s)[2])


def test_gf_attention_commands(weights):
    g = StackelbergGame(scenario(8), "gf-attention", 0, game=tiny_params())
    g.post(SetLearningRate("NOP", 0.02))
    g.post(SetAgentParam("NOP", "gamma", 0.5))
    g.step()
    assert g.nop.optimizer.param_groups[0]["lr"] == 0.02 and g.nop.params.learning_rate == 0.02
    assert g.snapshot().learning_rate_nop == 0.02
    assert "attention NOP has no 'gamma'" in (g.notice or "")


def test_gf_attention_checkpoint_continues_exactly(weights, tmp_path):
    game = StackelbergGame(scenario(8), "gf-attention", 2, game=tiny_params())
    while not (game.phase == "NOP" and game.nop.learn_steps >= 2):
        assert game.step()
    path = tmp_path / "ck.pt"
    save_checkpoint(path, game_state(game))
    a = game.run(max_epochs=6)
    restored = restore_game(load_checkpoint(path))
    b = restored.run(max_epochs=6)
    assert a.epochs == b.epochs
    assert a.tour_length == b.tour_length
    np.testing.assert_array_equal(a.order, b.order)
    ha, hb = a.history.as_dict(), b.history.as_dict()
    np.testing.assert_array_equal(ha["tour_length"], hb["tour_length"])
    sa, sb = game.nop.state_dict(), restored.nop.state_dict()
    assert all(torch.equal(sa["adapter"][k], sb["adapter"][k]) for k in sa["adapter"])


@pytest.mark.parametrize("algo", ["attention", "gf-attention"])
def test_missing_or_corrupt_weights_are_one_line_cli_errors(tmp_path, monkeypatch, capsys, algo):
    monkeypatch.setattr(attention_nop, "_POLICIES", {})
    monkeypatch.setenv(attention_nop.WEIGHTS_ENV, str(tmp_path / "none.pt"))
    assert main(["solve", "paper", "--algo", algo, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "none.pt" in err and "cannot read" in err and len(err.splitlines()) == 1
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x80\x02garbage")
    monkeypatch.setenv(attention_nop.WEIGHTS_ENV, str(bad))
    assert main(["solve", "paper", "--algo", algo, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.pt" in err and len(err.splitlines()) == 1


@pytest.mark.slow
def test_shipped_weights_reach_their_stated_gap(monkeypatch):
    """The weights in assets/ load and reach the validation gap their metadata states, on the shipped set."""
    from core.training.pretrain import ValidationSet, validation_gaps

    monkeypatch.delenv(attention_nop.WEIGHTS_ENV, raising=False)
    path = attention_nop.DEFAULT_WEIGHTS
    valid_path = path.with_suffix(".valid.npz")
    if not path.exists() or not valid_path.exists():
        pytest.fail(f"shipped weights {path} or their validation set {valid_path} missing")
    _, meta = load_policy(path)
    gaps = validation_gaps(pretrained_policy(path), ValidationSet.load(valid_path))
    assert float(gaps.mean()) == pytest.approx(meta["validation_gap_pct"], abs=0.01)


def test_replies_are_the_fine_tuned_policys_greedy_tours(weights):
    """Each reply is the greedy tour of the policy with its instance layer, from every first move (K <= 5),
    or from the ``REPLY_STARTS`` points nearest the base (a valid visiting order either way)."""
    from core.agents.attention import order_from_tour, points_for, policy_tour

    s = scenario(4)
    nop = AttentionNOP(s, AgentParams(learning_rate=3e-3), AnnealedEpsilon(0.9, 1.0, 1), None)
    nop.begin_phase(s.central_nodes)
    for _ in range(3):
        nop.run_episodes()  # the instance layer is no longer zero
    assert any(float(p.detach().abs().sum()) > 0 for p in nop.adapter.down.parameters())
    rng = np.random.default_rng(0)
    sets = np.stack([[rng.choice(m) for m in s.members] for _ in range(5)])
    for heads, order in zip(sets, nop.replies(sets)):
        tour, _ = policy_tour(nop.policy, points_for(s, heads), augment=False, adapter=nop.adapter)
        np.testing.assert_array_equal(order, order_from_tour(tour, True))

    big = scenario(12)
    nop = AttentionNOP(big, AgentParams(), AnnealedEpsilon(0.9, 1.0, 1), None)
    sets = np.stack([[rng.choice(m) for m in big.members] for _ in range(3)])
    for heads, order in zip(sets, nop.replies(sets)):
        assert sorted(order.tolist()) == list(range(12))
        gaps = np.linalg.norm(big.positions[heads] - big.base_station, axis=1)
        assert order[0] in np.argsort(gaps)[: attention_nop.REPLY_STARTS]


def test_ranked_moves_are_each_choosers_best_other_candidates():
    from core.model.params import UavParams
    from core.routing.objective import RouteObjective

    s = scenario(8, seed=2)
    params = GameParams(radio_range_m=500.0)
    mask = RouteObjective(s, UavParams(), params).mask
    assert not mask.all()
    g = StackelbergGame(s, "gf-attention", 0, game=tiny_params(local_search=False, radio_range_m=500.0))
    chp, heads = g.chp, g.heads
    moves = chp.ranked_moves(heads, 2, 9)
    assert 0 < len(moves) <= 9
    per_cluster = {}
    for cluster, node in moves:
        assert node in s.members[cluster] and node != heads[cluster] and mask[node]
        per_cluster[cluster] = per_cluster.get(cluster, 0) + 1
    assert max(per_cluster.values()) <= 2
    # best first: by the Q advantage over the chooser's present sink
    with torch.no_grad():
        q = chp.online(chp._encode(chp.local_index(heads)[None]))[:, 0].numpy()
    pos = {int(n): j for i in range(s.num_clusters) for j, n in enumerate(chp.member_idx[i])}
    state = chp.local_index(heads)
    adv = [q[c, pos[n]] - q[c, state[c]] for c, n in moves]
    assert adv == sorted(adv, reverse=True)


def test_the_learners_look_ahead_escapes_the_alternating_equilibrium(monkeypatch):
    """With the shipped policy the look-ahead never worsens a CHP phase's answer, improves some, and the
    learners alone end shorter than without it (scenario seed 3: 10,538 m against 10,556 m, both from the
    zero-shot plan; 11,044 m when the learners alone started from the central sinks)."""
    monkeypatch.delenv(attention_nop.WEIGHTS_ENV, raising=False)
    s = scenario(10, seed=3)
    seen = []
    original = ReplyLookahead.propose

    def record(lookahead, objective, chp, nop, phase_best):
        reply = original(lookahead, objective, chp, nop, phase_best)
        after = phase_best[0] if reply is None else objective.cost(*reply)
        seen.append((games[-1].round, phase_best[0], after, reply is not None))
        return reply

    monkeypatch.setattr(ReplyLookahead, "propose", record)
    params = tiny_params(local_search=False, reply_lookahead=4)
    games = [StackelbergGame(s, "gf-attention", 1, game=params)]
    ahead = games[-1].run()
    assert {r for r, *_ in seen} == {0, 1, 2}  # every CHP phase looks ahead, up to 4 steps each
    assert all(sum(r == x for x, *_ in seen) <= 4 for r in range(3))
    assert all((after < before) == found and after <= before for _, before, after, found in seen)
    assert any(found for *_, found in seen)
    seen.clear()
    games.append(StackelbergGame(s, "gf-attention", 1, game=tiny_params(local_search=False)))
    alone = games[-1].run()
    assert seen == []  # reply_lookahead 0: off
    assert ahead.tour_length < alone.tour_length - 10.0
    # with local search the local search's own look-ahead plays instead
    games.append(StackelbergGame(s, "gf-attention", 1, game=tiny_params(reply_lookahead=4)))
    games[-1].run(max_epochs=60)
    assert seen == []


@pytest.mark.slow
def test_a_pause_stops_the_look_ahead_between_its_steps_and_a_checkpoint_resumes_it(tmp_path):
    """Each look-ahead step is a call of ``step`` with no epoch of its own: a Pause posted when the look-ahead
    starts holds it at step 0, and a game saved between two of its steps continues exactly."""
    from core.game.events import Pause, Resume

    s = scenario(10, seed=3)
    params = tiny_params(local_search=False, reply_lookahead=4)
    plain = StackelbergGame(s, "gf-attention", 1, game=params).run()

    game = StackelbergGame(s, "gf-attention", 1, game=params)
    posted = []

    def pause_at_look_ahead(snap):
        if isinstance(game.lookahead, ReplyLookahead) and game.lookahead.steps == 0 and not posted:
            posted.append(snap.epoch)
            game.post(Pause())

    game.subscribe(pause_at_look_ahead)
    game.run(time_limit_s=1.0)
    assert (
        game.paused
        and game.phase == "CHP"
        and isinstance(game.lookahead, ReplyLookahead)
        and game.lookahead.steps == 0
    )
    assert game.epoch == posted[0] == game.chp_epochs
    game.post(Resume())
    assert game.run().tour_length == plain.tour_length

    game = StackelbergGame(s, "gf-attention", 1, game=params)
    while not (isinstance(game.lookahead, ReplyLookahead) and game.lookahead.steps >= 1):
        assert game.step()
    path = tmp_path / "ck.pt"
    save_checkpoint(path, game_state(game))
    a = game.run()
    b = restore_game(load_checkpoint(path)).run()
    assert a.tour_length == b.tour_length == plain.tour_length and a.epochs == b.epochs
    np.testing.assert_array_equal(a.heads, b.heads)


@pytest.mark.parametrize("k", [2, 7, 200])
@pytest.mark.parametrize("cycle", [False, True])
def test_replies_are_visiting_orders_for_any_k(weights, k, cycle):
    from core.training.pretrain import sample_scenario

    rng = np.random.default_rng(k)
    sc, heads = sample_scenario(rng, k, cycle=cycle)
    nop = AttentionNOP(sc, AgentParams(), AnnealedEpsilon(0.9, 1.0, 1), None)
    other = np.array([rng.choice(m) for m in sc.members])
    for order in nop.replies(np.stack([heads, other])):
        assert sorted(order.tolist()) == list(range(k))
        if cycle:
            assert order[0] == 0


@pytest.mark.parametrize("cycle", [False, True])
@pytest.mark.parametrize("local_search", [False, True])
def test_gf_attention_plays_two_clusters(weights, cycle, local_search):
    """A 2-cluster cycle has one tour: the fine-tuning has nothing to learn and must not fail on it."""
    from core.algorithms import algorithm
    from core.training.pretrain import sample_scenario

    sc, _ = sample_scenario(np.random.default_rng(2), 2, cycle=cycle)
    params = algorithm("gf-attention").game_params(local_search=local_search, nop_epochs=100, rounds=2)
    res = StackelbergGame(sc, "gf-attention", 0, game=params).run()
    assert sorted(res.order.tolist()) == [0, 1] and res.nop_epochs >= 100
    assert res.tour_length == pytest.approx(sc.tour_length(res.heads, res.order))


def test_large_instances_get_the_large_weights_unless_a_file_is_named(monkeypatch, tmp_path):
    monkeypatch.delenv(attention_nop.WEIGHTS_ENV, raising=False)
    large = tmp_path / "large.pt"
    monkeypatch.setattr(attention_nop, "LARGE_WEIGHTS", large)
    at = attention_nop.LARGE_FROM_CLUSTERS
    assert attention_nop.weights_path(at) == attention_nop.DEFAULT_WEIGHTS  # no large file: the default
    large.write_bytes(b"")
    assert attention_nop.weights_path(at) == large
    assert attention_nop.weights_path(at - 1) == attention_nop.weights_path() == attention_nop.DEFAULT_WEIGHTS
    monkeypatch.setenv(attention_nop.WEIGHTS_ENV, str(tmp_path / "mine.pt"))
    assert attention_nop.weights_path(at) == attention_nop.weights_path(5) == tmp_path / "mine.pt"


@pytest.mark.slow
def test_shipped_large_weights_reach_their_stated_gap(monkeypatch):
    """The large-instance weights load and reach the validation gap their metadata states, on their set."""
    from core.training.pretrain import ValidationSet, validation_gaps

    path = attention_nop.LARGE_WEIGHTS
    valid_path = path.with_suffix(".valid.npz")
    if not path.exists() or not valid_path.exists():
        pytest.fail(f"shipped weights {path} or their validation set {valid_path} missing")
    policy, meta = load_policy(path)
    assert policy.config.distance_bias
    gaps = validation_gaps(policy, ValidationSet.load(valid_path), meta["config"]["validation_starts"])
    assert float(gaps.mean()) == pytest.approx(meta["validation_gap_pct"], abs=0.01)


def test_a_game_at_100_clusters_plays_the_large_policy(monkeypatch):
    """The NOP, the zero-shot plan and the game's first route all pick their weights by the cluster count."""
    from core.agents.attention_nop import LARGE_FROM_CLUSTERS, LARGE_WEIGHTS

    monkeypatch.delenv(attention_nop.WEIGHTS_ENV, raising=False)
    if not LARGE_WEIGHTS.exists():
        pytest.fail(f"shipped weights {LARGE_WEIGHTS} missing")
    rng = np.random.default_rng(0)
    k = LARGE_FROM_CLUSTERS
    s = Scenario(
        positions=np.repeat(rng.uniform(0, 30_000, (k, 2)), 3, axis=0) + rng.normal(0, 50, (3 * k, 2)),
        cluster=np.repeat(np.arange(k), 3),
        node_ids=np.arange(3 * k),
        cluster_ids=np.arange(k),
        base_station=np.array([0.0, 0.0]),
        flight_height_m=100.0,
    )
    nop = AttentionNOP(s, AgentParams(learning_rate=3e-3), AnnealedEpsilon(0.9, 1.0, 1), None)
    assert nop.policy.config.distance_bias
    assert not AttentionNOP(
        scenario(4), AgentParams(), AnnealedEpsilon(0.9, 1.0, 1), None
    ).policy.config.distance_bias
    _, order, _, _ = zero_shot(s, max_rounds=1)
    assert sorted(order) == list(range(k))


def test_the_zero_shot_plan_alternates_two_rounds_from_100_clusters_on(monkeypatch):
    seen = []
    real = attention_nop.zero_shot

    def spy(scenario, **kw):
        seen.append(kw["max_rounds"])
        return real(scenario, **kw)

    monkeypatch.setattr(attention_nop, "zero_shot", spy)
    solve(scenario(4), "attention")
    assert seen == [attention_nop.ZERO_SHOT_ROUNDS]
    assert attention_nop.zero_shot_rounds(attention_nop.LARGE_FROM_CLUSTERS) == 2
    assert attention_nop.zero_shot_rounds(attention_nop.LARGE_FROM_CLUSTERS - 1) == 20


@pytest.mark.parametrize("local_search", [False, True])
def test_both_modes_start_from_the_zero_shot_plan_and_never_end_above_it(local_search):
    """The learners alone (no local search) start where zero-shot ends, as the default game does, so what
    their learning adds is what they find beyond it."""
    s = scenario(10, seed=3)
    game = StackelbergGame(s, "gf-attention", 1, game=tiny_params(local_search=local_search))
    heads, order, length, _ = zero_shot(s, heads=s.central_nodes, candidates=game.objective.mask)
    assert game.best_length == length
    np.testing.assert_array_equal(game.best_heads, heads)
    np.testing.assert_array_equal(game.best_order, order)
    np.testing.assert_array_equal(game.order, order)
    assert game.run().tour_length <= length
