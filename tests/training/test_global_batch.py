"""One global batch for any number of ranks: the ranks' slices are the whole batch's rows, drawn alike, and
the rollout's noise samples a slice exactly as the whole batch."""

import numpy as np
import pytest
import torch

from core.agents.attention import AttentionPolicy, all_starts, inverse_cdf_sample
from core.training.distributed import Distributed
from core.training.pretrain import PretrainConfig, draw_batch


def _generators(seed: int = 0):
    return np.random.default_rng(seed), torch.Generator().manual_seed(seed)


@pytest.mark.parametrize("world", [2, 3])
def test_the_ranks_slices_are_the_rows_of_the_whole_batch(world):
    config = PretrainConfig(min_clusters=5, max_clusters=9, rollouts_cost=300).for_ranks(world)
    for _ in range(4):  # several steps: the generators stay in step
        whole_rng, whole_gen = _generators()
        whole = draw_batch(whole_rng, whole_gen, config)
        parts = []
        for rank in range(world):
            rng, gen = _generators()
            parts.append(draw_batch(rng, gen, config, rank, world))
            # Every rank drew the whole batch's random choices: its generators end where one process's do.
            assert rng.bit_generator.state == whole_rng.bit_generator.state
            assert torch.equal(gen.get_state(), whole_gen.get_state())
        assert whole.size % world == 0 and all(p.size == whole.size and p.k == whole.k for p in parts)
        for name in ("xy", "first", "noise"):
            torch.testing.assert_close(torch.cat([getattr(p, name) for p in parts]), getattr(whole, name))
        n = whole.xy.shape[1]
        assert whole.noise.shape == (whole.size, whole.first.shape[1], n - 2)


def test_batch_size_is_rounded_up_to_the_ranks():
    config = PretrainConfig(rollouts_cost=400, min_clusters=5, max_clusters=8)
    assert config.batch_shape(7) == (8, 7)  # round(400 / 49) = 8
    assert config.batch_shape(6) == (11, 6)
    two = config.for_ranks(2)
    assert two.batch_multiple == 2 and two.batch_shape(6) == (12, 6) and two.batch_shape(7) == (8, 7)
    assert two.for_ranks(2) is two and two.for_ranks(1) is two  # a 2-rank checkpoint keeps its batches
    assert two.for_ranks(3).batch_multiple == 6
    with pytest.raises(ValueError, match="batch_multiple"):
        PretrainConfig(batch_multiple=0)


def test_noise_samples_a_slice_of_the_batch_as_the_whole_batch():
    torch.manual_seed(0)
    policy = AttentionPolicy()
    gen = torch.Generator().manual_seed(1)
    xy = torch.rand(6, 10, 2, generator=gen)
    noise = torch.rand(6, 9, 8, generator=gen)
    with torch.no_grad():
        tours, logp = policy.rollout(policy.encode(xy), all_starts(6, 10), noise=noise, temperature=3.0)
        part, part_logp = policy.rollout(
            policy.encode(xy[4:]), all_starts(2, 10), noise=noise[4:], temperature=3.0
        )
    torch.testing.assert_close(part, tours[4:], rtol=0, atol=0)
    torch.testing.assert_close(part_logp, logp[4:])
    for row in tours.view(-1, 9):
        assert sorted(row.tolist()) == list(range(1, 10))
    assert torch.isfinite(logp).all()
    with pytest.raises(ValueError, match="noise must have shape"):
        policy.rollout(policy.encode(xy), all_starts(6, 10), noise=noise[:, :, :3])


def test_inverse_cdf_sampling_never_draws_a_zero_and_follows_the_probabilities():
    probs = torch.tensor([0.0, 0.2, 0.0, 0.5, 0.3, 0.0])
    edges = torch.tensor([0.0, 1e-9, 0.2, 0.2 + 1e-7, 0.7, 1 - 2**-24])
    picks = inverse_cdf_sample(probs.expand(len(edges), -1), edges)
    assert picks.tolist() == [1, 1, 3, 3, 4, 4]
    u = torch.rand(200_000, generator=torch.Generator().manual_seed(0))
    freq = torch.bincount(inverse_cdf_sample(probs.expand(len(u), -1), u), minlength=6) / len(u)
    torch.testing.assert_close(freq, probs, rtol=0, atol=5e-3)


def test_the_environment_without_torchrun_is_one_process():
    d = Distributed.from_environment("cpu", env={})
    assert (d.rank, d.world_size, d.is_main, d.device.type) == (0, 1, True, "cpu")
    assert Distributed.from_environment("cpu", env={"WORLD_SIZE": "1", "RANK": "0"}).world_size == 1
    with pytest.raises(ValueError, match="MASTER_ADDR"):
        Distributed.from_environment("cpu", env={"WORLD_SIZE": "2", "RANK": "1", "LOCAL_RANK": "1"})
    with pytest.raises(ValueError, match="do not fit"):
        Distributed.from_environment("cpu", env={"WORLD_SIZE": "2", "RANK": "2"})
    with pytest.raises(ValueError, match="WORLD_SIZE must be an integer"):
        Distributed.from_environment("cpu", env={"WORLD_SIZE": "two"})
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            Distributed.from_environment("cuda", env={})
