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

from core.model.energy import flight_power
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan, split_route
from core.model.wind import hover_power_in_wind
from core.routing import pyvrp_model as pm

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
    pm.check_time_limit(time_limit_s)
    groups = pm.candidate_groups(scenario, candidates)

    j_per_m = flight_power(uav) / uav.speed_mps
    hold = scenario.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    sites = scenario.num_sites
    clients = np.concatenate(groups)
    # Locations: the S sites (depots) first, then the clients; d between them all.
    points = np.vstack([scenario.sites, scenario.positions[clients]])
    d = np.zeros((len(points), len(points)))
    d[:sites, sites:] = scenario.site_distances[:, clients]
    d[sites:, :sites] = scenario.site_return_distances[:, clients].T  # back to each site (a wind: not d.T)
    d[sites:, sites:] = scenario.distance_matrix[np.ix_(clients, clients)]
    energy = d * j_per_m
    climb = scenario.flight_height_m * j_per_m
    energy[:sites, sites:] += climb
    energy[sites:, :sites] += climb
    weights = np.rint(energy * MILLIJOULES_PER_JOULE).astype(np.int64)
    p_hover = hover_power_in_wind(uav, scenario.wind)
    service = np.rint(p_hover * hold * MILLIJOULES_PER_JOULE).astype(np.int64)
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

    distances = weights
    if node_cost_j is not None:
        cost = pm.check_node_costs(node_cost_j, scenario.num_sensors, "node_cost_j")
        half = np.concatenate([np.zeros(sites), cost[clients]]) * MILLIJOULES_PER_JOULE / 2.0
        distances = pm.fold_node_costs(weights, half)
    vehicle = pm.VehicleType(num_available=scenario.num_clusters, shift_duration=limit)
    data = pm.build_data(
        points, [vehicle] * sites, [len(g) for g in groups], distances, weights, service=service.tolist()
    )
    result = pm.search(data, time_limit_s, seed)
    best = result.best
    if not best.is_feasible() or not best.is_complete():
        raise RuntimeError(
            f"PyVRP found no feasible set of sorties for {scenario.name!r}: feasible={best.is_feasible()}, "
            f"missing groups={best.num_missing_groups()}"
        )
    # Client c sits at location S + c (the depots are locations 0..S-1); a visit's idx counts the clients.
    routes = [r for r in best.routes() if len(r)]
    visited = pm.route_stops(best, clients)
    heads, order = pm.sinks_and_order(scenario, np.concatenate(visited), "sorties")
    pyvrp_energy = 0.0
    at = 0
    for route, route_nodes in zip(routes, visited):
        sub = order[at : at + len(route_nodes)]
        length = scenario.flight_length(heads, sub, int(route.start_depot()))
        pyvrp_energy += j_per_m * length + p_hover * float(hold[sub].sum())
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
