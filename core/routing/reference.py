"""The classical near-optimal reference tour: the Generalized TSP solved with PyVRP's iterated local search.

The GTSP maps onto PyVRP's client groups: every cluster is a required group of optional clients (one per
node), so the solver visits exactly one node of each cluster.

* With a base station the base is the depot and there is one vehicle.
* Without one (GTSPLIB) there is no natural depot. Every node of the smallest cluster becomes a depot with its
  own vehicle (one available, a fixed cost larger than any tour), and those nodes are not clients: the
  solver then uses exactly one route, and its depot is that cluster's head.

PyVRP works on integer edge weights. "euc_2d" and integral "explicit" instances use their own integers;
"euclidean" instances (metres, floats) are scaled to integer millimetres. The reported ``tour_length`` is
always recomputed with :meth:`Scenario.tour_length` in the instance's own convention.

Node costs (``node_cost``: the sensors' energy of each candidate sink as metres of flight,
``--sensor-weight``) are folded into the edges: every edge (i, j) weighs d(i, j) + (c_i + c_j) / 2. A tour
enters and leaves every visited node once, so its weight is its length plus the sum of its sinks' costs (the
base costs 0), exactly the cost the game minimises; PyVRP, which has no node costs, then searches that.

PyVRP's best route is then finished by ``core.routing.localsearch.descend`` (2-opt/Or-opt on the order and the
exact best sinks for it, alternated to a fixed point), which PyVRP's search does not always reach on its
own (``bench/bench_reference.py`` measures both); ``pyvrp_tour_length`` keeps PyVRP's own figure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pyvrp

from core.model.scenario import Scenario
from core.routing.localsearch import descend
from core.routing.pyvrp_model import (
    VehicleType,
    build_data,
    check_time_limit,
    route_stops,
    search,
    sinks_and_order,
)

MILLIMETRES_PER_METRE = 1000
"""Scale of the integer weights PyVRP sees for float ("euclidean", metre) instances."""


@dataclass(frozen=True)
class ReferenceResult:
    """The best tour PyVRP found.

    Attributes:
        heads: (K,) node index of the visited node of each cluster.
        order: (K,) cluster indices in visiting order (from the base station when there is one; a cycle
            starting at the depot cluster when there is not).
        tour_length: ``scenario.tour_length(heads, order)``, in the instance's distance convention.
        solver_distance: PyVRP's route's length as PyVRP measured it, in its integer units
            (``pyvrp_tour_length * weight_scale``, up to the rounding of the weights).
        weight_scale: integer weight units per distance unit (1, or 1000 for metres -> millimetres).
        iterations: iterations of PyVRP's iterated local search.
        wall_s: wall-clock time of the whole call (model building, search, descent) (s).
        pyvrp_tour_length: PyVRP's route's ``tour_length`` before the descent (>= ``tour_length``).
    """

    heads: np.ndarray
    order: np.ndarray
    tour_length: float
    solver_distance: int
    weight_scale: int
    iterations: int
    wall_s: float
    pyvrp_tour_length: float


def integer_weights(scenario: Scenario) -> tuple[np.ndarray, int]:
    """The (N+1, N+1) ``distance_matrix`` as non-negative int64 weights for PyVRP, and the scale used.

    "euclidean" instances and explicit ones with fractional weights are scaled by 1000 (metres to
    millimetres) and rounded; integral ones are used as they are (scale 1).
    """
    d = scenario.distance_matrix
    integral = scenario.distance != "euclidean" and bool(np.all(d == np.round(d)))
    scale = 1 if integral else MILLIMETRES_PER_METRE
    return np.rint(d * scale).astype(np.int64), scale


def folded_weights(scenario: Scenario, node_cost: np.ndarray) -> tuple[np.ndarray, int]:
    """(N+1, N+1) integer weights d(i, j) + (c_i + c_j) / 2 in millimetres (scale 1000) for PyVRP.

    ``node_cost``: (N,) or (N+1,) per node in distance units (the base, index N, costs 0 when absent).
    The diagonal stays 0 (no edge).
    """
    n = scenario.num_sensors
    cost = np.zeros(n + 1)
    given = np.asarray(node_cost, dtype=float)
    if given.shape not in ((n,), (n + 1,)) or not np.all(np.isfinite(given)) or np.any(given < 0):
        raise ValueError(f"node_cost must be {n} or {n + 1} finite costs >= 0, got shape {given.shape}")
    cost[: len(given)] = given
    folded = scenario.distance_matrix + (cost[:, None] + cost[None, :]) / 2.0
    np.fill_diagonal(folded, 0.0)
    return np.rint(folded * MILLIMETRES_PER_METRE).astype(np.int64), MILLIMETRES_PER_METRE


def solve_reference(
    scenario: Scenario,
    heads_allowed: np.ndarray | None = None,
    time_limit_s: float = 10.0,
    seed: int = 0,
    candidates: np.ndarray | None = None,
    node_cost: np.ndarray | None = None,
    max_iterations: int | None = None,
) -> ReferenceResult:
    """Solve the scenario's GTSP (or, with ``heads_allowed``, the TSP through fixed heads) with PyVRP.

    Args:
        scenario: the instance, with or without a base station.
        heads_allowed: optional (K,) node indices, one per cluster: only these nodes may be visited, so the
            problem is a plain TSP through them (e.g. "central sinks, optimal order").
        time_limit_s: PyVRP's search budget (s); model building comes on top.
        seed: seed of PyVRP's random number stream.
        candidates: optional (N,) bool mask of the nodes that may be sinks (the radio-range candidates,
            ``core.model.radio.sink_candidates``): each cluster's group holds only these; the descent keeps
            to them too. Ignored with ``heads_allowed``.
        node_cost: optional (N,) or (N+1,) cost of each node as a sink, in distance units (the sensor term,
            ``RouteObjective.node_cost_m``), folded into the edges (module docstring); the descent minimises
            the tour length plus these costs. ``solver_distance`` then includes them.
        max_iterations: stop PyVRP after this many iterations instead of ``time_limit_s``: the same tour
            for a seed however busy the machine is.

    Returns:
        The best tour found; see :class:`ReferenceResult`.

    Raises:
        ValueError: ``heads_allowed`` is not K node indices, one in each cluster; a cluster has no candidate;
            the time limit is not > 0.
        RuntimeError: PyVRP's best solution is infeasible or does not form one tour through every cluster.
    """
    start = time.perf_counter()
    check_time_limit(time_limit_s)
    mask = None if candidates is None or heads_allowed is not None else np.asarray(candidates, dtype=bool)
    candidates = _candidates(scenario, heads_allowed)
    if mask is not None:
        if mask.shape != (scenario.num_sensors,):
            raise ValueError(f"candidates must be a mask of {scenario.num_sensors} nodes, got {mask.shape}")
        candidates = [c[mask[c]] for c in candidates]
        empty = [k for k, c in enumerate(candidates) if not len(c)]
        if empty:
            raise ValueError(f"cluster {int(scenario.cluster_ids[empty[0]])} has no sink candidate")
    weights, scale = integer_weights(scenario)
    if node_cost is not None:
        weights, scale = folded_weights(scenario, node_cost)

    # location_node[l] is the scenario row (node index, or base_index) of PyVRP location l.
    if scenario.has_base:
        depot_cluster = -1
        depot_nodes = np.array([scenario.base_index])
    else:
        depot_cluster = int(np.argmin([len(c) for c in candidates]))
        depot_nodes = candidates[depot_cluster]
    client_nodes = [c for k, c in enumerate(candidates) if k != depot_cluster]
    location_node = np.concatenate([depot_nodes, *client_nodes])
    points = np.vstack([scenario.positions, scenario.base_station if scenario.has_base else [0.0, 0.0]])
    # A second route would save at most one whole tour; a fixed cost above that keeps the solver on one.
    fixed_cost = int(weights.max()) * (scenario.num_clusters + 1) + 1 if len(depot_nodes) > 1 else 0
    distances = weights[np.ix_(location_node, location_node)]
    data = build_data(
        points[location_node],
        [VehicleType(num_available=1, fixed_cost=fixed_cost)] * len(depot_nodes),
        [len(nodes) for nodes in client_nodes],
        distances,
        np.zeros_like(distances),
    )
    result = search(data, time_limit_s, seed, max_iterations)
    heads, order, solver_distance = _tour(scenario, result, location_node, len(depot_nodes), depot_cluster)
    pyvrp_length = scenario.tour_length(heads, order)
    heads, order, length = descend(
        scenario, heads, order, fixed_heads=heads_allowed is not None, candidates=mask, node_cost=node_cost
    )
    return ReferenceResult(
        heads=heads,
        order=order,
        tour_length=length,
        pyvrp_tour_length=pyvrp_length,
        solver_distance=solver_distance,
        weight_scale=scale,
        iterations=int(result.num_iterations),
        wall_s=time.perf_counter() - start,
    )


def reference_for_central(scenario: Scenario, time_limit_s: float = 10.0, seed: int = 0) -> ReferenceResult:
    """The best tour PyVRP finds through the clusters' central nodes (``scenario.central_nodes``).

    This is the "central sinks, optimal order" baseline: the heads are fixed, only the order is optimised.
    """
    return solve_reference(
        scenario, heads_allowed=scenario.central_nodes, time_limit_s=time_limit_s, seed=seed
    )


def _candidates(scenario: Scenario, heads_allowed: np.ndarray | None) -> list[np.ndarray]:
    """For every cluster, the node indices the tour may visit there: all members, or the one allowed head."""
    if heads_allowed is None:
        return list(scenario.members)
    heads = np.asarray(heads_allowed)
    k = scenario.num_clusters
    if heads.shape != (k,) or not np.issubdtype(heads.dtype, np.integer):
        raise ValueError(
            f"heads_allowed must be {k} integer node indices, got shape {heads.shape} and dtype {heads.dtype}"
        )
    if np.any(heads < 0) or np.any(heads >= scenario.num_sensors):
        raise ValueError(f"heads_allowed must be node indices in 0..{scenario.num_sensors - 1}")
    wrong = np.flatnonzero(scenario.cluster[heads] != np.arange(k))
    if len(wrong):
        c = int(wrong[0])
        raise ValueError(f"heads_allowed[{c}] = {int(heads[c])} is not a node of cluster {c}")
    return [heads[c : c + 1].astype(np.int64) for c in range(k)]


def _tour(
    scenario: Scenario,
    result: pyvrp.Result,
    location_node: np.ndarray,
    num_depots: int,
    depot_cluster: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Turn PyVRP's best solution into (heads (K,), order (K,), route distance in integer units)."""
    best = result.best
    routes = best.routes()
    if not best.is_feasible() or not best.is_complete() or len(routes) != 1:
        raise RuntimeError(
            f"PyVRP returned no feasible single tour for {scenario.name!r}: feasible={best.is_feasible()}, "
            f"complete={best.is_complete()}, routes={len(routes)}, "
            f"missing groups={best.num_missing_groups()}, "
            f"missing clients={best.num_missing_clients()}"
        )
    (visited,) = route_stops(best, location_node[num_depots:])
    if depot_cluster >= 0:
        visited = np.concatenate([[location_node[routes[0].start_depot()]], visited])
    heads, order = sinks_and_order(scenario, visited, "tour")
    return heads, order, int(routes[0].distance())
