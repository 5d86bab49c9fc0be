"""What the three PyVRP references share: the checks of their inputs, the generalized model they build and
the decoding of PyVRP's routes back into sinks and a visiting order.

Every reference (``reference``, ``sortie_reference``, ``makespan_reference``) maps the GTSP onto PyVRP the
same way: the depots are the first locations, then the clients; every cluster is a required group of
optional clients, one per sink candidate (a cluster with one candidate is a plain required client), so
exactly one sink per cluster is visited. They differ in their depots, vehicle types and edge weights.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyvrp
from pyvrp.stop import MaxIterations, MaxRuntime

from core.model.scenario import Scenario


@dataclass(frozen=True)
class VehicleType:
    """One PyVRP vehicle type, based at one depot (it starts and ends there)."""

    num_available: int = 1
    fixed_cost: int = 0
    shift_duration: int | None = None
    """The longest route it may fly, in the duration matrix's units (None: no limit)."""


def check_time_limit(time_limit_s: object) -> None:
    """Raise ValueError unless ``time_limit_s`` is a finite number > 0."""
    if not (isinstance(time_limit_s, (int, float)) and np.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"time_limit_s must be a finite number > 0, got {time_limit_s!r}")


def candidate_groups(scenario: Scenario, candidates: np.ndarray | None) -> list[np.ndarray]:
    """For every cluster, its members that may be sinks (all of them without a ``candidates`` mask).

    Raises:
        ValueError: a cluster has no candidate (named by its id).
    """
    mask = np.ones(scenario.num_sensors, dtype=bool) if candidates is None else np.asarray(candidates, bool)
    groups = [members[mask[members]] for members in scenario.members]
    for c, g in enumerate(groups):
        if not len(g):
            raise ValueError(f"cluster {int(scenario.cluster_ids[c])} has no sink candidate")
    return groups


def check_node_costs(node_cost: np.ndarray, count: int, name: str) -> np.ndarray:
    """``node_cost`` as a float array of ``count`` finite costs >= 0, or ValueError naming ``name``."""
    cost = np.asarray(node_cost, dtype=float)
    if cost.shape != (count,) or not np.all(np.isfinite(cost)) or np.any(cost < 0):
        raise ValueError(f"{name} must be {count} finite costs >= 0")
    return cost


def fold_node_costs(weights: np.ndarray, half_cost: np.ndarray) -> np.ndarray:
    """Integer edge weights with half of each endpoint's cost added (``half_cost``: (L,) per location, in the
    weights' units), so a route's weight is its edges plus its visited nodes' costs; the diagonal stays 0."""
    folded = weights + np.rint(half_cost[:, None] + half_cost[None, :]).astype(np.int64)
    np.fill_diagonal(folded, 0)
    return folded


def build_data(
    points: np.ndarray,
    vehicle_types: Sequence[VehicleType],
    groups: Sequence[int],
    distances: np.ndarray,
    durations: np.ndarray,
    service: Sequence[int] | None = None,
) -> pyvrp.ProblemData:
    """PyVRP's problem: one depot per vehicle type at the first locations, then every group's clients.

    Args:
        points: (L, 2) coordinates of the locations: the depots first, then the clients group by group.
        vehicle_types: one per depot, in the depots' order.
        groups: how many clients each group (cluster) has, in order; a group of one is a required client.
        distances, durations: (L, L) integer matrices over the locations (PyVRP's objective and the
            durations its shift limits bound).
        service: optional per group, the service duration of each of its clients.
    """
    model = pyvrp.Model()
    locations = [model.add_location(x=float(x), y=float(y)) for x, y in points]
    for at, vehicle in enumerate(vehicle_types):
        depot = model.add_depot(locations[at])
        limit = {} if vehicle.shift_duration is None else {"shift_duration": vehicle.shift_duration}
        model.add_vehicle_type(
            num_available=vehicle.num_available,
            start_depot=depot,
            end_depot=depot,
            fixed_cost=vehicle.fixed_cost,
            **limit,
        )
    at = len(vehicle_types)
    for c, size in enumerate(groups):
        group = model.add_client_group(required=True) if size > 1 else None
        duration = {} if service is None else {"service_duration": int(service[c])}
        for _ in range(size):
            model.add_client(locations[at], required=group is None, group=group, **duration)
            at += 1
    # Model.add_edge takes one Python call per pair; the data object accepts the whole matrix at once.
    return model.data().replace(distance_matrices=[distances], duration_matrices=[durations])


def search(
    data: pyvrp.ProblemData, time_limit_s: float, seed: int, max_iterations: int | None = None
) -> pyvrp.Result:
    """PyVRP's iterated local search on ``data`` for ``time_limit_s`` seconds, or (``max_iterations``) for
    that many iterations whatever the time: the same answer for a seed however busy the machine is."""
    if max_iterations is not None:
        if not isinstance(max_iterations, int) or isinstance(max_iterations, bool) or max_iterations < 1:
            raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        stop = MaxIterations(max_iterations)
    else:
        stop = MaxRuntime(float(time_limit_s))
    return pyvrp.solve(data, stop=stop, seed=int(seed), collect_stats=False, display=False)


def route_stops(solution: pyvrp.Solution, client_nodes: np.ndarray) -> list[np.ndarray]:
    """The scenario node index of every client visit of each non-empty route, in visiting order
    (``client_nodes``: the node index of each client, in the order the clients were added)."""
    routes = [r for r in solution.routes() if len(r)]
    return [client_nodes[np.array([a.idx for a in r if a.is_client()], dtype=np.int64)] for r in routes]


def sinks_and_order(scenario: Scenario, stops: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(heads (K,), order (K,)) of stops that visit every cluster once; RuntimeError naming ``what`` else."""
    clusters = scenario.cluster[stops]
    k = scenario.num_clusters
    if len(stops) != k or len(np.unique(clusters)) != k:
        raise RuntimeError(
            f"PyVRP's {what} for {scenario.name!r}: {len(stops)} nodes visited in "
            f"{len(np.unique(clusters))} of {k} clusters"
        )
    heads = np.empty(k, dtype=np.int64)
    heads[clusters] = stops
    return heads, clusters.astype(np.int64)
