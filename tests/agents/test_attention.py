"""The attention NOP: masks, any K, symmetries, weights files and exactly resumable pretraining."""

import itertools
from dataclasses import replace

import numpy as np
import pytest
import torch

from core.agents.attention import (
    AttentionPolicy,
    PolicyConfig,
    WeightsError,
    all_starts,
    load_policy,
    normalise,
    order_from_tour,
    points_for,
    policy_tour,
    save_policy,
    symmetries,
    tour_from_order,
    tour_lengths,
)
from core.training.pretrain import PretrainConfig, load_checkpoint, pretrain, sample_scenario


@pytest.fixture(scope="module")
def policy():
    torch.manual_seed(0)
    return AttentionPolicy().eval()


def _is_tour(t, n):
    return sorted(t.tolist()) == list(range(1, n))


def test_sampled_tours_never_revisit_and_masked_moves_have_zero_probability(policy):
    gen = torch.Generator().manual_seed(0)
    xy = torch.rand(6, 12, 2, generator=gen)
    enc = policy.encode(xy)
    with torch.no_grad():
        # A high temperature flattens the distribution, so a leak through the mask would show up.
        tours, logp = policy.rollout(enc, all_starts(6, 12), temperature=50.0, generator=gen)
        for row in tours.view(-1, 11):
            assert _is_tour(row, 12)
        assert torch.isfinite(logp).all()
        # The logits of the start and of every visited point are -inf at every step.
        visited = torch.zeros(6, 11, 12, dtype=torch.bool)
        visited[:, :, 0] = True
        for t in range(10):
            visited = visited.scatter(2, tours[:, :, t : t + 1], True)
            logits = policy.logits(enc, tours[:, :, t], visited)
            assert torch.isneginf(logits[visited]).all()
            assert torch.isfinite(logits[~visited]).all()


@pytest.mark.parametrize("n", [13, 30])  # cdist: direct distances up to 25 points, products above
@pytest.mark.parametrize("alphas", ["none", "positive", "mixed"])
def test_decoding_without_autograd_gives_the_numbers_of_the_differentiable_one(n, alphas):
    """Without autograd ``rollout`` decodes with ``_inference_logits`` (buffers, in-place steps, the mask as
    numbers) and ``encode`` writes the distance bias into one buffer: an optimisation only, so the tours
    and log-probabilities equal those of the differentiable path bit for bit, greedy, sampled (either way)
    and teacher-forced, with an adapter too. "mixed" alphas (zero, negative) take the masked fill after the
    product; coincident points give zero distances."""
    from core.agents.attention_nop import Adapter

    torch.manual_seed(1)
    policy = AttentionPolicy(PolicyConfig(distance_bias=alphas != "none")).eval()
    if alphas != "none":
        with torch.no_grad():
            policy.alpha_encoder.uniform_(-0.5, 1.5)
            policy.alpha_glimpse.uniform_(0.1, 2.0)
            policy.alpha_logit.fill_(0.7)
            if alphas == "mixed":
                policy.alpha_glimpse[::3] = -0.4
                policy.alpha_glimpse[1] = 0.0
                policy.alpha_logit.fill_(0.0)
    for param in policy.parameters():  # frozen as in the game: a mask needing a gradient takes another kernel
        param.requires_grad_(False)
    adapter = Adapter(policy.config.embed_dim)
    torch.nn.init.normal_(adapter.down.weight, std=0.1)
    gen = torch.Generator().manual_seed(2)
    xy = torch.rand(3, n, 2, generator=gen)
    xy[:, 5] = xy[:, 4]
    first = all_starts(3, n, 6)
    noise = torch.rand(3, first.shape[1], n - 2, generator=gen)

    enc = policy.encode(xy)
    with torch.no_grad():
        fast_enc = policy.encode(xy)
    for name in ("emb", "glimpse_k", "glimpse_v", "logit_k", "fixed_q"):
        assert torch.equal(getattr(fast_enc, name), getattr(enc, name).detach()), name
    enc = fast_enc

    def decode(grad: bool, **kw):
        with torch.set_grad_enabled(grad):
            tours, logp = policy.rollout(enc, first, generator=torch.Generator().manual_seed(3), **kw)
        return tours, logp.detach()

    greedy = decode(True, greedy=True)[0]
    for kw in (
        dict(greedy=True),
        dict(greedy=True, adapter=adapter),
        dict(temperature=2.0, noise=noise),
        dict(temperature=0.5, adapter=adapter),
        dict(actions=greedy, temperature=1.0),
    ):
        tours, logp = decode(True, **kw)
        fast_tours, fast_logp = decode(False, **kw)
        assert torch.equal(fast_tours, tours) and torch.equal(fast_logp, logp), kw


