"""The central-sink baseline: the best tour through every cluster's central node.

This is what the paper compares against (section 5.1): the sink of each cluster is its central node and
only the visiting order is optimised. The tour is solved once per deployment, in a background thread, with
PyVRP (``core.game.reference.reference_for_central``) when that module is available, otherwise with a small
nearest-neighbour + 2-opt + or-opt local search. Its *length* does not depend on the UAV or the flight
height, so the dashboard recomputes its energy from the current parameters at every redraw.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from core.model.scenario import Scenario


@dataclass(frozen=True)
class CentralBaseline:
    """The best tour found through the central nodes.

    Attributes:
        heads: (K,) the central node of each cluster.
        order: (K,) visiting order (cluster indices).
        tour_length: ``scenario.tour_length(heads, order)``, horizontal, in the instance's convention.
        method: how the order was found ("PyVRP" or "2-opt").
        wall_s: seconds the search took.
    """

    heads: np.ndarray
    order: np.ndarray
    tour_length: float
    method: str
    wall_s: float


def local_search_order(
    scenario: Scenario, heads: np.ndarray, rng: np.random.Generator | None = None, restarts: int = 4
) -> np.ndarray:
    """(K,) a good visiting order of ``heads``: nearest neighbour, then 2-opt and or-opt moves to a local optimum.

    The tour starts and ends at the base station when there is one (index K of ``head_distances``); without
    one it is a cycle rooted at cluster 0. A few random restarts guard against a poor first local optimum.
    """
    rng = rng or np.random.default_rng(0)
    d = scenario.head_distances(heads)
    k = len(heads)
    best_order, best_len = None, np.inf
    for attempt in range(restarts):
        start = k if scenario.has_base else 0
        tour = [start]
        left = set(range(k)) - {start}
        first = True
        while left:
            cand = np.array(sorted(left))
            if attempt and first:
                nxt = int(rng.choice(cand))
            else:
                nxt = int(cand[np.argmin(d[tour[-1], cand])])
            first = False
            tour.append(nxt)
            left.remove(nxt)
        tour = _improve(np.array(tour), d)
        length = _cycle_length(tour, d)
        if length < best_len - 1e-9:
            best_order, best_len = tour, length
    order = best_order[1:] if scenario.has_base else best_order
    return np.asarray(order, dtype=np.int64)


def _cycle_length(tour: np.ndarray, d: np.ndarray) -> float:
    return float(d[tour, np.roll(tour, -1)].sum())


def _improve(tour: np.ndarray, d: np.ndarray) -> np.ndarray:
    """2-opt and or-opt (moving runs of 1-3 nodes) until neither improves; position 0 stays fixed."""
    tour = tour.copy()
    n = len(tour)
    improved = True
    while improved:
        improved = False
        for i in range(1, n - 1):  # 2-opt: reverse tour[i..j]
            a, b = tour[i - 1], tour[i]
            for j in range(i + 1, n):
                c, e = tour[j], tour[(j + 1) % n]
                delta = d[a, c] + d[b, e] - d[a, b] - d[c, e]
                if delta < -1e-9:
                    tour[i : j + 1] = tour[i : j + 1][::-1].copy()
                    improved = True
                    a, b = tour[i - 1], tour[i]
        for run in (1, 2, 3):  # or-opt: move tour[i:i+run] elsewhere
            for i in range(1, n - run + 1):
                seg = tour[i : i + run]
                rest = np.concatenate([tour[:i], tour[i + run :]])
                before = _cycle_length(tour, d)
                best, best_tour = before, None
                for j in range(1, len(rest) + 1):
                    for s in (seg, seg[::-1]):
                        cand = np.concatenate([rest[:j], s, rest[j:]])
                        length = _cycle_length(cand, d)
                        if length < best - 1e-9:
                            best, best_tour = length, cand
                if best_tour is not None:
                    tour = best_tour
                    improved = True
    return tour


def central_baseline(scenario: Scenario, time_limit_s: float = 3.0, seed: int = 0) -> CentralBaseline:
    """The central-sink tour: PyVRP (``core.game.reference``) if importable, else the local search above."""
    start = time.perf_counter()
    heads = scenario.central_nodes.copy()
    try:
        from core.game.reference import reference_for_central
    except ImportError:
        reference_for_central = None
    if reference_for_central is not None:
        result = reference_for_central(scenario, time_limit_s=time_limit_s, seed=seed)
        order = np.asarray(result.order, dtype=np.int64)
        method = "PyVRP"
        # PyVRP is a heuristic too: keep the local search's tour if it happens to be shorter.
        local = local_search_order(scenario, heads, np.random.default_rng(seed), restarts=1)
        if scenario.tour_length(heads, local) < scenario.tour_length(heads, order) - 1e-9:
            order, method = local, "PyVRP + 2-opt"
    else:
        order = local_search_order(scenario, heads, np.random.default_rng(seed))
        method = "2-opt"
    return CentralBaseline(
        heads=heads,
        order=order,
        tour_length=scenario.tour_length(heads, order),
        method=method,
        wall_s=time.perf_counter() - start,
    )


class BaselineWorker:
    """Computes the central-sink baseline of one deployment at a time in a background thread.

    ``request(scenario)`` starts a computation unless the same deployment (same positions array) is done or
    under way; ``result(scenario)`` returns the baseline once ready, else None; ``status`` says which.
    A result for an older deployment is never returned for a newer one.
    """

    def __init__(self, time_limit_s: float = 3.0, seed: int = 0) -> None:
        self.time_limit_s = time_limit_s
        self.seed = seed
        self._lock = threading.Lock()
        self._key: object | None = None
        self._result: CentralBaseline | None = None
        self._error: str | None = None
        self._thread: threading.Thread | None = None

    @staticmethod
    def key(scenario: Scenario) -> object:
        """The deployment a baseline belongs to: the positions array (shared across flight heights)."""
        return scenario.positions

    def request(self, scenario: Scenario) -> None:
        key = self.key(scenario)
        with self._lock:
            if self._key is key:
                return
            self._key, self._result, self._error = key, None, None
        thread = threading.Thread(
            target=self._compute, args=(scenario, key), name="central-baseline", daemon=True
        )
        self._thread = thread
        thread.start()

    def _compute(self, scenario: Scenario, key: object) -> None:
        try:
            result, error = central_baseline(scenario, self.time_limit_s, self.seed), None
        except Exception as e:  # shown in the GUI; the dashboard keeps running
            result, error = None, f"{type(e).__name__}: {e}"
        with self._lock:
            if self._key is key:
                self._result, self._error = result, error

    def result(self, scenario: Scenario) -> CentralBaseline | None:
        with self._lock:
            return self._result if self._key is self.key(scenario) else None

    def error(self, scenario: Scenario) -> str | None:
        with self._lock:
            return self._error if self._key is self.key(scenario) else None

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the current computation ends; True if it did within ``timeout``."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True
