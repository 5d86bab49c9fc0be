"""What the game publishes (snapshots) and what it accepts between steps (commands).

The training thread owns the game. Listeners (a dashboard, a progress bar, a logger) receive an immutable
``Snapshot`` after every epoch; other threads only ever ``post`` commands, which the game applies between
two epochs. Nothing here knows about viser.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan, split_route
from core.model.wind import Wind, one_flight_energy

Partner = Literal["CHP", "NOP"]

# ---------------------------------------------------------------------------------------------- history

HISTORY_FIELDS = (
    "epoch",
    "round",
    "partner",
    "tour_length",
    "greedy_tour_length",
    "best_tour_length",
    "epsilon",
    "loss",
    "wall_s",
    "best_energy_j",
)
"""Per-epoch columns. ``partner``: 0 = CHP epoch, 1 = NOP epoch. Lengths are horizontal tour lengths in the
instance's unit (the flight adds climb and descent, see ``Scenario.flight_length``): the epoch's training
route, the partner's greedy route, the best route so far. ``epsilon`` = greedy probability of the partner
that trained, ``loss`` = its last TD loss (nan before the first learning step), ``wall_s`` = seconds since
the game started, ``best_energy_j`` = the UAV energy of the best route so far over its sorties (the split
the game optimises, as the result's ``energy_j``: eq (1) while one flight fits one battery; nan in
histories restored from checkpoints made before this column)."""


class History:
    """Append-only per-epoch record. Rows below ``len`` never change, so views of it are immutable."""

    def __init__(self, capacity: int = 1024) -> None:
        self._cols = {name: np.full(capacity, np.nan) for name in HISTORY_FIELDS}
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(self, **row: float) -> None:
        if self._n == len(self._cols["epoch"]):
            # Grow into new arrays; views taken before keep the old ones, which nobody writes any more.
            self._cols = {k: np.concatenate([v, np.full(len(v), np.nan)]) for k, v in self._cols.items()}
        for k in HISTORY_FIELDS:
            self._cols[k][self._n] = row.get(k, np.nan)
        self._n += 1

    def view(self) -> HistoryView:
        return HistoryView(dict(self._cols), self._n)

    @classmethod
    def from_columns(cls, columns: dict[str, np.ndarray]) -> History:
        n = len(columns["epoch"])
        h = cls(max(1024, n))
        for k in HISTORY_FIELDS:
            h._cols[k][:n] = columns.get(k, np.full(n, np.nan))
        h._n = n
        return h


@dataclass(frozen=True)
class HistoryView:
    """The first ``n`` rows of a ``History``; ``column(name)`` returns a read-only (n,) array."""

    _cols: dict[str, np.ndarray]
    n: int

    def column(self, name: str) -> np.ndarray:
        out = self._cols[name][: self.n]
        out = out.view()
        out.flags.writeable = False
        return out

    def as_dict(self) -> dict[str, list[float]]:
        return {k: self.column(k).tolist() for k in HISTORY_FIELDS}


# ---------------------------------------------------------------------------------------------- snapshot


@dataclass(frozen=True)
class Snapshot:
    """The state of the game after one epoch. All arrays are copies owned by the snapshot.

    Node indices refer to ``scenario.positions``; ``order`` is a permutation of the K cluster indices.
    """

    scenario: Scenario
    uav: UavParams
    algo: str
    round: int
    """Game round (0-based): one CHP phase then one NOP phase."""
    partner: Partner
    """Which partner trained in the last epoch."""
    epoch: int
    """Epochs done so far, both partners together."""
    chp_epochs: int
    nop_epochs: int
    nop_epoch_budget: int
    epsilon_chp: float
    """CHP's probability of acting greedily now."""
    epsilon_nop: float
    heads: np.ndarray
    """(K,) the CHP's current (greedy) sink node of each cluster."""
    order: np.ndarray
    """(K,) the NOP's current (greedy) visiting order."""
    tour_length: float
    """Horizontal length of the current route (heads visited in order)."""
    best_heads: np.ndarray
    best_order: np.ndarray
    best_tour_length: float
    chp_utility: float
    """CHP's utility at the end of its last phase (1/J)."""
    nop_utility: float
    """NOP's utility at the end of its last phase (1/J)."""
    equilibrium: bool
    """True once neither partner's utility changed by more than the tolerance over a round (at least once)."""
    done: bool
    paused: bool
    steps_per_s: float
    """Environment steps per second (both partners) over the recent epochs."""
    learning_rate_chp: float
    learning_rate_nop: float
    epsilon_growth_chp: float
    epsilon_growth_nop: float
    history: HistoryView
    error: str | None = None
    """Set when the training thread stopped on an exception."""
    notice: str | None = None
    """Set when the last command was refused (bad value); the game goes on unchanged."""
    central_heads: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """(K,) each cluster's central node as the game counts it: under a radio range its sink candidate nearest
    the centroid (``RouteObjective.central``, Model note 21), else ``Scenario.central_nodes``."""
    equilibria: int = 0
    """Nash equilibria reached so far (the game plays on from a perturbed copy of each, budget allowing)."""
    seed: int = 0
    """The game's seed."""
    env_steps: int = 0
    """Environment steps so far (both partners)."""
    wall_s: float = 0.0
    """Training time so far (s), pauses excluded."""
    params: GameParams = field(default_factory=GameParams)
    """The game's parameters."""
    finish: tuple[int, int] | None = None
    """(kicks done, kicks) while the game's finish plays after its budget (Model note 37: an iterated local
    search from 100 clusters on; no epochs), else None."""
    chp_preferences: np.ndarray | None = None
    """(N,) the CHP's Q-value for choosing each sensor as its cluster's sink in its present state, NaN for
    a node that is not a sink candidate (``ClusterHeadProcessor.preferences``); filled only while the game
    is asked to (``ReportPreferences``) and the algorithm's CHP plays, else None. Read-only."""

    def energy(self, tour_length: float | np.ndarray) -> float | np.ndarray:
        """E_total (J) of routes with these horizontal lengths, under the snapshot's UAV and height.

        Vectorised: pass ``history.column("best_tour_length")`` to get the energy history.
        """
        return route_energy(self.scenario, self.uav, tour_length)

    @property
    def energy_j(self) -> float:
        return float(self.energy(self.tour_length))

    def route_energy_j(self, heads: np.ndarray, order: np.ndarray, tour_length: float) -> float:
        """A route's UAV energy over its sorties (J) under the snapshot's UAV, height and fleet, as the game
        prices it (``RouteObjective.uav_energy``): eq (1) while one flight fits one battery."""
        one = float(self.energy(tour_length))
        if self.params.uavs == 1 and self.scenario.num_sites <= 1 and one <= self.uav.usable_energy_j:
            return one
        return split_route(
            self.scenario, heads, order, self.uav, uavs=self.params.uavs, objective=self.params.objective
        ).energy_j

    @property
    def best_energy_j(self) -> float:
        """The best route's UAV energy over its sorties (J): eq (1) while it fits one battery."""
        return self.route_energy_j(self.best_heads, self.best_order, self.best_tour_length)

    @property
    def current_energy_j(self) -> float:
        """The current (greedy) route's UAV energy over its sorties (J), as ``best_energy_j``."""
        return self.route_energy_j(self.heads, self.order, self.tour_length)

    @property
    def best_sorties(self) -> SortiePlan:
        """The best route's sorties (``core.model.sorties``: the exact split for the battery and fleet)."""
        return split_route(
            self.scenario,
            self.best_heads,
            self.best_order,
            self.uav,
            uavs=self.params.uavs,
            objective=self.params.objective,
        )


