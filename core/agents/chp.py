"""The cluster head processor (CHP, section 4.1): K head choosers, one per cluster, as one batched network.

State of chooser i: its local one-hot head choice S_Li and the global state S_G = (S_L1, ..., S_LK), both
padded to the largest cluster. Action: which node of cluster i becomes its head (padding masked out).
Reward (eq 11, see Model notes): the energy the tour saves when chooser i moves its head to the chosen
node while the other heads and the NOP's visiting order stay as they are, in units of one mean leg. It
rises with UT_UAV, and it gives each chooser its own credit (eq 13's best response).
"""

from __future__ import annotations

import numpy as np
import torch

from core.agents.networks import Adam, BatchedQNetwork, DeepQLearner, masked_argmax, masked_max
from core.agents.replay import ReplayBuffer
from core.agents.schedule import AnnealedEpsilon
from core.model.params import AgentParams
from core.model.scenario import Scenario

MAX_FIRST_LAYER_WEIGHTS = 100_000_000
"""The most first-layer weights the paper's CHP is built with (K choosers x n_max (K + 1) inputs x hidden):
about 2 GB with the target network and Adam. At 217 clusters of up to 31 nodes (217vm1084) it is 94 M;
at 500 clusters of 10 sensors 160 M, which took over 5 CPU-minutes and 5 GB to build."""


def check_paper_size(scenario: Scenario, hidden: int) -> None:
    """ValueError in one line where the paper CHP's first layers (K choosers x n_max (K + 1) inputs x
    ``hidden``) would hold more than ``MAX_FIRST_LAYER_WEIGHTS`` weights."""
    k, n_max = scenario.num_clusters, int(scenario.cluster_sizes.max())
    weights = k * n_max * (k + 1) * hidden
    if weights > MAX_FIRST_LAYER_WEIGHTS:
        raise ValueError(
            f"the paper's CHP at {k} clusters of up to {n_max} sensors would hold {weights / 1e6:.0f} M "
            f"first-layer weights (over {MAX_FIRST_LAYER_WEIGHTS / 1e6:.0f} M, about "
            f"{weights * 20 / 2**30:.1f} GB with its target and Adam); gf-attention with --chp map plays a "
            "CHP whose size does not grow with K"
        )


