"""The central-sink baseline: the best tour through every cluster's central node.

This is what the paper compares against (section 5.1): the sink of each cluster is its central node and
only the visiting order is optimised, by PyVRP finished with the 2-opt/Or-opt descent
(``core.routing.reference.reference_for_central``). It is solved once per deployment, in a background thread.
Its *length* does not depend on the UAV or the flight height, so the dashboard recomputes its energy from
the current parameters at every redraw. Under a radio range the "central node" of a cluster is its sink
candidate nearest the centroid (``core.routing.objective.central_candidates``, Model note 21), so both routes
compared keep to the same range; a new range is a new baseline.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from core.model.radio import sink_candidates
from core.model.scenario import Scenario
from core.routing.objective import central_candidates
from core.routing.reference import solve_reference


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


def central_baseline(
    scenario: Scenario, time_limit_s: float = 3.0, seed: int = 0, radio_range_m: float | None = None
) -> CentralBaseline:
    """The central-sink tour: PyVRP's, polished by the 2-opt/Or-opt descent with the sinks fixed.

    With ``radio_range_m`` each cluster's central node is its candidate nearest the centroid (the central
    node itself when it reaches every member); a range that leaves a cluster without one raises ValueError.
    """
    start = time.perf_counter()
    heads = scenario.central_nodes.copy()
    if radio_range_m is not None:
        candidates = sink_candidates(scenario, radio_range_m)
        if candidates.uncovered:
            raise ValueError(candidates.message(scenario))
        heads = central_candidates(scenario, candidates.mask)
    result = solve_reference(scenario, heads_allowed=heads, time_limit_s=time_limit_s, seed=seed)
    order = np.asarray(result.order, dtype=np.int64)
    return CentralBaseline(
        heads=heads,
        order=order,
        tour_length=scenario.tour_length(heads, order),
        method="PyVRP + 2-opt/Or-opt",
        wall_s=time.perf_counter() - start,
    )


def baseline_energy_j(snapshot, baseline: CentralBaseline) -> float:
    """The central-sink route's UAV energy under the snapshot's UAV, battery and fleet, over its sorties
    (``RouteObjective.uav_energy``: eq (1) while one flight fits one battery), as the game's is priced."""
    from core.routing.objective import RouteObjective

    scenario = snapshot.scenario
    objective = RouteObjective(scenario, snapshot.uav, snapshot.params)
    # In a wind the energy is priced from the planning length (``core.model.wind``); the baseline keeps the
    # ground one, the same in every wind.
    length = (
        baseline.tour_length if scenario.air is None else scenario.tour_length(baseline.heads, baseline.order)
    )
    return float(objective.uav_energy(baseline.heads, baseline.order, length))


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
    def key(scenario: Scenario, radio_range_m: float | None = None) -> tuple[object, float | None]:
        """The deployment a baseline belongs to: the positions array (shared across flight heights), and
        the radio range its central nodes keep to."""
        return (scenario.positions, radio_range_m)

    def _is(self, key: tuple[object, float | None]) -> bool:
        return self._key is not None and self._key[0] is key[0] and self._key[1] == key[1]

    def request(self, scenario: Scenario, radio_range_m: float | None = None) -> None:
        key = self.key(scenario, radio_range_m)
        with self._lock:
            if self._is(key):
                return
            self._key, self._result, self._error = key, None, None
        thread = threading.Thread(
            target=self._compute, args=(scenario, key), name="central-baseline", daemon=True
        )
        self._thread = thread
        thread.start()

    def _compute(self, scenario: Scenario, key: tuple[object, float | None]) -> None:
        try:
            result, error = central_baseline(scenario, self.time_limit_s, self.seed, key[1]), None
        except Exception as e:  # shown in the GUI; the dashboard keeps running
            result, error = None, f"{type(e).__name__}: {e}"
        with self._lock:
            if self._key is key:
                self._result, self._error = result, error

    def result(self, scenario: Scenario, radio_range_m: float | None = None) -> CentralBaseline | None:
        with self._lock:
            return self._result if self._is(self.key(scenario, radio_range_m)) else None

    def error(self, scenario: Scenario, radio_range_m: float | None = None) -> str | None:
        with self._lock:
            return self._error if self._is(self.key(scenario, radio_range_m)) else None

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the current computation ends; True if it did within ``timeout``."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True
