"""Q-networks: DQN (an MLP) and Dueling DQN (value + advantage - mean advantage), plain and batched.

``BatchedQNetwork`` holds G independent networks as stacked weights, so the K head choosers of the CHP run
as one forward pass (``torch.baddbmm``) instead of K Python objects.
"""

from __future__ import annotations

import dataclasses
import math

import torch
from torch import nn

from core.model.params import AgentParams

TRAINABLE_WHILE_RUNNING = ("gamma", "batch_size", "target_update_interval")
"""The ``AgentParams`` a learner takes while it trains (besides the learning rate and the ε growth)."""


class QNetwork(nn.Module):
    """Two hidden ReLU layers; ``dueling`` splits the last layer into V(s) and A(s, a).

    Input (B, in_dim) -> output (B, num_actions).
    """

    def __init__(self, in_dim: int, num_actions: int, hidden: int = 128, dueling: bool = False) -> None:
        super().__init__()
        self.dueling = dueling
        self.trunk = nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
        self.advantage = nn.Linear(hidden, num_actions)
        self.value = nn.Linear(hidden, 1) if dueling else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.trunk(x)
        a = self.advantage(h)
        if self.value is None:
            return a
        return self.value(h) + a - a.mean(dim=-1, keepdim=True)


class _RowSum(torch.autograd.Function):
    """``embedding_bag(idx, weight, mode="sum")`` with a faster backward, bitwise the same gradient.

    PyTorch's dense backward sorts all B x M indices before summing (most of a CHP learning step at K = 50).
    Here every index column is scattered with ``index_add_`` in turn. In the CHP's inputs every weight row
    is hit from one column only (column 0 = the local slots, column 1 + j = global slot j), so each row
    receives its contributions in the same (increasing bag) order as the sorted dense backward: the same
    floating-point sums. PyTorch sums in another order below ``FAST_MIN_INDICES`` indices, so smaller
    inputs keep its own backward (tests check both sides bitwise).

    ``apply(x, w1)`` takes the grouped indices ``x`` (G, B, M) and weights ``w1`` (G, in_dim, H) and returns
    (G B, H). When columns 1.. of ``x`` are the same in every group (the CHP's global state, shared by all
    choosers) a column adds one (G, H) slab per bag instead of G rows of H: the gradient is built slot-major,
    (in_dim, G, H), and each ``index_add_`` moves G H contiguous numbers per index (25,600 -> 256 indices of
    6,400 numbers at K = 100). Every number still receives its terms column by column, bags in increasing
    order within a column, starting from zero: the same sums as the per-column scatter, bit for bit.
    """

    FAST_MIN_INDICES = 32_768

    @staticmethod
    def forward(ctx, x: torch.Tensor, w1: torch.Tensor) -> torch.Tensor:
        g, b, m = x.shape
        in_dim = w1.shape[1]
        flat_idx = (x + (torch.arange(g) * in_dim)[:, None, None]).reshape(g * b, m)
        shared = m > 1 and torch.equal(x[1:, :, 1:], x[:-1, :, 1:])
        ctx.save_for_backward(x if shared else flat_idx)
        ctx.shared = shared
        ctx.w1_shape = w1.shape
        return nn.functional.embedding_bag(flat_idx, w1.reshape(g * in_dim, -1), mode="sum")

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> tuple[None, torch.Tensor]:
        (idx,) = ctx.saved_tensors
        g, in_dim, h = ctx.w1_shape
        grad = grad.contiguous()
        if not ctx.shared:
            out = torch.zeros(g * in_dim, h, dtype=grad.dtype)
            for c in range(idx.shape[1]):
                out.index_add_(0, idx[:, c], grad)
            return None, out.view(g, in_dim, h)
        b = idx.shape[1]
        out = torch.zeros(in_dim, g, h, dtype=grad.dtype)  # slot-major: row r of group i at out[r, i]
        local = (idx[:, :, 0] * g + torch.arange(g)[:, None]).reshape(g * b)  # bag order: group, then bag
        out.view(in_dim * g, h).index_add_(0, local, grad)
        slabs = grad.view(g, b, h).transpose(0, 1).reshape(b, g * h)  # bag b's (G, H) gradient rows
        flat = out.view(in_dim, g * h)
        shared = idx[0]
        for c in range(1, idx.shape[2]):
            flat.index_add_(0, shared[:, c], slabs)
        return None, out.transpose(0, 1)


