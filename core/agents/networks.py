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


class Adam:
    """Adam with PyTorch's defaults, step for step bitwise ``torch.optim.Adam``'s, without ``torch.optim``.

    Building a ``torch.optim`` optimiser imports ``torch._dynamo`` (about 2 s of every process that plays a
    game, a third of a small solve). This class holds the same state (``param_groups``, ``state``, the same
    ``state_dict`` format both ways, so checkpoints written with ``torch.optim.Adam`` read back) and takes
    the same steps: ``foreach=True`` PyTorch's multi-tensor step, ``foreach=False`` its single-tensor step
    (what ``torch.optim.Adam()`` runs on CPU by default). No weight decay, amsgrad, maximize or closures.

    The multi-tensor step takes the square root of ``max(v, floor)`` instead of ``v``: PyTorch's CPU
    ``sqrt`` is about 10x slower on zeros than on normal numbers, and most of the CHP's first-layer second
    moments are zero at large K (a weight row no state has used yet; 50-75 % of 6.5 M at K = 100). With
    ``floor`` chosen so that ``sqrt(floor) / sqrt(1 - beta2 ** t) <= eps * 2 ** -28``, any ``v <= floor``
    gives the denominator ``sqrt(v) / sqrt(1 - beta2 ** t) + eps == eps`` exactly (the added term is below
    half an ulp of eps), as the clamped value does, and larger ``v`` are untouched.
    """

    HYPER = ("lr", "betas", "eps")

    def __init__(
        self,
        params,
        lr: float = 1e-3,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
        foreach: bool = True,
    ) -> None:
        params = list(params)
        if not params:
            raise ValueError("Adam got an empty parameter list")
        if not (isinstance(lr, (int, float)) and lr >= 0):
            raise ValueError(f"Adam: invalid learning rate {lr!r}")
        # The keys of torch.optim.Adam's groups, so a state dict reads in either optimiser.
        self.param_groups = [
            {
                "params": params,
                "lr": lr,
                "betas": tuple(betas),
                "eps": eps,
                "weight_decay": 0,
                "amsgrad": False,
                "maximize": False,
                "foreach": bool(foreach),
                "capturable": False,
                "differentiable": False,
                "fused": None,
                "decoupled_weight_decay": False,
            }
        ]
        self.state: dict[torch.Tensor, dict[str, torch.Tensor]] = {}

    def zero_grad(self, set_to_none: bool = True) -> None:
        for group in self.param_groups:
            for p in group["params"]:
                if p.grad is None:
                    continue
                if set_to_none:
                    p.grad = None
                else:
                    p.grad.detach_().zero_()

    @staticmethod
    def _floor(group: dict) -> float | None:
        """The clamp of the second moments (at or below it the denominator is eps exactly, see above), or
        None where it would not be a normal float32 (an eps that small: the plain root is taken)."""
        beta2 = group["betas"][1]
        if not 0.0 < beta2 < 1.0:
            return None
        floor = (group["eps"] * math.sqrt(1.0 - beta2) * 2.0**-28) ** 2
        return floor if floor >= torch.finfo(torch.float32).tiny else None

    def _moments(self, p: torch.Tensor) -> dict[str, torch.Tensor]:
        state = self.state.get(p)
        if state is None:  # as torch.optim.Adam._init_group
            state = self.state[p] = {
                "step": torch.tensor(0.0, dtype=torch.float32),
                "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
                "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format),
            }
        return state

    @torch.no_grad()
    def step(self) -> None:
        for group in self.param_groups:
            params = [p for p in group["params"] if p.grad is not None]
            if not params:
                continue
            grads = [p.grad for p in params]
            states = [self._moments(p) for p in params]
            exp_avgs = [s["exp_avg"] for s in states]
            exp_avg_sqs = [s["exp_avg_sq"] for s in states]
            steps = [s["step"] for s in states]
            beta1, beta2 = group["betas"]
            lr, eps = group["lr"], group["eps"]
            if not group["foreach"]:  # torch.optim.adam._single_tensor_adam
                for p, g, m, v, t in zip(params, grads, exp_avgs, exp_avg_sqs, steps, strict=True):
                    t += 1
                    m.lerp_(g, 1 - beta1)
                    v.mul_(beta2).addcmul_(g, g, value=1 - beta2)
                    step = t.item()
                    step_size = lr / (1 - beta1**step)
                    denom = (v.sqrt() / (1 - beta2**step) ** 0.5).add_(eps)
                    p.addcdiv_(m, denom, value=-step_size)
                continue
            # torch.optim.adam._multi_tensor_adam, with the cheap root of max(v, floor)
            torch._foreach_add_(steps, torch.tensor(1.0, device="cpu"), alpha=1.0)
            torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
            torch._foreach_mul_(exp_avg_sqs, beta2)
            torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
            bias_correction1 = [1 - beta1 ** t.item() for t in steps]
            bias_correction2 = [1 - beta2 ** t.item() for t in steps]
            step_size = [(lr / bc) * -1 for bc in bias_correction1]
            bias_correction2_sqrt = [bc**0.5 for bc in bias_correction2]
            floor = self._floor(group)
            if floor is None:
                denom = torch._foreach_sqrt(exp_avg_sqs)  # noqa: SLF001
            else:
                denom = torch._foreach_clamp_min(exp_avg_sqs, floor)  # noqa: SLF001
                torch._foreach_sqrt_(denom)
            torch._foreach_div_(denom, bias_correction2_sqrt)
            torch._foreach_add_(denom, eps)
            torch._foreach_addcdiv_(params, exp_avgs, denom, step_size)

    def state_dict(self) -> dict:
        """``torch.optim.Optimizer.state_dict``'s format: parameters by index, the state's own tensors."""
        index: dict[int, int] = {}
        groups = []
        for group in self.param_groups:
            for p in group["params"]:
                index.setdefault(id(p), len(index))
            packed = {k: v for k, v in group.items() if k != "params"}
            packed["params"] = [index[id(p)] for p in group["params"]]
            groups.append(packed)
        state = {index[id(p)]: s for p, s in self.state.items() if id(p) in index}
        return {"state": state, "param_groups": groups}

    def load_state_dict(self, state_dict: dict) -> None:
        """Read a state dict of this class or of ``torch.optim.Adam`` over the same parameters."""
        groups = state_dict["param_groups"]
        if len(groups) != len(self.param_groups) or any(
            len(g["params"]) != len(mine["params"]) for g, mine in zip(groups, self.param_groups, strict=True)
        ):
            raise ValueError("the optimiser state does not fit these parameters")
        state: dict[torch.Tensor, dict[str, torch.Tensor]] = {}
        for g, mine in zip(groups, self.param_groups, strict=True):
            for i, p in zip(g["params"], mine["params"], strict=True):
                saved = state_dict["state"].get(i)
                if saved is None:
                    continue
                state[p] = {
                    "step": saved["step"].detach().clone().to(torch.float32),
                    "exp_avg": saved["exp_avg"].detach().to(dtype=p.dtype, device=p.device).clone(),
                    "exp_avg_sq": saved["exp_avg_sq"].detach().to(dtype=p.dtype, device=p.device).clone(),
                }
        for g, mine in zip(groups, self.param_groups, strict=True):
            for key in self.HYPER:
                if key in g:
                    mine[key] = tuple(g[key]) if key == "betas" else g[key]
        self.state = state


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
