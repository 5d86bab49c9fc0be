"""A CHP that sees the map (Model note 35; ``GameParams.chp_network = "map"``, gf-attention only).

The paper's CHP (``core.agents.chp``) gives each of its K choosers the global one-hot state, K x n_max
numbers, so its first layer grows as K^2. Here one small Q-network, shared by every cluster, scores each
candidate sink of a cluster from local features of the map: where the candidate lies relative to the stops
before and after its cluster in the NOP's order, to its cluster's centroid, the detour it costs, its sensor
cost, and whether it is the present or the central node. Its size does not depend on K or on the cluster
sizes. Every length is divided by a local scale, so a feature means the same at any K and in any area.

The rest is the paper CHP's: the state (each chooser's head), the action masks (the radio range), the
rewards (eq 11's marginal savings in mean legs), ε-greedy exploration, replay, the target network and the
all-actions TD update; only the network and its input differ.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from core.agents.chp import ClusterHeadProcessor
from core.agents.networks import masked_argmax, masked_max
from core.model.params import AgentParams
from core.model.scenario import Scenario

MAP_FEATURES = (
    "dx_prev",
    "dy_prev",
    "dx_next",
    "dy_next",
    "dx_centroid",
    "dy_centroid",
    "d_prev",
    "d_next",
    "detour",
    "detour_vs_head",
    "sensor_cost_vs_head",
    "is_head",
    "is_central",
    "scale_per_mean_leg",
)
"""The features of one candidate sink c of cluster i (Model note 35). prev / next: the sink of the cluster
before / after i in the NOP's order (the base at the ends); lengths are ``Scenario.distance_matrix``'s
planning lengths, positions the map's; both divided by the local scale s = the mean of the two legs through
the present head h. detour = d(prev, c) + d(c, next) - d(prev, next); ``scale_per_mean_leg`` = s / the mean
leg of the tour, which turns the local units into the reward's."""


