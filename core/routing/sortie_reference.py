"""The reference when one battery is not enough: PyVRP with the energy limit as a route duration limit.

Every sortie is a PyVRP route from the base (the depot) and back, so several vehicles of one type stand for
the sorties (battery swaps between them; sorties are independent, so M UAVs change nothing in the total
energy). With launch sites (``Scenario.sites``) every site is a depot with its own vehicle type, so PyVRP
chooses which site each sortie flies from (a multi-depot problem). The units are millijoules of the UAV's
energy model (eqs 1-7):

* the distance and duration of an edge = the energy of flying it, E_flight = P_flight / v x d; every edge to
  or from the base also carries the climb or the descent h (2h per sortie, Model note 2);
* a client's service duration = its hover energy P_hover c_i / r_trans (eq 6);
* every vehicle's ``shift_duration`` = the usable battery (``UavParams.usable_energy_j``).

The objective (distance) is then the sorties' total flight energy; the hover energy is the same for every
solution. With ``node_cost_j`` (the sensor term, ``--sensor-weight``) every edge's *distance* also carries
half of each endpoint's cost, so a solution's distance is its flight energy plus its sinks' costs (every
visited client has one edge in and one out); the durations, which the battery limits, do not. Each cluster
is a required group of optional clients, one per candidate node (all members, or the radio-range
candidates), so exactly one sink per cluster is visited.

PyVRP's solution is finished by the exact split of its own routes, one after the other, as one visiting
order (``core.model.sorties.split_route``): never worse than PyVRP's own trips, which are one split of it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pyvrp
from pyvrp.stop import MaxRuntime

from core.model.energy import flight_power, hover_power
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan, split_route

MILLIJOULES_PER_JOULE = 1000


@dataclass(frozen=True)
class SortieReference:
    """PyVRP's best multi-sortie plan.

    Attributes:
        heads: (K,) node index of the visited node of each cluster.
        order: (K,) cluster indices: the sorties' stops one after the other.
        plan: the sorties over ``order`` (the exact split; ``plan.energy_j`` is the reference energy).
        pyvrp_energy_j: the energy of PyVRP's own trips (>= ``plan.energy_j``).
        pyvrp_sorties: how many trips PyVRP used.
        iterations: iterations of PyVRP's search.
        wall_s: wall-clock time of the whole call (s).
    """

    heads: np.ndarray
    order: np.ndarray
    plan: SortiePlan
    pyvrp_energy_j: float
    pyvrp_sorties: int
    iterations: int
    wall_s: float


def solve_sortie_reference(
    scenario: Scenario,
    uav: UavParams,
    candidates: np.ndarray | None = None,
    time_limit_s: float = 10.0,
    seed: int = 0,
    node_cost_j: np.ndarray | None = None,
) -> SortieReference:
    """The least-energy set of battery-feasible sorties PyVRP finds (module docstring).

    Args:
        scenario: an instance with a base station.
        uav: the UAV (power model and battery).
        candidates: optional (N,) bool mask of the nodes that may be sinks (e.g. the radio-range candidates);
            every cluster needs at least one.
        time_limit_s: PyVRP's search budget (s).
        seed: seed of PyVRP's random number stream.
        node_cost_j: optional (N,) cost of each node as a sink (J): W x its cluster's sensor energy per round
            (``RouteObjective``); PyVRP minimises the flight energy plus these (module docstring).

    Raises:
        ValueError: no base station, a cluster without a candidate, a stop out of reach on one battery, or a
            time limit that is not > 0.
        RuntimeError: PyVRP found no feasible solution.
    """
    start = time.perf_counter()
    if not scenario.has_base:
        raise ValueError("sorties need a base station to return to; this scenario has none")
    if not (isinstance(time_limit_s, (int, float)) and np.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"time_limit_s must be a finite number > 0, got {time_limit_s!r}")
    mask = np.ones(scenario.num_sensors, dtype=bool) if candidates is None else np.asarray(candidates, bool)
    groups = [members[mask[members]] for members in scenario.members]
    for c, g in enumerate(groups):
        if not len(g):
            raise ValueError(f"cluster {int(scenario.cluster_ids[c])} has no sink candidate")

    j_per_m = flight_power(uav) / uav.speed_mps
    hold = scenario.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    sites = scenario.num_sites
    clients = np.concatenate(groups)
    # Locations: the S sites (depots) first, then the clients; d between them all.
    points = np.vstack([scenario.sites, scenario.positions[clients]])
    d = np.zeros((len(points), len(points)))
    d[:sites, sites:] = scenario.site_distances[:, clients]
    d[sites:, :sites] = d[:sites, sites:].T
    d[sites:, sites:] = scenario.distance_matrix[np.ix_(clients, clients)]
    energy = d * j_per_m
    climb = scenario.flight_height_m * j_per_m
    energy[:sites, sites:] += climb
    energy[sites:, :sites] += climb
    weights = np.rint(energy * MILLIJOULES_PER_JOULE).astype(np.int64)
    service = np.rint(hover_power(uav) * hold * MILLIJOULES_PER_JOULE).astype(np.int64)
    limit = int(np.floor(uav.usable_energy_j * MILLIJOULES_PER_JOULE))
    out_and_back = (weights[:sites, sites:] + weights[sites:, :sites].T).min(axis=0)
    out_and_back += service[scenario.cluster[clients]]
    for c, g in enumerate(groups):
        reachable = out_and_back[np.isin(clients, g)] <= limit
        if not reachable.any():
            where = "the base" if sites == 1 else f"the base or any of its {sites - 1} launch site(s)"
            raise ValueError(
                f"cluster {int(scenario.cluster_ids[c])} is out of reach: no sink can be visited from "
                f"{where} and left on one usable battery ({uav.usable_energy_j / 3600:.1f} Wh)"
            )

    model = pyvrp.Model()
    locations = [model.add_location(x=float(x), y=float(y)) for x, y in points]
    for site in range(sites):
        depot = model.add_depot(locations[site])
        model.add_vehicle_type(
            num_available=scenario.num_clusters, start_depot=depot, end_depot=depot, shift_duration=limit
        )
    at = sites
    for c, g in enumerate(groups):
        group = model.add_client_group(required=True) if len(g) > 1 else None
        for _ in g:
            model.add_client(
                locations[at], service_duration=int(service[c]), required=group is None, group=group
            )
            at += 1
    distances = weights
    if node_cost_j is not None:
        cost = np.asarray(node_cost_j, dtype=float)
        if cost.shape != (scenario.num_sensors,) or not np.all(np.isfinite(cost)) or np.any(cost < 0):
            raise ValueError(f"node_cost_j must be {scenario.num_sensors} finite costs >= 0")
        half = np.concatenate([np.zeros(sites), cost[clients]]) * MILLIJOULES_PER_JOULE / 2.0
        distances = weights + np.rint(half[:, None] + half[None, :]).astype(np.int64)
        np.fill_diagonal(distances, 0)
    data = model.data().replace(distance_matrices=[distances], duration_matrices=[weights])
    result = pyvrp.solve(
        data, stop=MaxRuntime(float(time_limit_s)), seed=int(seed), collect_stats=False, display=False
    )
    best = result.best
    if not best.is_feasible() or not best.is_complete():
        raise RuntimeError(
            f"PyVRP found no feasible set of sorties for {scenario.name!r}: feasible={best.is_feasible()}, "
            f"missing groups={best.num_missing_groups()}"
        )
    # Client c sits at location S + c (the depots are locations 0..S-1); a visit's idx counts the clients.
    routes = [r for r in best.routes() if len(r)]
    visited = [clients[np.array([a.idx for a in r if a.is_client()], dtype=np.int64)] for r in routes]
    stops = np.concatenate(visited)
    clusters = scenario.cluster[stops]
    if len(np.unique(clusters)) != scenario.num_clusters or len(stops) != scenario.num_clusters:
        raise RuntimeError(f"PyVRP's sorties for {scenario.name!r} do not visit every cluster once")
    heads = np.empty(scenario.num_clusters, dtype=np.int64)
    heads[clusters] = stops
    order = clusters.astype(np.int64)
    pyvrp_energy = 0.0
    at = 0
    for route, route_nodes in zip(routes, visited):
        sub = order[at : at + len(route_nodes)]
        length = scenario.flight_length(heads, sub, int(route.start_depot()))
        pyvrp_energy += j_per_m * length + hover_power(uav) * float(hold[sub].sum())
        at += len(route_nodes)
    plan = split_route(scenario, heads, order, uav)
    return SortieReference(
        heads=heads,
        order=order,
        plan=plan,
        pyvrp_energy_j=pyvrp_energy,
        pyvrp_sorties=len(visited),
        iterations=int(result.num_iterations),
        wall_s=time.perf_counter() - start,
    )
