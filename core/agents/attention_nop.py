"""The attention NOP in the game: the pretrained policy, fine-tuned per instance (EAS, Hottung et al. 2022).

Each NOP phase encodes the current sinks once (the 8 symmetries of the unit square), then every batch of
tours is one fine-tuning step of *efficient active search* (EAS-Lay): a small residual layer inserted after
the decoder's glimpse (``W2 relu(W1 x + b1) + b2``, W2 and b2 zero at the start, so the layer begins as the
pretrained policy) is trained on this instance alone, by REINFORCE with the POMO baseline (the mean of the
rollouts of one symmetry) plus ``imitation`` times the log-likelihood of the best tour found so far. The
pretrained weights stay frozen; the layer keeps what it learnt from phase to phase as the CHP moves sinks.

The NOP's fields keep their meaning: ``learning_rate`` is the Adam step of the fine-tuning, and ε (the
greedy probability, 0.9 -> 1 over a phase, Model note 10) sets the sampling temperature
``max(MIN_TEMPERATURE, (1 - ε) / 0.1)``: temperature 1 (the policy's own distribution) at ε = 0.9, colder as
ε grows, so the saw-tooth of Fig. 3 still anneals exploration.

``zero_shot`` is the untrained planner of ``--algo attention``: the policy's greedy order and the exact
best sinks for it, alternated to a fixed point.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import torch
from torch import nn

from core.agents.attention import (
    AttentionPolicy,
    Encoded,
    all_starts,
    greedy_starts,
    load_policy,
    matrix_tour_lengths,
    normalise,
    order_from_tour,
    point_nodes,
    points_for,
    policy_tour,
    symmetries,
    tour_from_order,
    tour_lengths,
)
from core.agents.networks import Adam
from core.agents.schedule import AnnealedEpsilon
from core.model.params import AgentParams

DEFAULT_WEIGHTS = Path(__file__).resolve().parents[2] / "assets" / "attention_nop.pt"
WEIGHTS_ENV = "UAV_WSN_ATTENTION_WEIGHTS"
MIN_TEMPERATURE = 0.3
IMITATION = 0.01
MAX_STARTS = 20
"""First moves per symmetry in one fine-tuning batch (all of them for K <= 20): 8 x 20 = 160 tours."""
REPLY_STARTS = 5
"""First moves of each reply the leader's look-ahead prices (``AttentionNOP.replies``, Model note 29)."""

_POLICIES: dict[str, AttentionPolicy] = {}


LARGE_WEIGHTS = DEFAULT_WEIGHTS.with_name("attention_nop_large.pt")
"""The shipped policy for large instances: fine-tuned from the default one with the distance bias, on long
strips and up to 500 clusters (Model note 36)."""
LARGE_FROM_CLUSTERS = 100
"""From this many clusters on the game uses ``LARGE_WEIGHTS``; below, the default weights stay, and with them
every result measured there (Model note 36)."""


ZERO_SHOT_ROUNDS = 20
ZERO_SHOT_ROUNDS_LARGE = 2
"""Rounds of ``--algo attention``'s alternation from ``LARGE_FROM_CLUSTERS`` on: each round is a greedy
multi-start x 8 decode (about 0.5 s at 100-200 clusters, 2 s at 500), and past the second the tour shortened
by 0.00-0.07 % on the validation instances (Model note 36)."""


def zero_shot_rounds(clusters: int) -> int:
    """The most rounds ``--algo attention`` alternates at ``clusters`` clusters (``zero_shot``'s rounds)."""
    return ZERO_SHOT_ROUNDS_LARGE if clusters >= LARGE_FROM_CLUSTERS else ZERO_SHOT_ROUNDS


def weights_path(clusters: int | None = None) -> Path:
    """The policy file the game uses: ``$UAV_WSN_ATTENTION_WEIGHTS`` if set, else the shipped one for
    ``clusters`` (the large-instance weights from ``LARGE_FROM_CLUSTERS`` on, when they are there)."""
    if os.environ.get(WEIGHTS_ENV):
        return Path(os.environ[WEIGHTS_ENV])
    if clusters is not None and clusters >= LARGE_FROM_CLUSTERS and LARGE_WEIGHTS.is_file():
        return LARGE_WEIGHTS
    return DEFAULT_WEIGHTS