class Adam(torch.optim.Adam):
    """``torch.optim.Adam(foreach=True)``, bitwise the same steps, with the square root of the second moments
    taken where it is cheap.

    PyTorch's CPU ``sqrt`` is about 10x slower on zeros than on normal numbers, and most of the CHP's
    first-layer second moments are zero at large K (a weight row no state has used yet; 50-75 % of 6.5 M at
    K = 100). The step takes the root of ``max(v, floor)`` instead of ``v``, with ``floor`` chosen so that
    ``sqrt(floor) / sqrt(1 - beta2 ** t) <= eps * 2 ** -28``: any ``v <= floor`` then gives the denominator
    ``sqrt(v) / sqrt(1 - beta2 ** t) + eps == eps`` exactly (the added term is below half an ulp of eps),
    as the clamped value does, and larger ``v`` are untouched. Every other operation is PyTorch's own
    ``_multi_tensor_adam``, in its order. Configurations outside that (amsgrad, weight decay, maximize,
    capturable, differentiable, fused, tensor hyperparameters, eps too small for a normal floor) run
    PyTorch's step. The state dict is PyTorch's.
    """

    def __init__(self, params, lr: float = 1e-3, **kwargs) -> None:
        super().__init__(params, lr=lr, foreach=True, **kwargs)

    @staticmethod
    def _floor(group: dict) -> float | None:
        """The clamp of the second moments for ``group``, or None where PyTorch's own step must run."""
        beta1, beta2 = group["betas"]
        plain = (
            group["amsgrad"]
            or group["weight_decay"] != 0
            or group["maximize"]
            or group["capturable"]
            or group["differentiable"]
            or group["fused"]
            or not group["foreach"]
        )
        if plain or not all(isinstance(v, float) for v in (group["lr"], beta1, beta2, group["eps"])):
            return None
        if not 0.0 < beta2 < 1.0:
            return None
        floor = (group["eps"] * math.sqrt(1.0 - beta2) * 2.0**-28) ** 2
        return floor if floor >= torch.finfo(torch.float32).tiny else None

    @torch.no_grad()
    def step(self, closure=None):
        tensors = [p for g in self.param_groups for p in g["params"] if p.grad is not None]
        if (
            closure is not None
            or any(self._floor(g) is None for g in self.param_groups)
            or any(p.dtype != torch.float32 or p.device.type != "cpu" for p in tensors)
        ):
            return super().step(closure)
        for group in self.param_groups:
            params: list[torch.Tensor] = []
            grads: list[torch.Tensor] = []
            exp_avgs: list[torch.Tensor] = []
            exp_avg_sqs: list[torch.Tensor] = []
            steps: list[torch.Tensor] = []
            self._init_group(group, params, grads, exp_avgs, exp_avg_sqs, [], steps)
            if not params:
                continue
            beta1, beta2 = group["betas"]
            lr, eps = group["lr"], group["eps"]
            torch._foreach_add_(steps, torch.tensor(1.0, device="cpu"), alpha=1.0)
            torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
            torch._foreach_mul_(exp_avg_sqs, beta2)
            torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
            bias_correction1 = [1 - beta1 ** t.item() for t in steps]
            bias_correction2 = [1 - beta2 ** t.item() for t in steps]
            step_size = [(lr / bc) * -1 for bc in bias_correction1]
            bias_correction2_sqrt = [bc**0.5 for bc in bias_correction2]
            denom = torch._foreach_clamp_min(exp_avg_sqs, self._floor(group))  # noqa: SLF001
            torch._foreach_sqrt_(denom)
            torch._foreach_div_(denom, bias_correction2_sqrt)
            torch._foreach_add_(denom, eps)
            torch._foreach_addcdiv_(params, exp_avgs, denom, step_size)
        return None


