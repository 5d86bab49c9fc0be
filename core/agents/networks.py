"""Q-networks: DQN (an MLP) and Dueling DQN (value + advantage - mean advantage), plain and batched.

``BatchedQNetwork`` holds G independent networks as stacked weights, so the K head choosers of the CHP run
as one forward pass (``torch.baddbmm``) instead of K Python objects.
"""

from __future__ import annotations

import math

import torch
from torch import nn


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
    """What the CHP and the NOP share: an online and a target network, an optimiser and the update step.

    Subclasses set ``online``, ``target``, ``optimizer``, ``params`` (an ``AgentParams``),
    ``learn_steps`` and ``last_loss``.
    """

    def apply_loss(self, loss: torch.Tensor) -> float:
        """One gradient step on ``loss``; copies the online network to the target every NI steps."""
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.learn_steps += 1
        if self.learn_steps % self.params.target_update_interval == 0:
            self.target.load_state_dict(self.online.state_dict())
        self.last_loss = float(loss.detach())
        return self.last_loss

    def set_learning_rate(self, lr: float) -> None:
        """Change the learning rate in place (the optimiser's param groups); training goes on."""
        for g in self.optimizer.param_groups:
            g["lr"] = lr