def route_energy(scenario: Scenario, uav: UavParams, tour_length: float | np.ndarray) -> float | np.ndarray:
    """E_total (J), eq (1), of routes of horizontal length ``tour_length`` in ``scenario`` (adds 2h climb; in
    a wind, planning lengths and the hover in the wind: ``core.model.wind.one_flight_energy``)."""
    return one_flight_energy(scenario, uav, tour_length)


# ---------------------------------------------------------------------------------------------- commands


@dataclass(frozen=True)
class Pause:
    """Stop training after the current epoch; the game waits for the next command."""


@dataclass(frozen=True)
class Resume:
    """Continue training."""


@dataclass(frozen=True)
class Stop:
    """End the game after the current epoch (``run`` returns)."""


@dataclass(frozen=True)
class StepRound:
    """Train until the current game round ends, then pause."""


@dataclass(frozen=True)
class SetLearningRate:
    """Change a partner's learning rate in place (the optimizer's param groups)."""

    partner: Partner
    value: float


@dataclass(frozen=True)
class SetEpsilonGrowth:
    """Change a partner's epsilon_dis (greedy-probability growth factor per decision)."""

    partner: Partner
    value: float


@dataclass(frozen=True)
class SetAgentParam:
    """Change ``gamma``, ``batch_size`` or ``target_update_interval`` of a partner."""

    partner: Partner
    name: str
    value: float


@dataclass(frozen=True)
class SetUavParams:
    """Replace the UAV parameters: every energy and reward is recomputed from now on."""

    uav: UavParams


@dataclass(frozen=True)
class SetWind:
    """Fly in another wind (None: still air): every leg is re-priced (``core.model.wind``)."""

    wind: Wind | None


@dataclass(frozen=True)
class SetFlightHeight:
    """Move the route to another flight height h (m)."""

    height_m: float


@dataclass(frozen=True)
class SetSensorWeight:
    """Weigh the sensors' energy per round in a route's cost by W >= 0 from now on (``--sensor-weight``):
    the CHP's rewards (replayed ones too), the exact best sinks and the kept routes are re-priced."""

    weight: float


@dataclass(frozen=True)
class PlayOn:
    """Play ``rounds`` more game rounds after the game has ended (its budget spent, or the equilibrium it
    stopped at): the budget grows to R + rounds game rounds and N + rounds x N // R NOP epochs, and the game
    goes on with the same learners, replay memories, ε schedules and best route.

    From the end of its last round it plays as a game built with the larger budget plays its rounds R + 1
    on: the same NOP share per round, ε restarts (computed for the new R) and end test. (The rounds already
    played keep the ε restarts of the smaller budget, so the whole game is not the larger game's.) A game
    that stopped at a Nash equilibrium plays on from a perturbed copy of its best route, as with
    ``restart_at_equilibrium``. Refused while the game still trains or after an error."""

    rounds: int = 1


@dataclass(frozen=True)
class ReportPreferences:
    """Fill (``on``) or stop filling ``Snapshot.chp_preferences``: a page colours the sink candidates by
    the CHP's Q-values. Reading them changes nothing in the game."""

    on: bool


Command = (
    Pause
    | Resume
    | Stop
    | StepRound
    | SetLearningRate
    | SetEpsilonGrowth
    | SetAgentParam
    | SetUavParams
    | SetWind
    | SetFlightHeight
    | SetSensorWeight
    | PlayOn
    | ReportPreferences
)
