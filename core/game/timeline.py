"""A replay timeline of one game: its phases, each Nash equilibrium, and the routes, at any epoch.

The game publishes a ``Snapshot`` after every epoch (``core.game.events``); ``Timeline.observe`` keeps what
a replay needs from them: the best route each time it improves, the current (greedy) route each time it
changes, the epochs at which an equilibrium was reached, and the newest per-epoch ``History``. ``at(epoch)``
then gives the state of the game at that epoch (round, the partner that played, equilibria so far, the best
and the current route), so a viewer can scrub or play the game back while it goes on training.

Routes are stored only when they change (K small ints each), so a 5,000-epoch game at K = 20 keeps well
under a megabyte. A timeline started on a resumed game knows no route before its first snapshot
(``first_epoch``); ``at`` an earlier epoch gives the phase from the history and no route.
"""

from __future__ import annotations

import bisect
import threading
from dataclasses import dataclass

import numpy as np

from core.game.events import HistoryView, Snapshot

PARTNERS = ("CHP", "NOP")


@dataclass(frozen=True)
class Route:
    """A route from ``epoch`` on: sinks (K node indices), visiting order (K clusters), horizontal length."""

    epoch: int
    heads: np.ndarray
    order: np.ndarray
    tour_length: float


@dataclass(frozen=True)
class Phase:
    """Epochs ``first``..``last`` (1-based, inclusive) were played by ``partner`` in game round ``round``."""

    round: int
    partner: str
    first: int
    last: int


@dataclass(frozen=True)
class TimelinePoint:
    """The game at the end of epoch ``epoch`` (0: before the first epoch)."""

    epoch: int
    round: int | None
    """Game round of that epoch (None at epoch 0 or beyond the history)."""
    partner: str | None
    """"CHP" or "NOP": who trained in that epoch."""
    equilibria: int
    """Nash equilibria reached up to and including that epoch (as far as the timeline saw them)."""
    best: Route | None
    """The best route known at that epoch (None before the timeline's first snapshot)."""
    current: Route | None
    """The partners' current greedy route at that epoch."""
    epoch_tour_length: float
    """That epoch's training route length (nan at epoch 0)."""


class Timeline:
    """Collects a game's snapshots (``observe``, from the training thread) and answers ``at`` (any thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._best: list[Route] = []
        self._current: list[Route] = []
        self._equilibria: list[int] = []
        self._equilibria_before = 0
        self._seen: int | None = None
        self._history: HistoryView | None = None
        self._first: int | None = None
        self._last = 0

    # ------------------------------------------------------------------ recording

    def observe(self, snap: Snapshot) -> None:
        """Record one snapshot (snapshots must come in epoch order, as the game publishes them)."""
        epoch = int(snap.epoch)
        with self._lock:
            if self._first is None:
                self._first = epoch
                self._equilibria_before = self._seen = int(snap.equilibria)
            if self._best and epoch < self._best[-1].epoch:
                raise ValueError(f"snapshot of epoch {epoch} after epoch {self._best[-1].epoch}")
            self._add(self._best, epoch, snap.best_heads, snap.best_order, snap.best_tour_length)
            self._add(self._current, epoch, snap.heads, snap.order, snap.tour_length)
            if snap.equilibria > self._seen:
                self._equilibria.extend([epoch] * (int(snap.equilibria) - self._seen))
                self._seen = int(snap.equilibria)
            self._history = snap.history
            self._last = max(self._last, epoch)

    @staticmethod
    def _add(routes: list[Route], epoch: int, heads: np.ndarray, order: np.ndarray, length: float) -> None:
        if routes:
            last = routes[-1]
            if np.array_equal(last.heads, heads) and np.array_equal(last.order, order):
                return
            if last.epoch == epoch:  # several snapshots of one epoch (commands): keep the newest
                routes.pop()
        routes.append(
            Route(epoch, np.array(heads, dtype=np.int32), np.array(order, dtype=np.int32), float(length))
        )

    # ------------------------------------------------------------------ reading

    @property
    def first_epoch(self) -> int | None:
        """The epoch of the first snapshot observed (None before any)."""
        return self._first

    @property
    def last_epoch(self) -> int:
        """The newest epoch observed: ``at`` accepts 0..last_epoch."""
        return self._last

    @property
    def history(self) -> HistoryView | None:
        """The newest per-epoch history observed (None before any snapshot)."""
        return self._history

    def equilibrium_epochs(self) -> list[int]:
        """The epoch at which each equilibrium (seen by this timeline) was reached, in order."""
        with self._lock:
            return list(self._equilibria)

    def best_improvements(self) -> list[int]:
        """Epochs at which the best route changed (the first entry: the route at ``first_epoch``)."""
        with self._lock:
            return [r.epoch for r in self._best]

    def best_routes(self) -> list[Route]:
        """Every best route the timeline saw, in epoch order (each holds from its ``epoch`` on)."""
        with self._lock:
            return list(self._best)

    def phases(self) -> list[Phase]:
        """The game's phases so far, from the history: one per run of epochs with one round and partner."""
        history = self._history
        if history is None or history.n == 0:
            return []
        rounds = history.column("round").astype(np.int64)
        partners = history.column("partner").astype(np.int64)
        epochs = history.column("epoch").astype(np.int64)
        cuts = np.flatnonzero((np.diff(rounds) != 0) | (np.diff(partners) != 0)) + 1
        starts = np.concatenate([[0], cuts])
        ends = np.concatenate([cuts, [len(rounds)]]) - 1
        return [
            Phase(int(rounds[a]), PARTNERS[int(partners[a])], int(epochs[a]), int(epochs[b]))
            for a, b in zip(starts, ends)
        ]

    def at(self, epoch: int) -> TimelinePoint:
        """The game at the end of ``epoch`` (clamped to 0..last_epoch)."""
        epoch = max(0, min(int(epoch), self._last))
        with self._lock:
            best = self._route_at(self._best, epoch)
            current = self._route_at(self._current, epoch)
            equilibria = self._equilibria_before + bisect.bisect_right(self._equilibria, epoch)
            history = self._history
        rnd = partner = None
        length = float("nan")
        if history is not None and 1 <= epoch <= history.n:
            row = epoch - 1  # history rows are epochs 1, 2, ... in order
            rnd = int(history.column("round")[row])
            partner = PARTNERS[int(history.column("partner")[row])]
            length = float(history.column("tour_length")[row])
        return TimelinePoint(epoch, rnd, partner, equilibria, best, current, length)

    @staticmethod
    def _route_at(routes: list[Route], epoch: int) -> Route | None:
        i = bisect.bisect_right([r.epoch for r in routes], epoch) - 1
        return routes[i] if i >= 0 else None
