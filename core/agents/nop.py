"""The navigation order processor (NOP, section 4.2): one agent orders the visits to the K sinks.

The tour MDP is defined once, in ``TourEnv``: n tours flown in lockstep (a vectorised environment, as
Gymnasium's vector envs and rl4co batch theirs). State: the paper's one-hot of the UAV's current position,
plus the set of clusters already visited (the one-hot alone is not Markov for a tour). Action: the next
cluster; visited clusters are masked out of the argmax and of the TD target. Reward: eq (12),
``P_flight / d`` (option ``"paper"``), or ``-d / d_mean`` (option ``"negative_distance"``, the default; see
docs/model-notes.md). The last move also flies back to the start, and its reward includes that leg.
"""

from __future__ import annotations

import numpy as np
import torch

from core.agents.networks import Adam, DeepQLearner, QNetwork, masked_argmax, masked_max
from core.agents.replay import ReplayBuffer
from core.agents.schedule import AnnealedEpsilon
from core.model.energy import flight_power
from core.model.params import AgentParams, UavParams

NOP_REWARDS = ("negative_distance", "paper")


def leg_reward(d: np.ndarray, mode: str, scale: float, power_ratio: float = 1.0) -> np.ndarray:
    """Reward of flying legs of length ``d`` (any shape, instance units).

    ``negative_distance``: -d / scale. ``paper``: eq (12), P_flight / d, written as
    power_ratio * scale / d so that it is O(1) (power_ratio = P_flight / P_flight of the default UAV).
    """
    d = np.asarray(d, dtype=float)
    if mode == "negative_distance":
        return -d / scale
    return power_ratio * scale / np.maximum(d, 1e-3 * scale)


def power_ratio(uav: UavParams) -> float:
    """P_flight of ``uav`` over that of the default UAV (the scale of eq (12)'s reward)."""
    return flight_power(uav) / flight_power(UavParams())


