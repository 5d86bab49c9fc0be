"""The navigation order processor (NOP, section 4.2): one agent orders the visits to the K sinks.

State: the paper's one-hot of the UAV's current position, plus the set of clusters already visited (the
one-hot alone is not Markov for a tour). Action: the next cluster; visited clusters are masked out of the
argmax and of the TD target. Reward: eq (12), ``P_flight / d`` (option ``"paper"``), or ``-d / d_mean``
(option ``"negative_distance"``, the default; see the README's Model notes). The last move also flies back
to the start, and its reward includes that leg.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from core.agents.networks import DeepQLearner, QNetwork, masked_argmax, masked_max
from core.agents.replay import ReplayBuffer
from core.agents.schedule import AnnealedEpsilon
from core.model.params import AgentParams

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


class NavigationOrderEnv(gym.Env):
    """One episode = one closed tour through K sinks, given their (K+1, K+1) distance matrix.

    Index K of the matrix is the start: the base station, or (no base station) cluster 0's sink, in which
    case cluster 0 counts as visited from the start and K-1 moves remain.

    Observation: float32 (2K+1,) = one-hot position over K clusters + start, then the visited mask (K,).
    ``info["action_mask"]``: int8 (K,), 1 where the cluster is still to visit.
    """

    metadata = {"render_modes": []}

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
        self.power_ratio = power_ratio
        self.observation_space = spaces.Box(0.0, 1.0, shape=(2 * self.k + 1,), dtype=np.float32)
        self.action_space = spaces.Discrete(self.k)
        self.set_distances(d)
        self._pos = self.k
        self._visited = np.zeros(self.k, dtype=bool)

    def set_distances(self, distances: np.ndarray) -> None:
        """New sink positions (the CHP moved heads); the scale is the mean off-diagonal leg."""
        self.distances = np.asarray(distances, dtype=float)
        k1 = self.k + 1
        off = self.distances[~np.eye(k1, dtype=bool)]
        self.scale = float(off.mean()) if off.size and off.mean() > 0 else 1.0

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._visited = np.zeros(self.k, dtype=bool)
        if self.has_base:
            self._pos = self.k
        else:
            self._pos = 0
            self._visited[0] = True
        return self._obs(), self._info()

    def step(self, action):
        a = int(action)
        if not (0 <= a < self.k) or self._visited[a]:
            # Not reachable by a masked agent: penalise, stay put, so random probing cannot corrupt a tour.
            return (
                self._obs(),
                float(-2.0 * self.distances.max() / self.scale),
                False,
                False,
                {**self._info(), "invalid_action": True},
            )
        d = self.distances[self._pos, a]
        self._visited[a] = True
        self._pos = a
        terminated = bool(self._visited.all())
        reward = float(leg_reward(d, self.reward_mode, self.scale, self.power_ratio))
        if terminated:
            reward += float(
                leg_reward(self.distances[a, self.k], self.reward_mode, self.scale, self.power_ratio)
            )
        return self._obs(), reward, terminated, False, self._info()

    def _obs(self) -> np.ndarray:
        obs = np.zeros(2 * self.k + 1, dtype=np.float32)
        obs[self._pos] = 1.0
        obs[self.k + 1 :] = self._visited
        return obs

    def _info(self) -> dict:
        return {"action_mask": (~self._visited).astype(np.int8)}

    # ------------------------------------------------------------------ helpers for the learner

    def position_index(self) -> int:
        """Row of the current position in ``distances`` (K = the base station)."""
        return self._pos


class NavigationOrderProcessor(DeepQLearner):
    """The NOP's learner: a (Dueling) DQN with replay and a target network, ε-greedy on the tour MDP.

    ``run_episodes(n)`` flies n tours in lockstep (one batched forward per move for all n) and takes one
    learning step per move. The replay stores (position, next cluster, visited-before, last-move flag);
    rewards are recomputed from the current sink distances when a batch is drawn, so transitions stay
    valid after the CHP moves a sink or the user changes the UAV.
    """

    def __init__(
        self,
        env: NavigationOrderEnv,
        params: AgentParams,
        epsilon: AnnealedEpsilon,
        rng: np.random.Generator,
        double_q: bool = False,
        train_every: int = 1,
    ) -> None:
        self.env = env
        self.params = params
        self.epsilon = epsilon
        self.rng = rng
        self.double_q = double_q
        self.train_every = train_every
        k = env.k
        self.k = k
        self.online = QNetwork(2 * k + 1, k, params.hidden, params.dueling)
        self.target = QNetwork(2 * k + 1, k, params.hidden, params.dueling)
        self.target.load_state_dict(self.online.state_dict())
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=params.learning_rate, foreach=True)
        self.memory = ReplayBuffer(
            params.memory_capacity,
            {"pos": ((), np.int64), "action": ((), np.int64), "visited": ((k,), bool), "last": ((), bool)},
        )
        self.learn_steps = 0
        self.env_steps = 0
        self._moves = 0
        self.last_loss = float("nan")

    # ------------------------------------------------------------------ acting

    def _encode(self, pos: np.ndarray, visited: np.ndarray) -> torch.Tensor:
        """(B,) positions (K = start) and (B, K) visited masks -> (B, 2K+1) observations."""
        b = len(pos)
        x = np.zeros((b, 2 * self.k + 1), dtype=np.float32)
        x[np.arange(b), pos] = 1.0
        x[:, self.k + 1 :] = visited
        return torch.from_numpy(x)

    def run_episodes(self, n: int = 1, train: bool = True) -> np.ndarray:
        """Fly ``n`` tours in lockstep. ``train``: ε-greedy, store and learn; else greedy, no learning.

        Returns (n, K) visiting orders (cluster indices; with no base station each starts with cluster 0).
        """
        env, k = self.env, self.k
        pos = np.full(n, k if env.has_base else 0, dtype=np.int64)
        visited = np.zeros((n, k), dtype=bool)
        if not env.has_base:
            visited[:, 0] = True
        moves = k - int(visited[0].sum())
        orders = np.zeros((n, k), dtype=np.int64)
        col = k - moves
        rows = np.arange(n)
        for t in range(moves):
            mask = torch.from_numpy(~visited)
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
            visited = visited.copy()
            visited[rows, action] = True
            pos = action
            if train:
                self._moves += 1
                if self._moves % self.train_every == 0 and len(self.memory) >= self.params.batch_size:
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
        p = self.params
        batch = self.memory.sample(p.batch_size, self.rng)
        pos, act, visited, last = batch["pos"], batch["action"], batch["visited"], batch["last"]
        env = self.env
        r = leg_reward(env.distances[pos, act], env.reward_mode, env.scale, env.power_ratio)
        r = r + np.where(
            last, leg_reward(env.distances[act, self.k], env.reward_mode, env.scale, env.power_ratio), 0.0
        )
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