def test_tour_lengths_match_numpy():
    rng = np.random.default_rng(3)
    pts = rng.random((7, 2))
    tour = rng.permutation(np.arange(1, 7))
    seq = np.concatenate([[0], tour, [0]])
    expected = np.linalg.norm(pts[seq[1:]] - pts[seq[:-1]], axis=1).sum()
    got = tour_lengths(torch.as_tensor(pts)[None], torch.as_tensor(tour)[None, None])
    assert float(got) == pytest.approx(expected)


def test_normalise_keeps_aspect_ratio_and_symmetries_are_isometries():
    pts = np.array([[100.0, 50.0], [700.0, 50.0], [400.0, 250.0]])
    xy, scale = normalise(pts)
    assert scale == pytest.approx(1 / 600)
    assert xy.max() == pytest.approx(1.0) and xy.min() == pytest.approx(0.0)
    assert xy[2, 1] == pytest.approx(200 / 600)
    sym = symmetries(torch.as_tensor(xy)[None])
    assert sym.shape == (8, 3, 2)
    d0 = torch.cdist(sym[0], sym[0])
    for s in sym:
        assert torch.allclose(torch.cdist(s, s), d0)
        assert s.min() >= -1e-12 and s.max() <= 1 + 1e-12
    assert len({tuple(s.flatten().tolist()) for s in sym}) == 8


@pytest.mark.parametrize("k", [2, 3, 7, 50, 200])
@pytest.mark.parametrize("cycle", [False, True])
def test_any_k_gives_a_permutation_of_the_clusters(policy, k, cycle):
    rng = np.random.default_rng(k)
    sc, heads = sample_scenario(rng, k, cycle=cycle)
    pts = points_for(sc, heads)
    tour, length = policy_tour(policy, pts, augment=k <= 50)
    assert _is_tour(tour, len(pts))
    order = order_from_tour(tour, sc.has_base)
    assert sorted(order.tolist()) == list(range(k))
    if cycle:
        assert order[0] == 0
    assert length == pytest.approx(sc.tour_length(heads, order))
    assert np.array_equal(tour_from_order(order, sc.has_base), tour)


def test_multi_start_tour_is_never_shorter_than_the_brute_force_optimum(policy):
    rng = np.random.default_rng(5)
    pts = rng.random((7, 2))
    best = min(
        np.linalg.norm(np.diff(pts[[0, *p, 0]], axis=0), axis=1).sum()
        for p in itertools.permutations(range(1, 7))
    )
    _, length = policy_tour(policy, pts)
    assert length >= best - 1e-9


def test_weights_round_trip(tmp_path, policy):
    path = tmp_path / "w.pt"
    save_policy(policy, path, {"minutes": 1.5})
    loaded, meta = load_policy(path)
    assert meta == {"minutes": 1.5}
    pts = np.random.default_rng(0).random((15, 2))
    assert np.array_equal(policy_tour(policy, pts)[0], policy_tour(loaded, pts)[0])


def test_missing_or_corrupt_weights_give_one_line_errors(tmp_path, policy):
    with pytest.raises(WeightsError, match="cannot read") as e:
        load_policy(tmp_path / "nope.pt")
    assert "\n" not in str(e.value)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch file at all")
    with pytest.raises(WeightsError, match="not a readable") as e:
        load_policy(bad)
    assert "\n" not in str(e.value)
    good = tmp_path / "good.pt"
    save_policy(policy, good)
    trunc = tmp_path / "trunc.pt"
    trunc.write_bytes(good.read_bytes()[:5000])
    with pytest.raises(WeightsError) as e:
        load_policy(trunc)
    assert "\n" not in str(e.value)
    other = tmp_path / "other.pt"
    torch.save({"hello": 1}, other)
    with pytest.raises(WeightsError, match="not an attention policy"):
        load_policy(other)


