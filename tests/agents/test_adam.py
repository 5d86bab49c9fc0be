"""The CHP's Adam: bitwise PyTorch's foreach Adam, with the square roots of zero moments taken cheaply."""

import pytest
import torch

from core.agents.networks import Adam


def _params(seed: int) -> list[torch.nn.Parameter]:
    g = torch.Generator().manual_seed(seed)
    return [torch.nn.Parameter(torch.randn(shape, generator=g)) for shape in ((40, 30, 8), (40, 1, 8), (7,))]


def _grads(params, step: int, scale: float) -> None:
    """Sparse gradients: the same 60 % never touched (zero moments), 10 % tiny (moments below the floor)."""
    masks = torch.Generator().manual_seed(99)
    g = torch.Generator().manual_seed(1000 + step)
    for p in params:
        grad = torch.randn(p.shape, generator=g) * scale
        u = torch.rand(p.shape, generator=masks)
        grad[u < 0.6] = 0.0
        tiny = (u >= 0.6) & (u < 0.7)
        grad[tiny] = torch.randn(int(tiny.sum()), generator=g) * 1e-17
        p.grad = grad


@pytest.mark.parametrize("lr, betas, scale", [(1e-3, (0.9, 0.999), 1e-3), (3e-3, (0.8, 0.99), 1.0)])
def test_steps_are_bitwise_torch_adam(lr, betas, scale):
    ours, theirs = _params(0), _params(0)
    opt = Adam(ours, lr=lr, betas=betas)
    ref = torch.optim.Adam(theirs, lr=lr, betas=betas, foreach=True)
    for step in range(30):
        for params, o in ((ours, opt), (theirs, ref)):
            o.zero_grad(set_to_none=True)
            _grads(params, step, scale)
            o.step()
        for a, b in zip(ours, theirs):
            assert torch.equal(a.detach().view(torch.int32), b.detach().view(torch.int32))
    floor = opt._floor(opt.param_groups[0])
    assert floor is not None  # the cheap path ran, and on moments below its floor
    v = opt.state[ours[0]]["exp_avg_sq"]
    assert ((v > 0) & (v < floor)).any() and (v == 0).any()
    for key in ("exp_avg", "exp_avg_sq", "step"):
        for a, b in zip(ours, theirs):
            assert torch.equal(opt.state[a][key], ref.state[b][key])
    # the state dict is PyTorch's: one optimiser resumes the other's
    resumed = Adam(_params(0), lr=lr, betas=betas)
    resumed.load_state_dict(ref.state_dict())
    assert resumed.state_dict()["param_groups"][0]["lr"] == lr


def test_other_configurations_run_torch_step():
    params = _params(1)
    opt = Adam(params, lr=1e-3, amsgrad=True)
    assert opt._floor(opt.param_groups[0]) is None
    _grads(params, 0, 1.0)
    opt.step()
    assert "max_exp_avg_sq" in opt.state[params[0]]
