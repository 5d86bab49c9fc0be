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
    """

    FAST_MIN_INDICES = 32_768

    @staticmethod
    def forward(ctx, idx: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(idx)
        ctx.weight_shape = weight.shape
        return nn.functional.embedding_bag(idx, weight, mode="sum")

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> tuple[None, torch.Tensor]:
        (idx,) = ctx.saved_tensors
        out = torch.zeros(ctx.weight_shape, dtype=grad.dtype)
        grad = grad.contiguous()
        for c in range(idx.shape[1]):
            out.index_add_(0, idx[:, c], grad)
        return None, out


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
            in_dim = self.w1.shape[1]
            flat_idx = (x + (torch.arange(g) * in_dim)[:, None, None]).reshape(g * b, m)
            weight = self.w1.reshape(g * in_dim, -1)
            if flat_idx.numel() > _RowSum.FAST_MIN_INDICES:
                first = _RowSum.apply(flat_idx, weight)
            else:
                first = nn.functional.embedding_bag(flat_idx, weight, mode="sum")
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
