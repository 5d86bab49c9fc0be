"""The central-sink baseline: the best tour through every cluster's central node.

This is what the paper compares against (section 5.1): the sink of each cluster is its central node and
only the visiting order is optimised, by PyVRP finished with the 2-opt/Or-opt descent
(``core.game.reference.reference_for_central``). It is solved once per deployment, in a background thread.
Its *length* does not depend on the UAV or the flight height, so the dashboard recomputes its energy from
the current parameters at every redraw.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from core.game.reference import reference_for_central
from core.model.scenario import Scenario


@dataclass(frozen=True)
class CentralBaseline:
    """The best tour found through the central nodes.

    Attributes:
        heads: (K,) the central node of each cluster.
        order: (K,) visiting order (cluster indices).
        tour_length: ``scenario.tour_length(heads, order)``, horizontal, in the instance's convention.
        method: how the order was found.
        wall_s: seconds the search took.
    """

    heads: np.ndarray
    order: np.ndarray
    tour_length: float
    method: str
    wall_s: float


def central_baseline(scenario: Scenario, time_limit_s: float = 3.0, seed: int = 0) -> CentralBaseline:
    """The central-sink tour: PyVRP's, polished by the 2-opt/Or-opt descent with the sinks fixed."""
    start = time.perf_counter()
    heads = scenario.central_nodes.copy()
    result = reference_for_central(scenario, time_limit_s=time_limit_s, seed=seed)
    order = np.asarray(result.order, dtype=np.int64)
    return CentralBaseline(
        heads=heads,
        order=order,
        tour_length=scenario.tour_length(heads, order),
        method="PyVRP + 2-opt/Or-opt",
        wall_s=time.perf_counter() - start,
    )


class BaselineWorker:
    """Computes the central-sink baseline of one deployment at a time in a background thread.

    ``request(scenario)`` starts a computation unless the same deployment (same positions array) is done or
    under way; ``result(scenario)`` returns the baseline once ready, else None, and ``error(scenario)`` the
    message of a computation that failed. A result for an older deployment is never returned for a newer one.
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
