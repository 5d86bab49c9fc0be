"""The size-general options: the distance-biased attention, capped starts, strips and the K curriculum."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from core.agents.attention import AttentionPolicy, load_policy, policy_tour, save_policy
from core.training.pretrain import PretrainConfig, load_checkpoint, pretrain, sample_scenario


@pytest.fixture(scope="module")
def plain():
    torch.manual_seed(0)
    return AttentionPolicy().eval()


def _biased(plain: AttentionPolicy) -> AttentionPolicy:
    grown = AttentionPolicy(replace(plain.config, distance_bias=True))
    missing, unexpected = grown.load_state_dict(plain.state_dict(), strict=False)
    assert sorted(missing) == ["alpha_encoder", "alpha_glimpse", "alpha_logit"] and not unexpected
    return grown.eval()


def test_with_its_alphas_at_zero_the_biased_policy_is_the_plain_one(plain):
    pts = np.random.default_rng(0).random((31, 2))
    grown = _biased(plain)
    tour, length = policy_tour(plain, pts)
    tour2, length2 = policy_tour(grown, pts)
    assert np.array_equal(tour, tour2) and length == pytest.approx(length2, rel=1e-6)


def test_the_bias_narrows_the_pointer_to_near_points(plain):
    grown = _biased(plain)
    with torch.no_grad():  # no learnt preference left, only the bias: the greedy tour is nearest-neighbour
        grown.project_out.weight.zero_()
        grown.alpha_logit.fill_(0.2)
    pts = np.random.default_rng(1).random((25, 2))
    tour, _ = policy_tour(grown, pts, augment=False, max_starts=1)
    seq = [0, *tour.tolist()]
    left = set(range(1, 25)) - {seq[1]}
    for a, b in zip(seq[1:], seq[2:]):
        nearest = min(left, key=lambda j: np.linalg.norm(pts[j] - pts[a]))
        assert b == nearest
        left.remove(b)


def test_biased_weights_round_trip(tmp_path, plain):
    grown = _biased(plain)
    with torch.no_grad():
        grown.alpha_encoder.fill_(0.5)
    save_policy(grown, tmp_path / "w.pt")
    back, _ = load_policy(tmp_path / "w.pt")
    assert back.config.distance_bias and torch.equal(back.alpha_encoder, grown.alpha_encoder)
    pts = np.random.default_rng(2).random((15, 2))
    assert np.array_equal(policy_tour(back, pts)[0], policy_tour(grown, pts)[0])


def test_capped_starts_decode_fewer_tours_and_stay_tours(plain):
    pts = np.random.default_rng(3).random((41, 2))
    tour, length = policy_tour(plain, pts, max_starts=4)
    assert sorted(tour.tolist()) == list(range(1, 41))
    assert length >= policy_tour(plain, pts)[1] - 1e-9  # all 40 starts include those 4


def test_strips_reach_the_aspect_asked_for():
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(40):
        sc, _ = sample_scenario(rng, 20, min_aspect=0.01)
        span = sc.positions.max(axis=0) - sc.positions.min(axis=0)
        ratios.append(span.min() / span.max())
    assert min(ratios) < 0.05 and max(ratios) > 0.3


def test_the_curriculum_raises_the_largest_k_from_its_origin():
    c = PretrainConfig(min_clusters=10, max_clusters=500, curriculum_from=100, curriculum_steps=400)
    assert c.k_range(0) == (10, 100)
    assert c.k_range(200) == (10, 300)
    assert c.k_range(400) == c.k_range(10_000) == (10, 500)
    shifted = replace(c, curriculum_origin=1000)
    assert shifted.k_range(1000) == (10, 100) and shifted.k_range(1200) == (10, 300)
    with pytest.raises(ValueError, match="min_aspect"):
        PretrainConfig(min_aspect=1.5)


def test_a_biased_run_from_plain_weights_starts_as_them_and_learns_its_alphas(tmp_path, plain):
    weights = tmp_path / "plain.pt"
    save_policy(plain, weights, {"minutes": 1.0, "step": 40})
    config = PretrainConfig(
        min_clusters=5,
        max_clusters=12,
        rollouts_cost=400,
        validate_every_min=1e9,
        curriculum_from=6,
        curriculum_steps=10,
        min_aspect=0.05,
    )
    kw = dict(minutes=1e9, valid_ks=(5,), valid_per_k=1, init=weights, distance_bias=True)
    pretrain(tmp_path / "a.pt", config=config, max_steps=40, **kw)  # no step: the file's weights as they are
    doc = load_checkpoint(tmp_path / "a.pt.ckpt")
    assert doc["policy_config"]["distance_bias"] and doc["config"]["curriculum_origin"] == 40
    assert float(doc["model"]["alpha_logit"]) == 0.0
    pretrain(tmp_path / "b.pt", config=config, max_steps=43, **kw)
    model = load_checkpoint(tmp_path / "b.pt.ckpt")["model"]
    assert float(model["alpha_logit"]) != 0.0 and bool(model["alpha_encoder"].abs().sum() > 0)


def test_the_alphas_learn_at_their_own_multiple_of_the_learning_rate(plain):
    from core.training.pretrain import ALPHA_LR_SCALE, adam

    groups = adam(_biased(plain), 1e-4).param_groups
    assert [g["lr"] for g in groups] == [1e-4, pytest.approx(1e-4 * ALPHA_LR_SCALE)]
    assert sum(p.numel() for p in groups[1]["params"]) == 3 * 8 + 8 + 1
    assert len(adam(plain, 1e-4).param_groups) == 1


def test_the_greedy_multi_start_tries_every_first_move_up_to_100_then_keeps_the_cost():
    from core.agents.attention import greedy_starts

    assert greedy_starts(21) is None and greedy_starts(101) is None
    assert greedy_starts(201) == 25 and greedy_starts(501) == 16
    for n in (150, 201, 251):  # above 16 starts (N > 253) the floor takes over
        assert greedy_starts(n) * n**2 <= 1.05 * 100 * 101**2