class BatchedQNetwork(nn.Module):
    """G independent Q-networks evaluated together. Input (G, B, in_dim) -> output (G, B, num_actions)."""

    def __init__(
        self, groups: int, in_dim: int, num_actions: int, hidden: int = 64, dueling: bool = False
    ) -> None:
        super().__init__()
        self.dueling = dueling
        out = num_actions + (1 if dueling else 0)
        self.w1, self.b1 = self._layer(groups, in_dim, hidden)
        self.w2, self.b2 = self._layer(groups, hidden, hidden)
        self.w3, self.b3 = self._layer(groups, hidden, out)

    @staticmethod
    def _layer(groups: int, fan_in: int, fan_out: int) -> tuple[nn.Parameter, nn.Parameter]:
        bound = 1.0 / math.sqrt(fan_in)  # the same initialisation as nn.Linear
        w = nn.Parameter(torch.empty(groups, fan_in, fan_out).uniform_(-bound, bound))
        b = nn.Parameter(torch.empty(groups, 1, fan_out).uniform_(-bound, bound))
        return w, b

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x``: dense inputs (G, B, in_dim), or the indices (G, B, M) of the ones of a multi-hot input.

        The index form computes the first layer as a sum of M weight rows (``embedding_bag``), which for
        the CHP's one-hot states is the same product at a fraction of the cost.
        """
        if x.dtype == torch.long:
            g, b, m = x.shape
            if x.numel() > _RowSum.FAST_MIN_INDICES and torch.is_grad_enabled() and self.w1.requires_grad:
                first = _RowSum.apply(x, self.w1)
            else:
                in_dim = self.w1.shape[1]
                flat_idx = (x + (torch.arange(g) * in_dim)[:, None, None]).reshape(g * b, m)
                first = nn.functional.embedding_bag(flat_idx, self.w1.reshape(g * in_dim, -1), mode="sum")
            h = torch.relu(first.reshape(g, b, -1) + self.b1)
        else:
            h = torch.relu(torch.baddbmm(self.b1, x, self.w1))
        h = torch.relu(torch.baddbmm(self.b2, h, self.w2))
        out = torch.baddbmm(self.b3, h, self.w3)
        if not self.dueling:
            return out
        v, a = out[..., :1], out[..., 1:]
        return v + a - a.mean(dim=-1, keepdim=True)


def masked_argmax(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """argmax over the last axis among ``mask == True`` entries (invalid actions get -inf first)."""
    return torch.where(mask, q, torch.tensor(-torch.inf, dtype=q.dtype)).argmax(dim=-1)


def masked_max(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """max over the last axis among valid entries; rows with no valid entry give 0."""
    m = torch.where(mask, q, torch.tensor(-torch.inf, dtype=q.dtype)).max(dim=-1).values
    return torch.where(torch.isfinite(m), m, torch.zeros_like(m))


class DeepQLearner:
    """What the CHP and the NOP share: an online and a target network, an optimiser, an ε schedule and the
    update step.

    Subclasses set ``online``, ``target``, ``optimizer``, ``epsilon`` (an ``AnnealedEpsilon``), ``memory``,
    ``learn_steps``, ``env_steps`` and ``last_loss``, and call ``set_params``. The learning rate lives in the
    optimiser and the ε growth in the schedule, once each; ``params`` reads them back.
    """

    @property
    def params(self) -> AgentParams:
        """The agent's parameters now (learning rate and ε growth as the optimiser and schedule hold them)."""
        return dataclasses.replace(
            self._params,
            learning_rate=self.optimizer.param_groups[0]["lr"],
            epsilon_growth=self.epsilon.growth,
        )

    def set_params(self, params: AgentParams) -> None:
        """Take ``params``: the learning rate goes to the optimiser, the ε growth to the schedule."""
        self._params = params
        for g in self.optimizer.param_groups:
            g["lr"] = params.learning_rate
        self.epsilon.growth = params.epsilon_growth

    def set_learning_rate(self, lr: float) -> None:
        """Change the learning rate in place; training goes on. A bad value raises ValueError (no change)."""
        self.set_params(dataclasses.replace(self.params, learning_rate=lr))

    def set_epsilon_growth(self, growth: float) -> None:
        """Change ε's growth per decision (validated like ``AgentParams.epsilon_growth``)."""
        self.set_params(dataclasses.replace(self.params, epsilon_growth=growth))

    def set_param(self, name: str, value: float) -> None:
        """Change ``gamma``, ``batch_size`` or ``target_update_interval`` while training (validated)."""
        if name not in TRAINABLE_WHILE_RUNNING:
            raise ValueError(f"cannot change {name!r} while training")
        self.set_params(dataclasses.replace(self.params, **{name: value}))

    def apply_loss(self, loss: torch.Tensor) -> float:
        """One gradient step on ``loss``; copies the online network to the target every NI steps."""
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.learn_steps += 1
        if self.learn_steps % self._params.target_update_interval == 0:
            self.target.load_state_dict(self.online.state_dict())
        self.last_loss = float(loss.detach())
        return self.last_loss

    def _learner_state(self) -> dict:
        """What every learner saves: parameters, networks, optimiser, replay memory and counters."""
        return {
            "params": dataclasses.asdict(self.params),
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "memory": self.memory.state_dict(),
            "learn_steps": self.learn_steps,
            "env_steps": self.env_steps,
            "last_loss": self.last_loss,
        }

    def _load_learner_state(self, state: dict) -> None:
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self._params = AgentParams(**state["params"])  # the optimiser's state holds the same learning rate
        self.memory.load_state_dict(state["memory"])
        self.learn_steps = int(state["learn_steps"])
        self.env_steps = int(state["env_steps"])
        self.last_loss = float(state["last_loss"])