class TourEnv:
    """n closed tours through K sinks flown in lockstep, given the sinks' (K+1, K+1) distance matrix.

    Index K of the matrix is the start: the base station, or (no base station) cluster 0's sink, in which
    case cluster 0 counts as visited from the start and K-1 moves remain. ``reset(n)`` starts n tours;
    ``step(actions)`` moves each to its next cluster and returns the (n,) rewards; a tour is done after
    ``moves`` steps. ``rewards`` is the reward function itself (the replay recomputes stored moves with it).

    Observation of a tour: float32 (2K+1,) = one-hot position over K clusters + start, then the visited
    mask (K,). ``action_mask()``: (n, K) True where the cluster is still to visit.
    """

    def __init__(
        self,
        distances: np.ndarray,
        has_base: bool = True,
        reward: str = "negative_distance",
        power_ratio: float = 1.0,
    ) -> None:
        d = np.asarray(distances, dtype=float)
        if d.ndim != 2 or d.shape[0] != d.shape[1] or d.shape[0] < 3:
            raise ValueError(f"distances must be a (K+1, K+1) matrix with K >= 2, got shape {d.shape}")
        if reward not in NOP_REWARDS:
            raise ValueError(f"reward must be one of {NOP_REWARDS}, got {reward!r}")
        self.k = d.shape[0] - 1
        self.has_base = has_base
        self.reward_mode = reward
        self.power_ratio = float(power_ratio)
        self.set_distances(d)
        self.reset(0)

    @property
    def moves(self) -> int:
        """Steps in one tour: K, or K-1 without a base station (cluster 0 is the start)."""
        return self.k if self.has_base else self.k - 1

    def set_distances(self, distances: np.ndarray) -> None:
        """New sink positions (the CHP moved heads); the scale is the mean off-diagonal leg."""
        self.distances = np.asarray(distances, dtype=float)
        k1 = self.k + 1
        off = self.distances[~np.eye(k1, dtype=bool)]
        self.scale = float(off.mean()) if off.size and off.mean() > 0 else 1.0

    def set_power_ratio(self, ratio: float) -> None:
        """P_flight over that of the default UAV (the UAV changed; only the paper's reward uses it)."""
        self.power_ratio = float(ratio)

    # ------------------------------------------------------------------ the MDP

    def reset(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Start ``n`` tours; returns their (n,) positions (K = the start) and (n, K) visited masks."""
        self.pos = np.full(n, self.k if self.has_base else 0, dtype=np.int64)
        self.visited = np.zeros((n, self.k), dtype=bool)
        if not self.has_base:
            self.visited[:, 0] = True
        self.steps = 0
        return self.pos, self.visited

    def action_mask(self) -> np.ndarray:
        """(n, K) True where a tour may go next (the clusters it has not visited)."""
        return ~self.visited

    def step(self, actions: np.ndarray) -> np.ndarray:
        """Move every tour to its next cluster; returns the (n,) rewards (the last move's includes the leg
        back to the start). Raises ValueError for a visited cluster or a finished tour."""
        a = np.asarray(actions, dtype=np.int64)
        rows = np.arange(len(a))
        if self.steps >= self.moves:
            raise ValueError("the tours are complete: reset first")
        if a.shape != self.pos.shape or np.any((a < 0) | (a >= self.k)) or self.visited[rows, a].any():
            raise ValueError("every action must be a cluster its tour has not visited")
        last = self.steps == self.moves - 1
        reward = self.rewards(self.pos, a, np.full(len(a), last))
        self.visited = self.visited.copy()
        self.visited[rows, a] = True
        self.pos = a
        self.steps += 1
        return reward

    def rewards(self, pos: np.ndarray, action: np.ndarray, last: np.ndarray) -> np.ndarray:
        """(B,) rewards of the moves ``pos -> action`` at the current sinks (``last``: it ends a tour)."""
        d = self.distances
        r = leg_reward(d[pos, action], self.reward_mode, self.scale, self.power_ratio)
        return r + np.where(
            last, leg_reward(d[action, self.k], self.reward_mode, self.scale, self.power_ratio), 0.0
        )

    def observe(self, pos: np.ndarray, visited: np.ndarray) -> np.ndarray:
        """(B,) positions and (B, K) visited masks -> (B, 2K+1) float32 observations."""
        b = len(pos)
        x = np.zeros((b, 2 * self.k + 1), dtype=np.float32)
        x[np.arange(b), pos] = 1.0
        x[:, self.k + 1 :] = visited
        return x

    # ------------------------------------------------------------------ state

    def state_dict(self) -> dict:
        return {
            "distances": self.distances.copy(),
            "scale": self.scale,
            "power_ratio": self.power_ratio,
            "pos": self.pos.copy(),
            "visited": self.visited.copy(),
            "steps": self.steps,
        }

    def load_state_dict(self, state: dict) -> None:
        self.distances = np.array(state["distances"], dtype=float)
        self.scale = float(state["scale"])
        self.power_ratio = float(state["power_ratio"])
        self.pos = np.array(state["pos"], dtype=np.int64)
        self.visited = np.array(state["visited"], dtype=bool)
        self.steps = int(state["steps"])


class NavigationOrderProcessor(DeepQLearner):
    """The NOP's learner: a (Dueling) DQN with replay and a target network, ε-greedy on ``TourEnv``.

    ``run_episodes(n)`` flies n tours in lockstep (one batched forward per move for all n) and takes one
    learning step per move. The replay stores (position, next cluster, visited-before, last-move flag);
    rewards are recomputed with ``TourEnv.rewards`` at the current sinks when a batch is drawn, so
    transitions stay valid after the CHP moves a sink or the user changes the UAV.
    """

    def __init__(
        self,
        env: TourEnv,
        params: AgentParams,
        epsilon: AnnealedEpsilon,
        rng: np.random.Generator,
        double_q: bool = False,
        train_every: int = 1,
    ) -> None:
        self.env = env
        self.epsilon = epsilon
        self.rng = rng
        self.double_q = double_q
        self.train_every = train_every
        k = env.k
        self.k = k
        self.online = QNetwork(2 * k + 1, k, params.hidden, params.dueling)
        self.target = QNetwork(2 * k + 1, k, params.hidden, params.dueling)
        self.target.load_state_dict(self.online.state_dict())
        self.optimizer = Adam(self.online.parameters(), lr=params.learning_rate, foreach=True)
        self.set_params(params)
        self.memory = ReplayBuffer(
            params.memory_capacity,
            {"pos": ((), np.int64), "action": ((), np.int64), "visited": ((k,), bool), "last": ((), bool)},
        )
        self.learn_steps = 0
        self.env_steps = 0
        self._moves = 0
        self.last_loss = float("nan")

    # ------------------------------------------------------------------ the game's entry points

    def begin_phase(self, head_distances: np.ndarray) -> None:
        """A NOP phase starts with the CHP's sinks, as their (K+1, K+1) ``Scenario.head_distances``."""
        self.env.set_distances(head_distances)

    def set_uav(self, uav: UavParams) -> None:
        """The UAV changed: the paper's reward (eq 12) scales with its flight power."""
        self.env.set_power_ratio(power_ratio(uav))

    # ------------------------------------------------------------------ acting

    def _encode(self, pos: np.ndarray, visited: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(self.env.observe(pos, visited))

    def run_episodes(self, n: int = 1, train: bool = True) -> np.ndarray:
        """Fly ``n`` tours in lockstep. ``train``: ε-greedy, store and learn; else greedy, no learning.

        Returns (n, K) visiting orders (cluster indices; with no base station each starts with cluster 0).
        """
        env, k = self.env, self.k
        pos, visited = env.reset(n)
        moves = env.moves
        orders = np.zeros((n, k), dtype=np.int64)
        col = k - moves
        for t in range(moves):
            mask = torch.from_numpy(env.action_mask())
            with torch.no_grad():
                action = masked_argmax(self.online(self._encode(pos, visited)), mask).numpy()
            if train:
                explore = self.rng.random(n) >= self.epsilon.value
                if explore.any():
                    scores = torch.from_numpy(self.rng.random((int(explore.sum()), k)))
                    action[explore] = masked_argmax(scores, mask[torch.from_numpy(explore)]).numpy()
                last = t == moves - 1
                self.memory.add_batch(pos=pos, action=action, visited=visited, last=np.full(n, last))
                self.env_steps += n
            orders[:, col + t] = action
            env.step(action)
            pos, visited = env.pos, env.visited
            if train:
                self._moves += 1
                if self._moves % self.train_every == 0 and len(self.memory) >= self._params.batch_size:
                    self.learn()
        if train:
            self.epsilon.advance(n)  # epsilon_dis applies per NOP epoch = per tour (see Model notes)
        return orders

    def greedy_order(self) -> np.ndarray:
        """(K,) the order the current network flies with no exploration."""
        return self.run_episodes(1, train=False)[0]

    # ------------------------------------------------------------------ learning

    def learn(self) -> float:
        """One TD step on a replay minibatch: y = r + γ max_{a' unvisited} Q_target(s', a')."""
        p = self._params
        batch = self.memory.sample(p.batch_size, self.rng)
        pos, act, visited, last = batch["pos"], batch["action"], batch["visited"], batch["last"]
        r = self.env.rewards(pos, act, last)
        next_visited = visited.copy()
        next_visited[np.arange(len(act)), act] = True
        s = self._encode(pos, visited)
        s_next = self._encode(act, next_visited)
        next_mask = torch.from_numpy(~next_visited)
        with torch.no_grad():
            q_next_target = self.target(s_next)
            if self.double_q:
                a_star = masked_argmax(self.online(s_next), next_mask)
                v_next = q_next_target.gather(1, a_star[:, None])[:, 0]
            else:
                v_next = masked_max(q_next_target, next_mask)
            y = torch.from_numpy(r.astype(np.float32)) + p.gamma * v_next * torch.from_numpy(~last)
        q = self.online(s).gather(1, torch.from_numpy(act)[:, None])[:, 0]
        loss = torch.nn.functional.smooth_l1_loss(q, y)
        return self.apply_loss(loss)

    # ------------------------------------------------------------------ state

    def state_dict(self) -> dict:
        return {
            **self._learner_state(),
            "moves": self._moves,
            "train_every": self.train_every,
            "env": self.env.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self._load_learner_state(state)
        self._moves = int(state["moves"])
        self.train_every = int(state["train_every"])
        self.env.load_state_dict(state["env"])