class ClusterHeadProcessor(DeepQLearner):
    """K deep Q-learners (DQN or Dueling) stepping together; one forward pass serves all K choosers."""

    LEARNING_STARTS = 32
    """Joint transitions in memory before the first learning step (minibatches are drawn with replacement)."""

    def __init__(
        self,
        scenario: Scenario,
        params: AgentParams,
        epsilon: AnnealedEpsilon,
        rng: np.random.Generator,
        double_q: bool = False,
        all_actions: bool = True,
        candidates: np.ndarray | None = None,
        node_cost_m: np.ndarray | None = None,
        initial_heads: np.ndarray | None = None,
    ) -> None:
        """``candidates``: (N,) bool, the nodes a chooser may pick (the radio-range mask; default all).
        ``node_cost_m``: (N+1,) an extra cost of each node as a sink, in metres of flight (the sensors'
        energy, ``--sensor-weight``), taken off the rewards. ``initial_heads``: the first state (default the
        central nodes)."""
        self.scenario = scenario
        self.all_actions = all_actions
        self.epsilon = epsilon
        self.rng = rng
        self.double_q = double_q
        k = scenario.num_clusters
        sizes = scenario.cluster_sizes
        self.k = k
        self.n_max = int(sizes.max())
        self.sizes = sizes
        self.member_idx = np.zeros((k, self.n_max), dtype=np.int64)
        self.valid = np.zeros((k, self.n_max), dtype=bool)
        for i, idx in enumerate(scenario.members):
            self.member_idx[i, : len(idx)] = idx
            self.member_idx[i, len(idx) :] = idx[0]
            self.valid[i, : len(idx)] = True
        self.restricted = candidates is not None and not bool(np.all(candidates))
        if self.restricted:
            self.valid &= np.asarray(candidates, dtype=bool)[self.member_idx]
        self.node_cost_m = None if node_cost_m is None else np.asarray(node_cost_m, dtype=float)
        self._valid_t = torch.from_numpy(self.valid)
        self._all_valid = bool(self.valid.all())
        self.online, self.target = self._build_networks(params)
        self.target.load_state_dict(self.online.state_dict())
        self.optimizer = Adam(self.online.parameters(), lr=params.learning_rate)
        self.set_params(params)
        self.memory = ReplayBuffer(
            params.memory_capacity, {"state": ((k,), np.int64), "action": ((k,), np.int64)}
        )
        self.distances = scenario.distance_matrix
        self.state = self.local_index(scenario.central_nodes if initial_heads is None else initial_heads)
        self.set_order(np.arange(k))
        self.learn_steps = 0
        self.env_steps = 0
        self.last_loss = float("nan")
        self._preferences: tuple[tuple, np.ndarray] | None = None
        """The last ``preferences()`` and what they were read for (a cache, never checkpointed)."""

    def _build_networks(self, params: AgentParams) -> tuple[torch.nn.Module, torch.nn.Module]:
        """The online and the target network (the target is then given the online one's weights).

        ValueError in one line, before anything is allocated, over ``MAX_FIRST_LAYER_WEIGHTS``
        (``check_paper_size``)."""
        check_paper_size(self.scenario, params.hidden)
        in_dim = self.n_max * (self.k + 1)
        online = BatchedQNetwork(self.k, in_dim, self.n_max, params.hidden, params.dueling)
        target = BatchedQNetwork(self.k, in_dim, self.n_max, params.hidden, params.dueling)
        return online, target

    def _q(self, network: torch.nn.Module, state: np.ndarray) -> torch.Tensor:
        """(B, K) local positions -> (K, B, n_max) Q-values of every candidate of every chooser."""
        return network(self._encode(state))

    # ------------------------------------------------------------------ the game's entry points

    def begin_phase(self, order: np.ndarray) -> None:
        """A CHP phase starts with the NOP's visiting order (fixed during the phase)."""
        self.set_order(order)

    def set_heads(self, heads: np.ndarray) -> None:
        """The sinks the game settled on (K node indices): the next phase starts from them."""
        self.state = self.local_index(heads)

    def set_scenario(self, scenario: Scenario) -> None:
        """The same deployment at another flight height, or with the planning lengths of another UAV or wind
        (the CHP's rewards are horizontal lengths)."""
        self.scenario = scenario
        self.distances = scenario.distance_matrix

    # ------------------------------------------------------------------ state (torch-style)

    def state_dict(self) -> dict:
        return {
            **self._learner_state(),
            "state": self.state.copy(),
            "order": self.order.copy(),
            "unit": self._unit,  # measured on the state at the start of the phase, so saved, not recomputed
        }

    def load_state_dict(self, state: dict) -> None:
        self._preferences = None
        self._load_learner_state(state)
        self.set_order(np.array(state["order"], dtype=np.int64))
        self.state = np.array(state["state"], dtype=np.int64)
        self._unit = float(state["unit"])

    # ------------------------------------------------------------------ conversions

    def local_index(self, heads: np.ndarray) -> np.ndarray:
        """(K,) node indices -> (K,) positions within each cluster."""
        out = np.empty(self.k, dtype=np.int64)
        for i in range(self.k):
            out[i] = int(np.flatnonzero(self.member_idx[i, : self.sizes[i]] == heads[i])[0])
        return out

    def heads_of(self, state: np.ndarray) -> np.ndarray:
        """(..., K) local positions -> (..., K) node indices."""
        return self.member_idx[np.arange(self.k), state]

    def set_order(self, order: np.ndarray) -> None:
        """The NOP's visiting order, fixed during a CHP phase."""
        self.order = np.asarray(order, dtype=np.int64)
        k = self.k
        pos = np.empty(k, dtype=np.int64)
        pos[self.order] = np.arange(k)
        self._prev = self.order[(pos - 1) % k]  # cluster visited before cluster i
        self._next = self.order[(pos + 1) % k]
        self._first, self._last = int(self.order[0]), int(self.order[-1])
        legs = self.k + (1 if self.scenario.has_base else 0)
        self._unit = max(self.scenario.tour_length(self.heads_of(self.state), self.order) / legs, 1e-9)

    # ------------------------------------------------------------------ rewards

    def _neighbours(self, heads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, K) heads -> node indices before and after each cluster's head in the tour, (B, K) each."""
        prev = heads[:, self._prev].copy()
        nxt = heads[:, self._next].copy()
        if self.scenario.has_base:
            base = self.scenario.base_index
            prev[:, self._first] = base
            nxt[:, self._last] = base
        return prev, nxt

    def marginal_rewards(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """(B, K) states and actions -> (B, K) rewards: leg units saved when only chooser i moves."""
        heads = self.heads_of(state)
        new = self.heads_of(action)
        prev, nxt = self._neighbours(heads)
        d = self.distances
        saved = d[prev, heads] + d[heads, nxt] - d[prev, new] - d[new, nxt]
        if self.node_cost_m is not None:
            saved = saved - (self.node_cost_m[new] - self.node_cost_m[heads])
        return saved / self._unit

    # ------------------------------------------------------------------ acting and learning

    def all_action_rewards(self, state: np.ndarray) -> np.ndarray:
        """(B, K) states -> (B, K, n_max) rewards of every candidate head of every chooser (padding: 0)."""
        heads = self.heads_of(state)
        prev, nxt = self._neighbours(heads)
        d = self.distances
        cand = self.member_idx[None]  # (1, K, n_max)
        stay = d[prev, heads] + d[heads, nxt]
        saved = stay[..., None] - d[prev[..., None], cand] - d[cand, nxt[..., None]]
        if self.node_cost_m is not None:
            saved = saved - (self.node_cost_m[cand] - self.node_cost_m[heads][..., None])
        return np.where(self.valid[None], saved, 0.0) / self._unit

    def _encode(self, state: np.ndarray) -> torch.Tensor:
        """(B, K) local positions -> (K, B, K + 1) indices of the ones in each chooser's input.

        The input of chooser i is [local one-hot S_Li (n_max) | global one-hot S_G (K n_max)]; index 0 of the
        last axis is the local one, indices 1..K the global ones (the same for every chooser).
        """
        b, k, n = len(state), self.k, self.n_max
        s = torch.from_numpy(np.ascontiguousarray(state))
        global_idx = n + torch.arange(k)[None, :] * n + s  # (B, K)
        local_idx = s.T[:, :, None]  # (K, B, 1)
        return torch.cat([local_idx, global_idx[None].expand(k, b, k)], dim=2)

    def greedy(self, state: np.ndarray | None = None) -> np.ndarray:
        """(K,) greedy local choices of every chooser in ``state`` (default: the current state)."""
        s = self.state if state is None else state
        with torch.no_grad():
            q = self._q(self.online, s[None])[:, 0]
        return masked_argmax(q, self._valid_t).numpy()

    def preferences(self) -> np.ndarray:
        """(N,) the Q-value each chooser gives, in the present state (its last joint choice; between CHP
        phases the sinks the game settled on), to choosing each node of its cluster as the sink; NaN for a
        node that is not a sink candidate (the radio range).

        One forward pass of the online network for the one state, under ``torch.inference_mode``: it draws
        no random number and changes no state, so reading it leaves the game's results as they were. Kept
        until the network learns or the state moves (a NOP phase reads it once)."""
        key = (self.learn_steps, self.state.tobytes())
        if self._preferences is None or self._preferences[0] != key:
            with torch.inference_mode():
                q = self._q(self.online, self.state[None])[:, 0].numpy()  # (K, n_max)
            out = np.full(self.scenario.num_sensors, np.nan)
            out[self.member_idx[self.valid]] = q[self.valid]
            out.flags.writeable = False
            self._preferences = (key, out)
        return self._preferences[1]

    def ranked_moves(self, heads: np.ndarray, per_chooser: int, limit: int) -> list[tuple[int, int]]:
        """(cluster, node) moves away from ``heads`` (K node indices): each chooser's ``per_chooser`` best
        other sinks by its Q-values in that state, then the ``limit`` moves with the largest Q advantage
        over the chooser's present sink, best first; candidates only (the radio range)."""
        state = self.local_index(heads)
        with torch.no_grad():
            q = self._q(self.online, state[None])[:, 0].numpy()  # (K, n_max)
        advantage = np.where(self.valid, q - q[np.arange(self.k), state][:, None], -np.inf)
        advantage[np.arange(self.k), state] = -np.inf
        moves = []
        for i in range(self.k):
            for j in np.argsort(-advantage[i], kind="stable")[:per_chooser]:
                if np.isfinite(advantage[i, j]):
                    moves.append((float(advantage[i, j]), i, int(self.member_idx[i, j])))
        moves.sort(key=lambda m: -m[0])
        return [(i, node) for _, i, node in moves[:limit]]

    def step(self, train: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """One CHP epoch: every chooser decides once (ε-greedy), the joint choice becomes the new state.

        Returns (new heads (K,) node indices, greedy heads (K,) node indices for the state before the move).
        """
        greedy = self.greedy()
        action = greedy.copy()
        if train:
            explore = self.rng.random(self.k) >= self.epsilon.value
            for i in np.flatnonzero(explore):
                if self.restricted:
                    action[i] = self.rng.choice(np.flatnonzero(self.valid[i]))
                else:
                    action[i] = self.rng.integers(self.sizes[i])
            self.memory.add(state=self.state, action=action)
            self.env_steps += self.k
            if len(self.memory) >= min(self.LEARNING_STARTS, self._params.memory_capacity):
                self.learn()
            self.epsilon.advance(self.k)  # epsilon_dis applies per chooser decision (see Model notes)
        self.state = action
        return self.heads_of(action), self.heads_of(greedy)

    def learn(self) -> float:
        """One TD step for all K choosers: y_i = r_i + γ max_a' Q_target_i(s', a'), with s' = a.

        With ``all_actions`` every candidate head j of chooser i is updated, y_ij = r_i(s, j) + γ V_i(s'):
        the CHP knows the NOP's order, so it can price every candidate, not only the one it tried.
        """
        p = self._params
        batch = self.memory.sample(p.batch_size, self.rng)
        s, a = batch["state"], batch["action"]
        xs, xn = self._encode(s), self._encode(a)
        mask = self._valid_t[:, None, :].expand(self.k, len(s), self.n_max)
        with torch.no_grad():
            q_next = self.target(xn)
            if self.double_q:
                a_star = masked_argmax(self.online(xn), mask)
                v_next = q_next.gather(2, a_star[..., None])[..., 0]
            else:
                v_next = masked_max(q_next, mask)
        if self.all_actions:
            r_all = torch.from_numpy(self.all_action_rewards(s).transpose(1, 0, 2).astype(np.float32))
            y = r_all + p.gamma * v_next[..., None]  # (K, B, n_max)
            q = self.online(xs)
            if self._all_valid:  # q[mask] is every element in order: the same loss without the gathers
                loss = torch.nn.functional.smooth_l1_loss(q.reshape(-1), y.reshape(-1))
            else:
                loss = torch.nn.functional.smooth_l1_loss(q[mask], y[mask])
        else:
            r = torch.from_numpy(self.marginal_rewards(s, a).T.astype(np.float32))  # (K, B)
            y = r + p.gamma * v_next
            q = self.online(xs).gather(2, torch.from_numpy(a.T.copy())[..., None])[..., 0]
            loss = torch.nn.functional.smooth_l1_loss(q, y)
        return self.apply_loss(loss)
