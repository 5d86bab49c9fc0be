"""The Stackelberg game between the CHP and the NOP (section 4.3), as an importable, steppable loop.

A game round is a CHP phase (the visiting order fixed, the K choosers train until their greedy route stops
improving) followed by a NOP phase (the sinks fixed, the NOP trains for its share of the epoch budget).
Each partner hands the other its result: the CHP its sinks, the NOP its visiting order. The game ends at a
Nash equilibrium (neither partner's utility changed by more than ``tolerance`` over a round) or when the
NOP's epoch budget is spent; with ``restart_at_equilibrium`` it plays on from a perturbed copy of the best
route while budget is left. With ``local_search`` each partner's answer is finished by local search
(``core.routing.localsearch``): the learners propose, the local search polishes, the game keeps the best. The
baselines of section 5.1 are the same loop with the CHP switched off and the sinks fixed to the central nodes.

``step()`` runs one epoch and publishes a ``Snapshot`` to every listener; ``post()`` (thread-safe) queues a
command that is applied before the next epoch; ``run()`` loops until done, honouring Pause/Resume/Stop.
"""

from __future__ import annotations

import contextlib
import dataclasses
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import torch

from core.agents.attention_nop import LARGE_FROM_CLUSTERS, AttentionNOP, zero_shot
from core.agents.chp import ClusterHeadProcessor, check_paper_size
from core.agents.map_chp import MapClusterHeadProcessor
from core.agents.networks import TRAINABLE_WHILE_RUNNING
from core.agents.nop import NavigationOrderProcessor, TourEnv, power_ratio
from core.agents.schedule import AnnealedEpsilon
from core.algorithms import algorithm
from core.game.events import (
    HISTORY_FIELDS,
    Command,
    History,
    HistoryView,
    Pause,
    PlayOn,
    ReportPreferences,
    Resume,
    SetAgentParam,
    SetEpsilonGrowth,
    SetFlightHeight,
    SetLearningRate,
    SetSensorWeight,
    SetUavParams,
    SetWind,
    Snapshot,
    StepRound,
    Stop,
)
from core.game.lookahead import Entry, ReplyLookahead, SinkLookahead, exact_sinks, repriced, sortie_reply
from core.model.params import AgentParams, GameParams, UavParams
from core.model.scenario import Scenario
from core.model.wind import in_wind
from core.routing.localsearch import descend, double_bridge, improve_order
from core.routing.objective import RouteObjective

FINISH_FROM_CLUSTERS = LARGE_FROM_CLUSTERS
"""From this many clusters on, a game with local search ends with its finish (``finish_kicks``, Model note
37): cluster reinsertion in still air too, then an iterated local search."""
FINISH_KICKS_PER_CLUSTER = 2
"""The finish's double-bridge kicks per cluster (chosen on validation instances, Model note 37) ..."""
FINISH_MAX_KICKS = 400
"""... and at most this many (a kick's descent costs about K^2: 2-opt and Or-opt over every stop, then
cluster reinsertion; about 0.5 s a kick at 500 clusters)."""


def finish_kicks(clusters: int) -> int:
    """The kicks of a game's finish at ``clusters`` clusters: none below ``FINISH_FROM_CLUSTERS``."""
    if clusters < FINISH_FROM_CLUSTERS:
        return 0
    return min(FINISH_KICKS_PER_CLUSTER * clusters, FINISH_MAX_KICKS)


Listener = Callable[[Snapshot], None]


@dataclass(frozen=True)
class GameResult:
    """The best route the game found, and how it got there."""

    algo: str
    heads: np.ndarray
    """(K,) node index of each cluster's sink."""
    order: np.ndarray
    """(K,) visiting order (cluster indices)."""
    tour_length: float
    """Horizontal closed-tour length, in the instance's distance convention."""
    flight_length_m: float
    energy_j: float
    epochs: int
    chp_epochs: int
    nop_epochs: int
    rounds: int
    equilibrium: bool
    """The game reached a Nash equilibrium (at least once, when it plays on from perturbed ones)."""
    equilibria: int
    """Nash equilibria reached (more than one only with ``restart_at_equilibrium``)."""
    wall_s: float
    env_steps: int
    history: HistoryView