def test_pretraining_resumes_exactly(tmp_path):
    config = PretrainConfig(min_clusters=5, max_clusters=8, rollouts_cost=400, validate_every_min=1e9)
    kw = dict(minutes=1e9, valid_ks=(5,), valid_per_k=1)
    straight = pretrain(tmp_path / "a.pt", config=config, max_steps=6, **kw)
    pretrain(tmp_path / "b.pt", config=config, max_steps=3, **kw)
    resumed = pretrain(tmp_path / "b.pt", resume=True, max_steps=6, **kw)
    assert straight.step == resumed.step == 6
    a = load_checkpoint(tmp_path / "a.pt.ckpt")["model"]
    b = load_checkpoint(tmp_path / "b.pt.ckpt")["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    # Training changed the weights at all.
    assert not all(torch.equal(a[k], v) for k, v in AttentionPolicy().state_dict().items())


def test_a_resumed_run_can_lower_the_learning_rate(tmp_path):
    config = PretrainConfig(min_clusters=5, max_clusters=8, rollouts_cost=400, validate_every_min=1e9)
    kw = dict(minutes=1e9, valid_ks=(5,), valid_per_k=1)
    pretrain(tmp_path / "b.pt", config=config, max_steps=2, **kw)
    pretrain(tmp_path / "b.pt", resume=True, max_steps=3, learning_rate=5e-5, **kw)
    doc = load_checkpoint(tmp_path / "b.pt.ckpt")
    assert doc["config"]["learning_rate"] == 5e-5
    assert all(g["lr"] == 5e-5 for g in doc["optimizer"]["param_groups"])
    # Without it the checkpoint's rate carries on.
    pretrain(tmp_path / "b.pt", resume=True, max_steps=4, **kw)
    assert load_checkpoint(tmp_path / "b.pt.ckpt")["config"]["learning_rate"] == 5e-5


def test_a_new_run_can_start_from_a_weights_file(tmp_path):
    config = PretrainConfig(min_clusters=5, max_clusters=8, rollouts_cost=400, validate_every_min=1e9)
    kw = dict(minutes=1e9, valid_ks=(5,), valid_per_k=1)
    pretrain(tmp_path / "a.pt", config=config, max_steps=3, command="first", **kw)
    # A weights file of the policy after those 3 steps (as a validation would have written it).
    ckpt = load_checkpoint(tmp_path / "a.pt.ckpt")
    trained = AttentionPolicy(PolicyConfig(**ckpt["policy_config"]))
    trained.load_state_dict(ckpt["model"])
    weights = tmp_path / "w.pt"
    save_policy(trained, weights, {"minutes": ckpt["state"]["minutes"], "step": 3, "commands": ["first"]})
    # No step to take: the new run's checkpoint holds exactly the weights it started from.
    again = pretrain(tmp_path / "b.pt", config=config, max_steps=3, init=weights, command="b", **kw)
    assert again.step == 3 and again.minutes == ckpt["state"]["minutes"]
    b = load_checkpoint(tmp_path / "b.pt.ckpt")
    assert all(torch.equal(v, b["model"][k]) for k, v in trained.state_dict().items())
    assert b["meta"]["commands"] == ["first", "b"]
    # It trains on from there, counting steps on from the file's.
    on = pretrain(tmp_path / "c.pt", config=replace(config, seed=1), max_steps=5, init=weights, **kw)
    assert on.step == 5
    c = load_checkpoint(tmp_path / "c.pt.ckpt")["model"]
    assert not all(torch.equal(v, c[k]) for k, v in trained.state_dict().items())


def test_init_from_a_missing_or_corrupt_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not torch")
    with pytest.raises(WeightsError) as e:
        pretrain(tmp_path / "b.pt", minutes=1, init=bad, valid_ks=(5,), valid_per_k=1)
    assert "\n" not in str(e.value)