def pretrained_policy(path: str | Path | None = None, clusters: int | None = None) -> AttentionPolicy:
    """The shipped pretrained policy (for ``clusters``, ``weights_path``) or the given one, loaded once per
    process; ``WeightsError`` if unusable."""
    p = str(Path(path) if path is not None else weights_path(clusters))
    if p not in _POLICIES:
        policy, _ = load_policy(p)
        for param in policy.parameters():
            param.requires_grad_(False)
        _POLICIES[p] = policy
    return _POLICIES[p]


def temperature_for(epsilon: float) -> float:
    """Sampling temperature of a fine-tuning batch for the greedy probability ε."""
    return max(MIN_TEMPERATURE, (1.0 - float(epsilon)) / 0.1)


class Adapter(nn.Module):
    """EAS-Lay's instance layer: residual, zero at the start (the policy is unchanged until it learns)."""

    def __init__(self, d: int, hidden: int = 128) -> None:
        super().__init__()
        self.up = nn.Linear(d, hidden)
        self.down = nn.Linear(hidden, d)
        nn.init.zeros_(self.down.weight)
        nn.init.zeros_(self.down.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.down(torch.relu(self.up(x)))


class AttentionNOP:
    """The NOP of ``gf-attention``: same calls as ``NavigationOrderProcessor`` where the game uses them.

    ``begin_phase(heads, order)`` encodes the new sinks and takes ``order`` as the incumbent;
    ``run_episodes(n)`` samples n tours and takes one fine-tuning step; ``greedy_order()`` is the greedy
    multi-start x 8-symmetry tour of the fine-tuned policy.
    """

    def __init__(
        self,
        scenario,
        params: AgentParams,
        epsilon: AnnealedEpsilon,
        rng: np.random.Generator,
        policy: AttentionPolicy | None = None,
        seed: int = 0,
    ) -> None:
        self.scenario = scenario
        self.params = params
        self.epsilon = epsilon
        self.rng = rng
        self.policy = policy if policy is not None else pretrained_policy(clusters=scenario.num_clusters)
        self.k = scenario.num_clusters
        self.n_points = self.k + 1 if scenario.has_base else self.k
        self.adapter = Adapter(self.policy.config.embed_dim)
        # torch.optim.Adam()'s CPU default step, without importing torch._dynamo
        self.optimizer = Adam(self.adapter.parameters(), lr=params.learning_rate, foreach=False)
        self.generator = torch.Generator().manual_seed(int(seed))
        self.env_steps = 0
        self.learn_steps = 0
        self.last_loss = float("nan")
        self._enc: Encoded | None = None
        self._xy: torch.Tensor | None = None
        self._legs: torch.Tensor | None = None
        """In a wind, the planning lengths between the phase's points (``_leg_matrix``)."""
        self._heads: np.ndarray | None = None
        self._incumbent: tuple[float, np.ndarray] | None = None

    @property
    def batch_tours(self) -> int:
        """Tours of one fine-tuning batch: 8 symmetries x up to ``MAX_STARTS`` first moves."""
        return 8 * min(self.n_points - 1, MAX_STARTS)

    def set_learning_rate(self, lr: float) -> None:
        """The fine-tuning's Adam step (validated like every learning rate); training goes on."""
        self.params = dataclasses.replace(self.params, learning_rate=float(lr))
        for g in self.optimizer.param_groups:
            g["lr"] = float(lr)

    def set_epsilon_growth(self, growth: float) -> None:
        """ε_dis: how fast the sampling temperature cools within a phase."""
        self.params = dataclasses.replace(self.params, epsilon_growth=float(growth))
        self.epsilon.growth = float(growth)

    def set_param(self, name: str, value: float) -> None:
        raise ValueError(f"the attention NOP has no {name!r} (it learns on-policy, with no replay or target)")

    def set_uav(self, uav) -> None:
        """Nothing to do: the attention NOP minimises the tour length, the same for every UAV."""

    def set_scenario(self, scenario) -> None:
        """The same deployment with a new flight height (horizontal lengths unchanged)."""
        self.scenario = scenario

    # ------------------------------------------------------------------ phases

    def begin_phase(self, heads: np.ndarray, order: np.ndarray | None = None) -> None:
        """New sinks (the CHP's answer): encode them once; ``order`` becomes the incumbent tour."""
        self._heads = np.asarray(heads, dtype=np.int64).copy()
        xy, scale = normalise(points_for(self.scenario, self._heads))
        self._xy = symmetries(torch.as_tensor(xy, dtype=torch.float32).unsqueeze(0))
        self._legs = self._leg_matrix(self._heads, scale)
        with torch.no_grad():
            self._enc = self.policy.encode(self._xy)
        self._incumbent = None
        if order is not None:
            self._offer(np.asarray(order, dtype=np.int64))

    @property
    def _priced_by_matrix(self) -> bool:
        """Legs are not straight lines at one cost per metre: a wind, or no-fly zones."""
        return self.scenario.air is not None or getattr(self.scenario, "no_fly", None) is not None

    @property
    def heads(self) -> np.ndarray | None:
        """The phase's sinks (None before the first phase)."""
        return self._heads

    def _leg_matrix(self, heads: np.ndarray, scale: float) -> torch.Tensor | None:
        """In a wind, the planning lengths between the tour's points, in the unit square's scale (the policy
        sees positions only; its tours are priced as flown). None in still air: straight lengths."""
        if self.scenario.air is None:
            return None
        nodes = point_nodes(self.scenario, heads)
        d = self.scenario.distance_matrix[np.ix_(nodes, nodes)] * scale
        return torch.as_tensor(d, dtype=torch.float32)

    def _lengths(self, xy: torch.Tensor, tours: torch.Tensor, legs: torch.Tensor | None) -> torch.Tensor:
        return tour_lengths(xy, tours) if legs is None else matrix_tour_lengths(legs, tours)

    def _offer(self, order: np.ndarray) -> None:
        length = self.scenario.tour_length(self._heads, order)
        if self._incumbent is None or length < self._incumbent[0] - 1e-9:
            self._incumbent = (length, order.copy())

    def _need_phase(self) -> None:
        if self._enc is None:
            raise RuntimeError("AttentionNOP.begin_phase(heads) must come before tours are flown")

    # ------------------------------------------------------------------ acting and learning

    def run_episodes(self, n: int | None = None, train: bool = True) -> np.ndarray:
        """Sample about ``n`` tours (whole first-move groups of the 8 symmetries); with ``train`` take one
        EAS step on them (8 * ceil(n / 8) tours, at most ``batch_tours``). Returns the first n (K,) visiting
        orders (all of them when fewer)."""
        self._need_phase()
        if not train:
            return self.greedy_order()[None, :]
        n = self.batch_tours if n is None else int(n)
        n_first = self.n_points - 1
        p = max(1, min(n_first, math.ceil(n / 8), MAX_STARTS))
        if p >= n_first:
            first = torch.arange(1, self.n_points).expand(8, -1).contiguous()
        else:
            pick = torch.randperm(n_first, generator=self.generator)[:p] + 1
            first = pick.expand(8, -1).contiguous()
        temperature = temperature_for(self.epsilon.value)
        tours, logp = self.policy.rollout(
            self._enc, first, temperature=temperature, adapter=self.adapter, generator=self.generator
        )
        lengths = self._lengths(self._xy, tours, self._legs)
        loss = ((lengths - lengths.mean(dim=1, keepdim=True)).detach() * logp).mean()
        flat = tours.reshape(-1, self.n_points - 1).numpy()
        orders = np.stack([order_from_tour(t, self.scenario.has_base) for t in flat])
        best = int(lengths.argmin())
        self._offer(orders[best])
        if self._incumbent is not None and IMITATION > 0:
            inc = torch.as_tensor(tour_from_order(self._incumbent[1], self.scenario.has_base))
            forced = inc.expand(8, 1, -1).contiguous()
            _, inc_logp = self.policy.rollout(
                self._enc, forced[:, :, 0], temperature=temperature, actions=forced, adapter=self.adapter
            )
            loss = loss - IMITATION * inc_logp.mean()
        if loss.requires_grad:  # else one point after the start: a single tour, nothing to learn
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
        self.last_loss = float(loss.detach())
        self.learn_steps += 1
        self.env_steps += len(orders) * self.k
        self.epsilon.advance(len(orders))  # ε_dis per NOP epoch = per tour, as for the DQN NOP
        return orders[:n]

    def greedy_order(self) -> np.ndarray:
        """(K,) the fine-tuned policy's best greedy tour over every first move and the 8 symmetries."""
        self._need_phase()
        with torch.inference_mode():
            first = all_starts(8, self.n_points, greedy_starts(self.n_points))
            tours, _ = self.policy.rollout(self._enc, first, greedy=True, adapter=self.adapter)
            lengths = self._lengths(self._xy, tours, self._legs)
            tour = tours.reshape(-1, self.n_points - 1)[int(lengths.argmin())].numpy()
        return order_from_tour(tour, self.scenario.has_base)

    def replies(self, heads: np.ndarray, chunk: int = 128) -> np.ndarray:
        """(B, K) sink sets -> (B, K) the fine-tuned policy's greedy visiting order for each: the follower's
        reply that the leader's look-ahead prices (Model note 29). One symmetry, batched; each set's best of
        ``REPLY_STARTS`` first moves, to the points nearest the start (all of them when there are fewer)."""
        heads = np.asarray(heads, dtype=np.int64)
        n = self.n_points
        out = []
        with torch.inference_mode():
            for lo in range(0, len(heads), chunk):
                part = heads[lo : lo + chunk]
                b = len(part)
                scaled = [normalise(points_for(self.scenario, h)) for h in part]
                xy = torch.as_tensor(np.stack([x for x, _ in scaled]), dtype=torch.float32)
                legs = None
                if self._priced_by_matrix:
                    legs = torch.stack([self._leg_matrix(h, sc) for h, (_, sc) in zip(part, scaled)])
                enc = self.policy.encode(xy)
                if n - 1 <= REPLY_STARTS:
                    first = torch.arange(1, n).expand(b, -1).contiguous()
                else:  # the start's nearest points: a tour leaves it to one of its two neighbours
                    gap = (xy[:, 1:] - xy[:, :1]).norm(dim=-1)
                    first = gap.topk(REPLY_STARTS, dim=1, largest=False).indices + 1
                tours, _ = self.policy.rollout(enc, first, greedy=True, adapter=self.adapter)
                best = self._lengths(xy, tours, legs).argmin(dim=1)
                picked = tours[torch.arange(b), best].numpy()
                out += [order_from_tour(t, self.scenario.has_base) for t in picked]
        return np.stack(out)

    # ------------------------------------------------------------------ checkpoints

    def state_dict(self) -> dict:
        """Everything to continue exactly: the instance layer, its optimiser, RNG, counters, phase."""
        return {
            "params": dataclasses.asdict(self.params),
            "adapter": self.adapter.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "env_steps": self.env_steps,
            "learn_steps": self.learn_steps,
            "last_loss": self.last_loss,
            "heads": None if self._heads is None else self._heads.copy(),
            "incumbent": None if self._incumbent is None else (self._incumbent[0], self._incumbent[1].copy()),
        }

    def load_state_dict(self, state: dict) -> None:
        self.params = AgentParams(**state["params"])
        self.adapter.load_state_dict(state["adapter"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.env_steps = int(state["env_steps"])
        self.learn_steps = int(state["learn_steps"])
        self.last_loss = float(state["last_loss"])
        if state["heads"] is not None:
            self.begin_phase(state["heads"])
        inc = state["incumbent"]
        self._incumbent = None if inc is None else (float(inc[0]), np.asarray(inc[1], dtype=np.int64))


def zero_shot(
    scenario,
    policy: AttentionPolicy | None = None,
    max_rounds: int = ZERO_SHOT_ROUNDS,
    heads: np.ndarray | None = None,
    candidates: np.ndarray | None = None,
):
    """The attention NOP with no training: its greedy order and the exact best sinks for it (``best_heads``,
    among ``candidates`` when given: the radio-range mask), alternated from ``heads`` (default: the central
    sinks) to a fixed point. Returns (heads, order, tour length, rounds)."""
    from core.routing.localsearch import best_heads

    policy = policy if policy is not None else pretrained_policy(clusters=scenario.num_clusters)
    heads = scenario.central_nodes.copy() if heads is None else np.asarray(heads, dtype=np.int64).copy()
    best = None
    # The greedy tours are compared as flown (a wind, detours) or by the instance's own weights (an
    # explicit-distance instance, whose points are placed from them), not as straight lines.
    bent = scenario.air is not None or getattr(scenario, "no_fly", None) is not None
    bent = bent or scenario.distance == "explicit"
    for r in range(1, max_rounds + 1):
        legs = None
        if bent:
            nodes = point_nodes(scenario, heads)
            legs = scenario.distance_matrix[np.ix_(nodes, nodes)]
        pts = points_for(scenario, heads)
        tour, _ = policy_tour(policy, pts, legs=legs, max_starts=greedy_starts(len(pts)))
        order = order_from_tour(tour, scenario.has_base)
        new_heads = best_heads(scenario, order, candidates=candidates)
        length = scenario.tour_length(new_heads, order)
        if best is not None and length >= best[2] - 1e-9 * max(1.0, best[2]):
            return best[0], best[1], best[2], r
        best = (new_heads, order, length)
        heads = new_heads
    return best[0], best[1], best[2], max_rounds