class CandidateQNetwork(nn.Module):
    """One Q-network for every chooser: (..., n_max, F) candidate features -> (..., n_max) Q-values.

    Each candidate goes through the same two hidden ReLU layers; ``dueling`` adds a value read from the mean
    of the valid candidates' hidden units, and the advantages are centred on their mean over the valid
    candidates. The parameter count depends on F and ``hidden`` only.
    """

    def __init__(self, features: int, hidden: int = 64, dueling: bool = False) -> None:
        super().__init__()
        self.dueling = dueling
        self.trunk = nn.Sequential(
            nn.Linear(features, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU()
        )
        self.advantage = nn.Linear(hidden, 1)
        self.value = nn.Linear(hidden, 1) if dueling else None

    def forward(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """``x`` (..., n_max, F), ``valid`` (..., n_max) bool (broadcastable) -> (..., n_max)."""
        h = self.trunk(x)
        a = self.advantage(h)[..., 0]
        if self.value is None:
            return a
        w = valid.to(h.dtype).expand(a.shape)
        count = w.sum(dim=-1, keepdim=True).clamp_min(1.0)
        pooled = (h * w[..., None]).sum(dim=-2) / count
        a_mean = (a * w).sum(dim=-1, keepdim=True) / count
        return self.value(pooled) + a - a_mean


class MapClusterHeadProcessor(ClusterHeadProcessor):
    """The K head choosers as one shared candidate-scoring network over map features (Model note 35).

    Same construction, entry points, state dict and rewards as ``ClusterHeadProcessor``.
    """

    CHOOSER_SAMPLES = 2048
    """At most this many (transition, chooser) pairs per learning step: each of the ``batch_size`` joint
    transitions drawn lends up to ``CHOOSER_SAMPLES // batch_size`` of its K choosers (all K while
    ``K x batch_size`` fits), so a step costs the same at any K."""

    def __init__(self, scenario: Scenario, *args, **kwargs) -> None:
        """The paper CHP's arguments (``ClusterHeadProcessor``); the network is ``_build_networks``'."""
        super().__init__(scenario, *args, **kwargs)
        self._points = self._map_points(scenario)
        self._centroids = np.stack([scenario.positions[idx].mean(axis=0) for idx in scenario.members])
        central = self.local_index(scenario.central_nodes)
        self._is_central = (np.arange(self.n_max)[None, :] == central[:, None]).astype(np.float32)

    @staticmethod
    def _map_points(scenario: Scenario) -> np.ndarray:
        """(N+1, 2) positions of the nodes and, at index N, the base (the origin without one)."""
        base = scenario.base_station if scenario.has_base else np.zeros(2)
        return np.vstack([scenario.positions, np.asarray(base, dtype=float)[None, :2]])

    def _build_networks(self, params: AgentParams) -> tuple[nn.Module, nn.Module]:
        f = len(MAP_FEATURES)
        return (
            CandidateQNetwork(f, params.hidden, params.dueling),
            CandidateQNetwork(f, params.hidden, params.dueling),
        )

    def set_scenario(self, scenario: Scenario) -> None:
        super().set_scenario(scenario)
        self._points = self._map_points(scenario)

    # ------------------------------------------------------------------ features

    def features(self, state: np.ndarray, choosers: np.ndarray | None = None) -> np.ndarray:
        """(B, K) local positions -> (B, M, n_max, F) float32 features of the candidates of ``choosers``
        ((B, M) cluster indices; default all K, M = K), in ``MAP_FEATURES``' order, padding included."""
        b = len(state)
        if choosers is None:
            choosers = np.broadcast_to(np.arange(self.k), (b, self.k))
        heads_all = self.heads_of(state)  # (B, K)
        prev_all, next_all = self._neighbours(heads_all)
        rows = np.arange(b)[:, None]
        heads, prev, nxt = heads_all[rows, choosers], prev_all[rows, choosers], next_all[rows, choosers]
        cand = self.member_idx[choosers]  # (B, M, n_max)
        d, pts = self.distances, self._points
        d_prev_head, d_head_next, d_prev_next = d[prev, heads], d[heads, nxt], d[prev, nxt]
        d_prev = d[prev[..., None], cand]
        d_next = d[cand, nxt[..., None]]
        unit = self._unit
        scale = np.maximum(0.5 * (d_prev_head + d_head_next), 1e-6 * unit)[..., None]  # (B, M, 1)
        detour = d_prev + d_next - d_prev_next[..., None]
        detour_head = (d_prev_head + d_head_next - d_prev_next)[..., None]
        p = pts[cand]  # (B, M, n_max, 2)
        rel_prev = p - pts[prev][:, :, None, :]
        rel_next = p - pts[nxt][:, :, None, :]
        rel_centroid = p - self._centroids[choosers][:, :, None, :]
        if self.node_cost_m is None:
            cost = np.zeros_like(detour)
        else:
            cost = self.node_cost_m[cand] - self.node_cost_m[heads][..., None]
        is_head = (np.arange(self.n_max) == state[rows, choosers][..., None]).astype(float)
        s2 = scale[..., None]
        out = np.concatenate(
            [
                rel_prev / s2,
                rel_next / s2,
                rel_centroid / s2,
                np.stack(
                    [
                        d_prev / scale,
                        d_next / scale,
                        detour / scale,
                        (detour - detour_head) / scale,
                        cost / scale,
                        is_head,
                        np.broadcast_to(self._is_central[choosers], is_head.shape),
                        np.broadcast_to(scale / unit, is_head.shape),
                    ],
                    axis=-1,
                ),
            ],
            axis=-1,
        )
        return out.astype(np.float32)

    def _q(self, network: nn.Module, state: np.ndarray) -> torch.Tensor:
        """(B, K) local positions -> (K, B, n_max): one forward pass for all K choosers."""
        x = torch.from_numpy(self.features(state))
        return network(x, self._valid_t[None]).transpose(0, 1)

    # ------------------------------------------------------------------ learning

    def learn(self) -> float:
        """One TD step of the shared network on up to ``CHOOSER_SAMPLES`` (transition, chooser) pairs:
        y_ij = r_ij + γ max_a' Q_target(s', a') with s' = a, as ``ClusterHeadProcessor.learn``."""
        p = self._params
        batch = self.memory.sample(p.batch_size, self.rng)
        s, a = batch["state"], batch["action"]
        b = len(s)
        m = min(self.k, max(1, self.CHOOSER_SAMPLES // b))
        if m < self.k:
            choosers = np.argsort(self.rng.random((b, self.k)), axis=1)[:, :m]
        else:
            choosers = np.broadcast_to(np.arange(self.k), (b, self.k))
        rows = np.arange(b)[:, None]
        mask = self._valid_t[torch.from_numpy(np.ascontiguousarray(choosers))]  # (B, M, n_max)
        xs = torch.from_numpy(self.features(s, choosers))
        xn = torch.from_numpy(self.features(a, choosers))
        with torch.no_grad():
            q_next = self.target(xn, mask)
            if self.double_q:
                a_star = masked_argmax(self.online(xn, mask), mask)
                v_next = q_next.gather(2, a_star[..., None])[..., 0]
            else:
                v_next = masked_max(q_next, mask)
        q = self.online(xs, mask)
        if self.all_actions:
            r_all = self.all_action_rewards(s)[rows, choosers]  # (B, M, n_max)
            y = torch.from_numpy(r_all.astype(np.float32)) + p.gamma * v_next[..., None]
            loss = nn.functional.smooth_l1_loss(q[mask], y[mask])
        else:
            r = torch.from_numpy(self.marginal_rewards(s, a)[rows, choosers].astype(np.float32))
            y = r + p.gamma * v_next
            taken = torch.from_numpy(np.ascontiguousarray(a[rows, choosers]))
            loss = nn.functional.smooth_l1_loss(q.gather(2, taken[..., None])[..., 0], y)
        return self.apply_loss(loss)
