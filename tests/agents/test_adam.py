"""The learners' Adam: bitwise PyTorch's (multi-tensor, with the cheap roots of zero moments, and
single-tensor), its state dicts read by either optimiser, and no ``torch._dynamo`` import."""

import subprocess
import sys
from pathlib import Path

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
@pytest.mark.slow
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


def _same(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return all(torch.equal(x.detach().view(torch.int32), y.detach().view(torch.int32)) for x, y in zip(a, b))


@pytest.mark.parametrize("foreach", [True, False])
def test_either_step_matches_torch_and_state_dicts_cross_over(foreach):
    """foreach=False is what torch.optim.Adam() runs on CPU by default (the attention NOP's fine-tuning)."""
    ours, theirs = _params(2), _params(2)
    opt = Adam(ours, lr=2e-3, foreach=foreach)
    ref = torch.optim.Adam(theirs, lr=2e-3, foreach=True if foreach else None)
    for step in range(12):
        for params, o in ((ours, opt), (theirs, ref)):
            o.zero_grad(set_to_none=True)
            _grads(params, step, 1e-2)
            o.step()
        assert _same(ours, theirs)
    # Hand over mid-run both ways and keep stepping: still bitwise the same.
    ours2, theirs2 = (
        [p.detach().clone().requires_grad_() for p in ours],
        [p.detach().clone().requires_grad_() for p in theirs],
    )
    opt2 = Adam(ours2, lr=1.0, foreach=foreach)
    opt2.load_state_dict(ref.state_dict())
    ref2 = torch.optim.Adam(theirs2, lr=1.0, foreach=foreach or None)
    ref2.load_state_dict(opt.state_dict())
    assert opt2.param_groups[0]["lr"] == 2e-3 and ref2.param_groups[0]["lr"] == 2e-3
    for step in range(12, 18):
        for params, o in ((ours2, opt2), (theirs2, ref2)):
            o.zero_grad(set_to_none=True)
            _grads(params, step, 1e-2)
            o.step()
        assert _same(ours2, theirs2)


def test_a_parameter_without_gradient_is_left_alone_and_bad_state_is_refused():
    a, b = _params(3)[:2]
    opt = Adam([a, b], lr=1e-3)
    before = b.detach().clone()
    a.grad = torch.ones_like(a)
    opt.step()
    assert torch.equal(b, before) and b not in opt.state and opt.state[a]["step"].item() == 1.0
    with pytest.raises(ValueError, match="does not fit"):
        Adam([a], lr=1e-3).load_state_dict(opt.state_dict())


@pytest.mark.slow
def test_playing_a_game_does_not_import_torch_dynamo():
    """torch.optim imports torch._dynamo on its first optimiser (about 2 s of every solve)."""
    code = (
        "import sys\n"
        "from core.solve import solve\n"
        "from core.model.params import GameParams\n"
        "from tests.helpers import limbic_scenario\n"
        "for algo in ('gf-dueling', 'gf-attention'):\n"
        "    game = GameParams(nop_epochs=8, rounds=1, chp_max_epochs=5)\n"
        "    solve(limbic_scenario(seed=1), algo, 0, game=game)\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "False"