class StackelbergGame:
    """The CHP/NOP game on one scenario. Build it, then ``run()`` or drive it with ``step()``.

    Args:
        scenario: the instance.
        algo: one of ``core.algorithms.RL_ALGORITHMS`` ("gf-dqn", "gf-dueling", or the baselines "dqn",
            "dueling").
        seed: seeds every random choice of this game (numpy Generator and the network initialisation).
        uav, game, chp, nop: parameters; ``chp``/``nop`` default to Table 1 for the algorithm.
        initial_order: the random visiting order the CHP starts from (default: drawn from the seed; with the
            attention NOP, its zero-shot order: ``core.agents.attention_nop.zero_shot``).
    """

    def __init__(
        self,
        scenario: Scenario,
        algo: str = "gf-dueling",
        seed: int = 0,
        *,
        uav: UavParams | None = None,
        game: GameParams | None = None,
        chp: AgentParams | None = None,
        nop: AgentParams | None = None,
        initial_order: np.ndarray | None = None,
    ) -> None:
        spec = algorithm(algo, rl=True)
        self.algo = algo
        self.plays_chp = spec.plays_chp
        self.attention = spec.nop == "attention"
        self.seed = seed
        self.uav = uav or UavParams()
        # In a wind every length the game compares is a planning length (core.model.wind).
        scenario = in_wind(scenario, self.uav)
        self.scenario = scenario
        self.params = spec.check_game(game or spec.game_params())
        self.chp_params = chp or spec.game_chp()
        self.nop_params = nop or spec.nop_defaults()
        self.rng = np.random.default_rng(seed)
        self._commands: queue.Queue[Command] = queue.Queue()
        self._listeners: list[Listener] = []
        k = scenario.num_clusters
        r = self.params.rounds
        self.eps_chp = AnnealedEpsilon(self.chp_params.epsilon_start, self.chp_params.epsilon_growth, r)
        self.eps_nop = AnnealedEpsilon(self.nop_params.epsilon_start, self.nop_params.epsilon_growth, r)
        # Battery sorties, fleet, radio range and sensor weight: what a route costs (core.routing.objective).
        if self.plays_chp and self.params.chp_network == "paper":
            check_paper_size(scenario, self.chp_params.hidden)  # before anything large is built
        self.objective = RouteObjective(scenario, self.uav, self.params)
        self.heads = self.objective.central.copy()
        start_route = None
        if initial_order is None and self.attention:
            start_route = self._zero_shot_route()
            order = start_route[1]
        elif initial_order is None:
            order = self.rng.permutation(k) if self.plays_chp else np.arange(k)
            if not scenario.has_base:  # a cycle is rooted at cluster 0
                order = np.concatenate([[0], order[order != 0]])
        else:
            order = np.asarray(initial_order, dtype=np.int64)
        self.order = order
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            chp_class = MapClusterHeadProcessor if self.params.chp_network == "map" else ClusterHeadProcessor
            self.chp = (
                chp_class(
                    scenario,
                    self.chp_params,
                    self.eps_chp,
                    self.rng,
                    self.params.double_q,
                    self.params.chp_all_actions,
                    candidates=self.objective.mask if self.objective.restricted else None,
                    node_cost_m=self.objective.node_cost_m,
                    initial_heads=self.heads,
                )
                if self.plays_chp
                else None
            )
            if self.attention:
                self.nop = AttentionNOP(scenario, self.nop_params, self.eps_nop, self.rng, seed=seed)
            else:
                env = TourEnv(
                    scenario.head_distances(self.heads),
                    scenario.has_base,
                    self.params.nop_reward,
                    power_ratio(self.uav),
                )
                self.nop = NavigationOrderProcessor(
                    env, self.nop_params, self.eps_nop, self.rng, self.params.double_q
                )
        self.history = History()
        self._best_energy: dict[str, object] = {}  # a cache (key -> energy), not state: never checkpointed
        self.best_heads, self.best_order = self.heads.copy(), self.order.copy()
        self.best_length = scenario.tour_length(self.heads, self.order)
        self.best_cost = self.objective.cost(self.heads, self.order, self.best_length)
        if start_route is not None:
            cost = self.objective.cost(*start_route)
            if cost < self.best_cost:
                self.best_heads, self.best_order, self.best_length = start_route
                self.best_cost = cost
        self.round = 0
        self.phase: Literal["CHP", "NOP"] = "CHP"
        self.epoch = self.chp_epochs = self.nop_epochs = 0
        self.equilibrium = False
        self.equilibria = 0
        self.done = False
        self.paused = False
        self.error: str | None = None
        self.notice: str | None = None
        self._pause_at_round_end = False
        self.report_preferences = False
        """Fill ``Snapshot.chp_preferences`` (``ReportPreferences``: user-interface state, not saved)."""
        self._running = False
        """True while ``run`` plays (``step`` then honours a Pause applied with its commands)."""
        self._utilities: list[tuple[float, float]] = []
        self.chp_utility = self.nop_utility = float("nan")
        self._t0: float | None = None
        self._wall = 0.0
        self._rate = (time.perf_counter(), 0, 0.0)  # (time, env steps, steps/s)
        self.lookahead: SinkLookahead | ReplyLookahead | None = None
        """The CHP phase's look-ahead while it runs (``core.game.lookahead``); None while it does not."""
        self._phase_best: Entry | None = None
        """The phase's cheapest route so far (cost, heads, order); None before the phase priced one."""
        self._window: list[float] = []
        """The CHP phase's greedy tour lengths, for its convergence test."""
        self._candidates: dict[str, tuple[float, np.ndarray]] = {}
        """CHP sink sets seen in the phase (hex of the heads -> (length, heads)), for the look-ahead."""
        self._phase_epochs = 0
        self.finish_left: int | None = None
        """Kicks left in the game's finish while it plays (``_finish_step``); None before (and after) it."""
        self._begin_round()

    # ------------------------------------------------------------------ public API

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(snapshot)`` after every epoch (from the training thread)."""
        self._listeners.append(listener)

    def post(self, command: Command) -> None:
        """Queue a command (any thread); the game applies it before its next epoch."""
        self._commands.put(command)

    @property
    def nop_epochs_per_round(self) -> int:
        return max(1, self.params.nop_epochs // self.params.rounds)

    @property
    def env_steps(self) -> int:
        return self.nop.env_steps + (self.chp.env_steps if self.chp else 0)

    def step(self) -> bool:
        """Apply queued commands, then run one epoch of the partner in turn. Returns False once done.

        ``step`` always runs its epoch (a caller stepping by hand decides when); ``run`` honours Pause.
        """
        self._apply_commands()
        if self.done:
            return False
        if self._running and self.paused:
            # A Pause that arrived after ``run`` last read the queue: the snapshot just published says
            # "paused", so no epoch may follow it (else the page would say "paused" one epoch early).
            return True
        if self._t0 is None:
            self._t0 = time.perf_counter() - self._wall
        if self.finish_left is not None:
            self._finish_step()  # no epoch: one kick of the finish per call (a Pause between)
        elif self.phase == "CHP" and isinstance(self.lookahead, ReplyLookahead):
            self._lookahead_step()  # no epoch: the learners' look-ahead, one step per call (a Pause between)
        elif self.phase == "CHP" and isinstance(self.lookahead, SinkLookahead):
            self._anticipate_step()  # no epoch: the local search's look-ahead, a share per call
        elif self.phase == "CHP":
            self._chp_epoch()
        else:
            self._nop_epoch()
        self._wall = time.perf_counter() - self._t0
        self._publish()
        return not self.done

    def run(self, max_epochs: int | None = None, time_limit_s: float | None = None) -> GameResult:
        """Step until done (or ``max_epochs`` more epochs, or ``time_limit_s``), waiting while paused."""
        start = time.perf_counter()
        self._running = True
        try:
            return self._run(start, max_epochs, time_limit_s)
        finally:
            self._running = False

    def _run(self, start: float, max_epochs: int | None, time_limit_s: float | None) -> GameResult:
        ran = 0
        while not self.done:
            if max_epochs is not None and ran >= max_epochs:
                break
            if time_limit_s is not None and time.perf_counter() - start >= time_limit_s:
                break
            self._apply_commands()  # a Pause posted during the last epoch stops the very next one
            if self.done:
                break
            if self.paused:
                with contextlib.suppress(queue.Empty):
                    self._apply(self._commands.get(timeout=0.05))
                self._t0 = None  # time spent paused does not count as training time
                continue
            epoch = self.epoch
            self.step()
            ran += int(self.epoch != epoch)
        return self.result()

    def result(self) -> GameResult:
        s = self.scenario
        return GameResult(
            algo=self.algo,
            heads=self.best_heads.copy(),
            order=self.best_order.copy(),
            tour_length=float(self.best_length),
            flight_length_m=float(s.flight_length(self.best_heads, self.best_order)),
            energy_j=float(self.objective.uav_energy(self.best_heads, self.best_order, self.best_length)),
            epochs=self.epoch,
            chp_epochs=self.chp_epochs,
            nop_epochs=self.nop_epochs,
            rounds=self.round + (0 if self.done else 1),
            equilibrium=self.equilibria > 0,
            equilibria=self.equilibria,
            wall_s=self._wall,
            env_steps=self.env_steps,
            history=self.history.view(),
        )

    def snapshot(self) -> Snapshot:
        """An immutable picture of the game now."""
        now = time.perf_counter()
        t, steps, rate = self._rate
        if now - t >= 0.5:
            rate = (self.env_steps - steps) / (now - t)
            self._rate = (now, self.env_steps, rate)
        chp_lr = (self.chp.params if self.chp else self.chp_params).learning_rate
        kicks = finish_kicks(self.scenario.num_clusters)
        return Snapshot(
            scenario=self.scenario,
            uav=self.uav,
            algo=self.algo,
            round=self.round,
            partner=self.phase,
            epoch=self.epoch,
            chp_epochs=self.chp_epochs,
            nop_epochs=self.nop_epochs,
            nop_epoch_budget=self.params.nop_epochs,
            epsilon_chp=self.eps_chp.value,
            epsilon_nop=self.eps_nop.value,
            heads=self.heads.copy(),
            order=self.order.copy(),
            tour_length=self.scenario.tour_length(self.heads, self.order),
            best_heads=self.best_heads.copy(),
            best_order=self.best_order.copy(),
            best_tour_length=float(self.best_length),
            chp_utility=self.chp_utility,
            nop_utility=self.nop_utility,
            equilibrium=self.equilibria > 0,
            done=self.done,
            paused=self.paused,
            steps_per_s=rate,
            learning_rate_chp=chp_lr,
            learning_rate_nop=self.nop.params.learning_rate,
            epsilon_growth_chp=self.eps_chp.growth,
            epsilon_growth_nop=self.eps_nop.growth,
            history=self.history.view(),
            error=self.error,
            notice=self.notice,
            central_heads=self.objective.central.copy(),
            equilibria=self.equilibria,
            seed=self.seed,
            env_steps=self.env_steps,
            wall_s=self._wall,
            params=self.params,
            finish=None if self.finish_left is None else (kicks - self.finish_left, kicks),
            chp_preferences=self.chp.preferences() if self.report_preferences and self.chp else None,
        )

    def fail(self, message: str) -> None:
        """Mark the game as stopped by an error (the dashboard's training thread calls this)."""
        self.error = message
        self.done = True
        self._publish()

    # ------------------------------------------------------------------ state (torch-style)

    def state_dict(self) -> dict:
        """Everything needed to continue this game exactly; call it between two epochs.

        The values are the game's own (arrays and lists are not copied): serialise or copy them before the
        game steps on (``core.runs.checkpoint`` does). Not included: the constructor's arguments (build the
        game with them, then ``load_state_dict``), the user-interface state (paused, a pause pending at the
        round's end, error, notice), the command queue, the listeners and the wall-clock anchors (the
        training time so far is saved; the clock restarts from it).
        """
        return {
            "heads": self.heads,
            "order": self.order,
            "best_heads": self.best_heads,
            "best_order": self.best_order,
            "best_length": self.best_length,
            "best_cost": self.best_cost,
            "round": self.round,
            "phase": self.phase,
            "epoch": self.epoch,
            "chp_epochs": self.chp_epochs,
            "nop_epochs": self.nop_epochs,
            "equilibrium": self.equilibrium,
            "equilibria": self.equilibria,
            "done": self.done,
            "chp_utility": self.chp_utility,
            "nop_utility": self.nop_utility,
            "phase_best": self._phase_best,
            "window": self._window,
            "candidates": self._candidates,
            "phase_epochs": self._phase_epochs,
            "lookahead_steps": self.lookahead.steps if isinstance(self.lookahead, ReplyLookahead) else None,
            "anticipation": (
                _copied(self.lookahead.state_dict()) if isinstance(self.lookahead, SinkLookahead) else None
            ),
            "utilities": self._utilities,
            "finish_left": self.finish_left,
            "wall_s": self._wall,
            "rng": self.rng.bit_generator.state,
            "eps_chp": self.eps_chp.state_dict(),
            "eps_nop": self.eps_nop.state_dict(),
            "chp": None if self.chp is None else self.chp.state_dict(),
            "nop": self.nop.state_dict(),
            "history": {name: self.history.view().column(name) for name in HISTORY_FIELDS},
        }

    def load_state_dict(self, state: dict) -> None:
        """Continue from the ``state_dict()`` of a game built with the same arguments (the values are copied).

        Raises ValueError, before changing anything, if the state does not fit this game.
        """
        if (self.chp is None) != (state["chp"] is None):
            raise ValueError("the CHP state does not match the algorithm")
        history = History.from_columns(state["history"])
        if len(history) != state["epoch"]:
            raise ValueError(f"{len(history)} history rows for {state['epoch']} epochs")
        copy = _copied
        self.heads, self.order = copy(state["heads"]), copy(state["order"])
        self.best_heads, self.best_order = copy(state["best_heads"]), copy(state["best_order"])
        self.best_length = state["best_length"]
        self.best_cost = state.get("best_cost")  # absent from checkpoints before battery sorties
        if self.best_cost is None:
            self.best_cost = self.objective.cost(self.best_heads, self.best_order, self.best_length)
        self.round, self.phase, self.epoch = state["round"], state["phase"], state["epoch"]
        self.chp_epochs, self.nop_epochs = state["chp_epochs"], state["nop_epochs"]
        self.equilibrium, self.equilibria, self.done = (
            state["equilibrium"],
            state["equilibria"],
            state["done"],
        )
        self.chp_utility, self.nop_utility = state["chp_utility"], state["nop_utility"]
        self._phase_best = copy(state["phase_best"])
        self._window = copy(state["window"])
        self._candidates = copy(state["candidates"])
        self._phase_epochs = state["phase_epochs"]
        steps = state.get("lookahead_steps")  # absent before the learners' look-ahead
        anticipation = state.get("anticipation")  # absent before it was played in steps
        self.lookahead = (
            ReplyLookahead(steps)
            if steps is not None
            else SinkLookahead.from_state(copy(anticipation))
            if anticipation is not None
            else None
        )
        self._utilities = copy(state["utilities"])
        self.finish_left = state.get("finish_left")  # absent before the finish
        self._wall = state["wall_s"]
        self.rng.bit_generator.state = state["rng"]  # the learners share this generator object
        self.eps_chp.load_state_dict(state["eps_chp"])
        self.eps_nop.load_state_dict(state["eps_nop"])
        if self.chp is not None:
            self.chp.load_state_dict(state["chp"])
        self.nop.load_state_dict(state["nop"])
        self.history = history

    # ------------------------------------------------------------------ the two phases

    def _begin_round(self) -> None:
        self.lookahead = None
        self._phase_best = None
        self._window = []
        self._candidates = {}
        self._phase_epochs = 0
        if self.plays_chp:
            self.phase = "CHP"
            self.chp.begin_phase(self.order)
            self.eps_chp.restart(self.round)
            # The phase's answer is never worse than what it was handed (a best response includes "stay").
            self._consider(self.heads, self.order, self.scenario.tour_length(self.heads, self.order))
        else:
            self._begin_nop()

    def _begin_nop(self) -> None:
        self.phase = "NOP"
        self._phase_best = None
        self._phase_epochs = 0
        if self.attention:
            self.nop.begin_phase(self.heads, self.order)
        else:
            self.nop.begin_phase(self.scenario.head_distances(self.heads))
        self.eps_nop.restart(self.round)
        self._consider(self.heads, self.order, self.scenario.tour_length(self.heads, self.order))

    def _consider(self, heads: np.ndarray, order: np.ndarray, length: float) -> None:
        """Keep the route if it is the phase's or the game's best by its cost (``RouteObjective``)."""
        bound = self.objective.lower_bound(heads, length)
        phase_cost = np.inf if self._phase_best is None else self._phase_best[0]
        if bound >= phase_cost and bound >= self.best_cost - 1e-9 * self.best_cost:
            return  # not even its one-flight energy can beat them
        cost = self.objective.cost(heads, order, length)
        if cost < phase_cost:
            self._phase_best = (cost, heads.copy(), order.copy())
        if cost < self.best_cost - 1e-9 * self.best_cost:
            self.best_cost, self.best_length = cost, length
            self.best_heads, self.best_order = heads.copy(), order.copy()

    def _chp_epoch(self) -> None:
        s = self.scenario
        new_heads, greedy_heads = self.chp.step(train=True)
        length = s.tour_length(new_heads, self.order)
        greedy_length = s.tour_length(greedy_heads, self.order)
        self._consider(new_heads, self.order, length)
        self._consider(greedy_heads, self.order, greedy_length)
        if self.params.local_search:
            for h, ln in ((new_heads, length), (greedy_heads, greedy_length)):
                self._candidates.setdefault(h.tobytes().hex(), (ln, h.copy()))
        self.heads = greedy_heads
        self.chp_epochs += 1
        self._phase_epochs += 1
        self._record(0, length, greedy_length, self.eps_chp.value, self.chp.last_loss)
        self._window.append(greedy_length)
        p = self.params.chp_patience
        window = self._window[-p:]
        converged = len(self._window) >= p and (max(window) - min(window)) <= self.params.tolerance * min(
            window
        )
        if converged or self._phase_epochs >= self.params.chp_max_epochs:
            if self.params.local_search:
                self._begin_anticipation()  # the next calls of ``step`` play it
                return
            if self.attention and self.params.reply_lookahead:
                self.lookahead = ReplyLookahead()  # the next calls of ``step`` play it
                return
            self._end_chp_phase()

    def _end_chp_phase(self) -> None:
        """The CHP's answer is the phase's best route: the NOP's phase starts from it."""
        _, self.heads, self.order = self._phase_best
        self.chp.set_heads(self.heads)
        self.chp_utility = self._utility(self.heads, self.order)
        self._begin_nop()

    def _nop_epoch(self) -> None:
        """``nop_parallel_tours`` NOP epochs at once: that many tours in lockstep, then the greedy tour."""
        s = self.scenario
        quota = self._nop_quota()
        batch = self.nop.batch_tours if self.attention else self.params.nop_parallel_tours
        n = max(1, min(batch, quota - self._phase_epochs))
        orders = self.nop.run_episodes(n, train=True)
        greedy = self.nop.greedy_order()
        greedy_length = s.tour_length(self.heads, greedy)
        self._consider(self.heads, greedy, greedy_length)
        lengths = [s.tour_length(self.heads, order) for order in orders]
        if self.params.local_search:
            ranked = np.argsort(lengths)[: self.params.local_search_tours]
            self._polish([greedy, *(orders[i] for i in ranked)])
        for order, length in zip(orders, lengths):
            self._consider(self.heads, order, length)
            self.nop_epochs += 1
            self._phase_epochs += 1
            self._record(1, length, greedy_length, self.eps_nop.value, self.nop.last_loss)
        self.order = greedy
        if self._phase_epochs >= quota:
            self._end_round()

    def _nop_quota(self) -> int:
        """The NOP epochs of this round's NOP phase: the per-round share, and in the last round the rest of
        the budget (the budget less the NOP epochs of the rounds before: every round before the last plays
        exactly its share, so this is N - share x round; after ``PlayOn`` it is what the larger budget
        leaves)."""
        if self.round == self.params.rounds - 1:
            return self.params.nop_epochs - (self.nop_epochs - self._phase_epochs)
        return self.nop_epochs_per_round

    def _begin_anticipation(self) -> None:
        """The leader's look-ahead: its best candidate sink sets, to be priced by the NOP's polished reply
        (``_anticipate_step``), the exact best sinks for the current order first."""
        s = self.scenario
        exact, order = sortie_reply(self.objective, exact_sinks(self.objective, self.order), self.order)
        self._consider(exact, order, s.tour_length(exact, order))
        ranked = sorted(self._candidates.values(), key=lambda c: c[0])[: self.params.local_search_candidates]
        self._candidates = {}
        self.lookahead = SinkLookahead(queue=[exact, *(heads for _, heads in ranked)], best=self._phase_best)

    def _anticipate_step(self) -> None:
        """Price look-ahead candidates for a share of time (``SinkLookahead.price``). After the last, the best
        becomes the CHP's answer (the NOP then starts its phase from it) and the phase ends."""
        if not self.lookahead.price(self.objective, self.order):
            return
        best = self.lookahead.answer(self.objective)
        self.lookahead = None
        self._consider(best[1], best[2], self.scenario.tour_length(best[1], best[2]))
        self._end_chp_phase()

    def _lookahead_step(self) -> None:
        """One step of the learners' look-ahead; the CHP's phase ends after the last (or a step that found
        nothing better)."""
        found = self.lookahead.propose(self.objective, self.chp, self.nop, self._phase_best)
        if found is not None:
            self._consider(*found)
        if found is None or self.lookahead.steps >= self.params.reply_lookahead:
            self.lookahead = None
            self._end_chp_phase()

    def _reprice(self) -> None:
        """A new UAV or height changes every route's cost: rebuild the objective, re-price the best routes."""
        self.objective = RouteObjective(self.scenario, self.uav, self.params)
        self.best_cost = self.objective.cost(self.best_heads, self.best_order, self.best_length)
        if self._phase_best is not None:
            self._phase_best = repriced(self.objective, self._phase_best)
        if isinstance(self.lookahead, SinkLookahead):
            self.lookahead.reprice(self.objective)

    def _polish(self, orders: list[np.ndarray]) -> None:
        """The NOP's local search: 2-opt and Or-opt on its tours with the sinks fixed."""
        d = self.scenario.head_distances(self.heads) if self.attention else self.nop.env.distances
        for order in orders:
            better = improve_order(d, order, self.scenario.has_base)
            self._consider(self.heads, better, self.scenario.tour_length(self.heads, better))

    def _move_both(self) -> None:
        """Where legs bend (no-fly zones, a wind), or from ``FINISH_FROM_CLUSTERS`` clusters on, and the
        partners use local search: the best route finished by cluster reinsertion, which moves a cluster's
        place in the order and its sink together, alternated with the two best replies (``descend(...,
        reinsertion=True)``, Model notes 32 and 37). Straight still-air legs below that size skip it, so
        their results stay those of the plain alternation."""
        s = self.scenario
        bent = s.no_fly is not None or s.air is not None
        if not self.params.local_search or not (bent or finish_kicks(s.num_clusters)):
            return
        self._descend_both(self.best_heads, self.best_order)

    def _descend_both(self, heads: np.ndarray, order: np.ndarray) -> None:
        """``descend`` with reinsertion from (heads, order), among the radio-range candidates; the result
        is considered as the best route."""
        o = self.objective
        heads, order, length = descend(
            self.scenario,
            heads,
            order,
            candidates=o.mask if o.restricted else None,
            node_cost=o.node_cost_m,
            reinsertion=True,
        )
        self._consider(heads, order, length)

    def _finish_step(self) -> None:
        """One kick of the finish (Model note 37): the best route's order kicked by a double bridge and
        descended with reinsertion; the shorter route is kept. The game is done after the last kick."""
        self._descend_both(
            self.best_heads, double_bridge(self.best_order, self.rng, fixed_first=not self.scenario.has_base)
        )
        self.finish_left -= 1
        if self.finish_left <= 0:
            self.finish_left = None
            self.done = True

    def _end_round(self) -> None:
        _, _, self.order = self._phase_best
        self.nop_utility = self._utility(self.heads, self.order)
        chp_u = self.chp_utility if self.plays_chp else self.nop_utility
        self._utilities.append((chp_u, self.nop_utility))
        if self.plays_chp and len(self._utilities) >= 2:
            (c0, n0), (c1, n1) = self._utilities[-2:]
            tol = self.params.tolerance
            self.equilibrium = abs(c1 - c0) <= tol * abs(c0) and abs(n1 - n0) <= tol * abs(n0)
            self.equilibria += int(self.equilibrium)
        if self._pause_at_round_end:
            self._pause_at_round_end = False
            self.paused = True
        out_of_budget = self.round + 1 >= self.params.rounds or self.nop_epochs >= self.params.nop_epochs
        if self.equilibrium or out_of_budget:
            self._move_both()
        if out_of_budget or (self.equilibrium and not self.params.restart_at_equilibrium):
            kicks = finish_kicks(self.scenario.num_clusters) if self.params.local_search else 0
            if kicks:
                self.finish_left = kicks  # the next calls of ``step`` play it, then the game is done
            else:
                self.done = True
            return
        self._next_round()

    def _next_round(self) -> None:
        """Begin the next game round; after an equilibrium, from a perturbed copy of the best route."""
        if self.equilibrium:  # play on from a perturbed copy of the best route (see Model notes)
            self.equilibrium = False
            self._utilities = []
            self.heads, self.order = (
                self.best_heads.copy(),
                double_bridge(self.best_order, self.rng, fixed_first=not self.scenario.has_base),
            )
        self.round += 1
        self._begin_round()

    def _utility(self, heads: np.ndarray, order: np.ndarray) -> float:
        """UT = 1 / the route's cost (eq 7 when the route fits one battery and no sensor term is weighed)."""
        return 1.0 / self.objective.cost(heads, order, self.scenario.tour_length(heads, order))

    def _zero_shot_route(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The attention NOP's plan with no training, where the CHP's first phase starts (with or without
        local search): its order alternated with the exact best sinks among the candidates (``zero_shot``),
        so what the game's learning adds is what it finds beyond the zero-shot plan."""
        heads, order, length, _ = zero_shot(self.scenario, heads=self.heads, candidates=self.objective.mask)
        return heads, order, length

    def _record(self, partner: int, length: float, greedy_length: float, eps: float, loss: float) -> None:
        self.epoch += 1
        self.history.append(
            epoch=self.epoch,
            round=self.round,
            partner=partner,
            tour_length=length,
            greedy_tour_length=greedy_length,
            best_tour_length=self.best_length,
            epsilon=eps,
            loss=loss,
            wall_s=self._wall_now(),
            best_energy_j=self._best_energy_j(),
        )

    def _best_energy_j(self) -> float:
        """The best route's UAV energy over its sorties (``RouteObjective.uav_energy``), cached per route."""
        key = (self.objective, self.best_length, self.best_heads.tobytes(), self.best_order.tobytes())
        if self._best_energy.get("key") != key:
            energy = self.objective.uav_energy(self.best_heads, self.best_order, self.best_length)
            self._best_energy = {"key": key, "energy_j": float(energy)}
        return self._best_energy["energy_j"]

    def _wall_now(self) -> float:
        return time.perf_counter() - self._t0 if self._t0 is not None else self._wall

    def _publish(self) -> None:
        if not self._listeners:
            return
        snap = self.snapshot()
        for listener in list(self._listeners):
            listener(snap)

    # ------------------------------------------------------------------ commands

    def _apply_commands(self) -> None:
        while True:
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return
            self._apply(cmd)

    def _apply(self, cmd: Command) -> None:
        """Apply one command; a bad value is reported in ``notice`` and changes nothing."""
        try:
            self._apply_unchecked(cmd)
            self.notice = None
        except ValueError as e:
            self.notice = f"{type(cmd).__name__} refused: {e}"
        self._publish()

    def _agent(self, partner: str) -> ClusterHeadProcessor | NavigationOrderProcessor:
        if partner == "NOP":
            return self.nop
        if partner == "CHP":
            if self.chp is None:
                raise ValueError(f"{algorithm(self.algo).label} has no CHP")
            return self.chp
        raise ValueError(f"partner must be 'CHP' or 'NOP', got {partner!r}")

    def _apply_unchecked(self, cmd: Command) -> None:
        handler = self._COMMAND_HANDLERS.get(type(cmd))
        if handler is None:
            raise ValueError(f"unknown command {cmd!r}")
        handler(self, cmd)

    def _on_pause(self, cmd: Pause) -> None:
        self.paused = True

    def _on_resume(self, cmd: Resume) -> None:
        self.paused = False

    def _on_stop(self, cmd: Stop) -> None:
        self.done = True

    def _on_step_round(self, cmd: StepRound) -> None:
        self.paused = False
        self._pause_at_round_end = True

    def _on_learning_rate(self, cmd: SetLearningRate) -> None:
        self._agent(cmd.partner).set_learning_rate(float(cmd.value))  # validated

    def _on_epsilon_growth(self, cmd: SetEpsilonGrowth) -> None:
        self._agent(cmd.partner).set_epsilon_growth(float(cmd.value))

    def _on_agent_param(self, cmd: SetAgentParam) -> None:
        agent = self._agent(cmd.partner)
        if cmd.name not in TRAINABLE_WHILE_RUNNING:
            raise ValueError(f"cannot change {cmd.name!r} while training")
        agent.set_param(cmd.name, float(cmd.value) if cmd.name == "gamma" else int(cmd.value))

    def _on_uav_params(self, cmd: SetUavParams) -> None:
        scenario = in_wind(self.scenario, cmd.uav)  # a wind the new UAV cannot fly in is refused here
        self.uav = cmd.uav
        self.nop.set_uav(self.uav)
        self._new_lengths(scenario)
        self._reprice()

    def _on_wind(self, cmd: SetWind) -> None:
        ground = dataclasses.replace(self.scenario.ground, wind=cmd.wind)
        self._new_lengths(in_wind(ground, self.uav))
        self._reprice()

    def _new_lengths(self, scenario: Scenario) -> None:
        """Planning lengths for a new UAV or wind: the best route's length and the agents' scenario."""
        if scenario is self.scenario:
            return
        self.scenario = scenario
        self.best_length = scenario.tour_length(self.best_heads, self.best_order)
        if self.chp is not None:
            self.chp.set_scenario(scenario)
        if self.attention:
            self.nop.set_scenario(scenario)
            if self.nop.heads is not None:  # its tours priced with the new lengths
                self.nop.begin_phase(self.nop.heads, self.order)

    def _on_flight_height(self, cmd: SetFlightHeight) -> None:
        self.scenario = self.scenario.with_height(float(cmd.height_m))
        if self.chp is not None:
            self.chp.set_scenario(self.scenario)
        self._reprice()
        if self.attention:
            self.nop.set_scenario(self.scenario)

    def _on_sensor_weight(self, cmd: SetSensorWeight) -> None:
        self.params = dataclasses.replace(self.params, sensor_weight=cmd.weight)  # validates
        self._reprice()
        if self.chp is not None:
            self.chp.node_cost_m = self.objective.node_cost_m

    def _on_report_preferences(self, cmd: ReportPreferences) -> None:
        self.report_preferences = bool(cmd.on)

    def _on_play_on(self, cmd: PlayOn) -> None:
        rounds = cmd.rounds
        if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
            raise ValueError(f"rounds must be an integer >= 1, got {rounds!r}")
        if self.error is not None:
            raise ValueError("the game was stopped by an error; Reset starts a new one")
        at_round_end = self.phase == "NOP" and self._phase_epochs >= self._nop_quota()
        if not (self.done and at_round_end):
            raise ValueError("the game has not finished its last round; Play on applies once it has")
        budget = self.params.nop_epochs + rounds * self.nop_epochs_per_round
        self.params = dataclasses.replace(self.params, rounds=self.params.rounds + rounds, nop_epochs=budget)
        self.eps_chp.rounds = self.eps_nop.rounds = self.params.rounds  # the larger budget's ε restarts
        self.done = False
        self.paused = False
        self._next_round()

    _COMMAND_HANDLERS: ClassVar[dict[type, Callable[[StackelbergGame, Any], None]]] = {
        Pause: _on_pause,
        Resume: _on_resume,
        Stop: _on_stop,
        StepRound: _on_step_round,
        SetLearningRate: _on_learning_rate,
        SetEpsilonGrowth: _on_epsilon_growth,
        SetAgentParam: _on_agent_param,
        SetUavParams: _on_uav_params,
        SetWind: _on_wind,
        SetFlightHeight: _on_flight_height,
        SetSensorWeight: _on_sensor_weight,
        PlayOn: _on_play_on,
        ReportPreferences: _on_report_preferences,
    }
    """How the game applies each command (``StackelbergGame.post``): one handler per command type."""


def _copied(value):
    """A deep copy of plain state: arrays, lists, tuples and dicts of them (numbers, strings as they are)."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, dict):
        return {k: _copied(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_copied(v) for v in value)
    return value
