"""The reference for ``--objective makespan`` with M UAVs: the shortest longest UAV time PyVRP finds.

PyVRP minimises a sum (distance or duration), not a maximum, so the min-max problem is solved by bisection
on the routes' duration limit (the classic reduction of a min-max VRP to a sequence of feasibility
problems):

* M vehicles of one type (the UAVs) leave the base (the depot) and come back; every cluster is a required
  group of optional clients (its sink candidates), as in ``core.routing.reference``;
* the duration of an edge = its flight time d / v (every edge to or from the base also carries the climb or
  the descent h, Model note 2), a client's service duration = its hover time c_i / r_trans (eq 6), in ms;
* the objective (distance) = the same times, plus the sensor term when ``node_cost_j`` is given (each
  node's cost in seconds at the flight power, half on each edge of the node, as ``core.routing.reference``
  folds node costs), so PyVRP minimises the total time under the limit;
* probe 0 has no limit; every further probe sets every vehicle's ``shift_duration`` to the middle of the
  interval [lower bound, best longest route so far]: a feasible answer lowers the upper end to its own
  longest route, an infeasible one raises the lower end. The lower bound starts at the longest "out to
  the cluster's nearest candidate, hover, back" of any cluster (no UAV plan can be shorter); the search
  stops when the interval is within ``tolerance`` or after ``probes`` probes.

Every probe's routes, one after the other, form a visiting order, priced by the exact makespan split of
``core.model.sorties`` (M UAVs, battery sorties): never longer than PyVRP's own M routes where each fits one
battery, since their partition is one of the split's candidates. Where a UAV's route needs more than one
battery the split adds its returns to the base, which PyVRP's duration limit does not see (its vehicles
have one route each): the reference is then a heuristic upper bound. The probe with the lowest cost
(makespan at the flight power, plus the sensor term) is kept.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from pyvrp.exceptions import PenaltyBoundWarning

from core.model.energy import flight_power
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan, split_route
from core.routing import pyvrp_model as pm

MILLISECONDS_PER_SECOND = 1000


@dataclass(frozen=True)
class Probe:
    """One PyVRP solve of the bisection: its duration limit (s, None = none), whether PyVRP met it, its
    longest route (s, PyVRP's own routes; nan when it failed) and the exact split's makespan (s)."""

    limit_s: float | None
    feasible: bool
    longest_route_s: float
    makespan_s: float


@dataclass(frozen=True)
class MakespanReference:
    """PyVRP's best M-UAV plan for the makespan.

    Attributes:
        heads: (K,) node index of the visited node of each cluster.
        order: (K,) cluster indices: the UAVs' stops one after the other.
        plan: the exact makespan split of ``order`` for M UAVs (``plan.makespan_s`` is the reference).
        lower_bound_s: the bisection's final lower end (s): a true lower bound only while PyVRP's
            infeasible answers are truly infeasible (it is a heuristic).
        probes: every probe, in order.
        wall_s: wall-clock time of the whole call (s).
    """

    heads: np.ndarray
    order: np.ndarray
    plan: SortiePlan
    lower_bound_s: float
    probes: tuple[Probe, ...]
    wall_s: float


def solve_makespan_reference(
    scenario: Scenario,
    uav: UavParams,
    uavs: int,
    candidates: np.ndarray | None = None,
    time_limit_s: float = 10.0,
    seed: int = 0,
    node_cost_j: np.ndarray | None = None,
    probes: int = 8,
    tolerance: float = 0.002,
) -> MakespanReference:
    """The shortest longest UAV time PyVRP finds for ``uavs`` UAVs (module docstring).

    Args:
        scenario: an instance with a base station.
        uav: the UAV (power model and battery).
        uavs: M >= 1.
        candidates: optional (N,) bool mask of the nodes that may be sinks (the radio-range candidates).
        time_limit_s: PyVRP's whole search budget (s), shared evenly by the probes.
        seed: seed of PyVRP's random number stream.
        node_cost_j: optional (N,) cost of each node as a sink (J), the sensor term; the kept probe is the
            one with the least makespan x flight power + the sinks' costs.
        probes: the most PyVRP solves (>= 1; probe 0 has no limit).
        tolerance: stop when the bisection interval is within this fraction of its upper end.

    Raises:
        ValueError: no base station, launch sites (not planned here), a cluster without a candidate, bad
            numbers.
        RuntimeError: PyVRP found no solution even without a limit.
    """
    start = time.perf_counter()
    if not scenario.has_base:
        raise ValueError("a fleet needs a base station to fly from; this scenario has none")
    if scenario.num_sites > 1:
        raise ValueError(
            "the makespan reference plans the fleet from the base alone; this scenario has launch sites"
        )
    if not (isinstance(uavs, int) and not isinstance(uavs, bool) and uavs >= 1):
        raise ValueError(f"uavs must be an integer >= 1, got {uavs!r}")
    pm.check_time_limit(time_limit_s)
    if not (isinstance(probes, int) and probes >= 1):
        raise ValueError(f"probes must be an integer >= 1, got {probes!r}")
    groups = pm.candidate_groups(scenario, candidates)
    p_flight = flight_power(uav)
    cost = np.zeros(scenario.num_sensors)
    if node_cost_j is not None:
        cost = pm.check_node_costs(node_cost_j, scenario.num_sensors, "node_cost_j")

    hold = scenario.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps  # (K,) s
    location_node = np.concatenate([[scenario.base_index], *groups])
    ground = scenario.ground.distance_matrix  # times are ground lengths at the ground speed
    seconds = ground[np.ix_(location_node, location_node)] / uav.speed_mps
    climb = scenario.flight_height_m / uav.speed_mps
    seconds[0, 1:] += climb
    seconds[1:, 0] += climb
    durations = np.rint(seconds * MILLISECONDS_PER_SECOND).astype(np.int64)
    service = np.rint(hold * MILLISECONDS_PER_SECOND).astype(np.int64)
    half = np.concatenate([[0.0], cost[location_node[1:]]]) / p_flight * MILLISECONDS_PER_SECOND / 2.0
    distances = pm.fold_node_costs(durations, half)
    client_cluster = scenario.cluster[location_node[1:]]
    # No plan beats the farthest cluster's cheapest out-and-back (its hover included).
    alone = durations[0, 1:] + durations[1:, 0] + service[client_cluster]
    lower = max(float(alone[client_cluster == c].min()) for c in range(scenario.num_clusters))
    lower /= MILLISECONDS_PER_SECOND

    points = np.vstack([scenario.positions, scenario.base_station])[location_node]
    base_data = pm.build_data(
        points, [pm.VehicleType(num_available=uavs)], [len(g) for g in groups], distances, durations, service
    )
    vehicle = base_data.vehicle_type(0)
    budget = float(time_limit_s) / probes

    def probe(limit_s: float | None):
        data = base_data
        if limit_s is not None:
            limit = int(np.floor(limit_s * MILLISECONDS_PER_SECOND))
            data = base_data.replace(vehicle_types=[vehicle.replace(shift_duration=limit)])
        with warnings.catch_warnings():  # a limit below the optimum is infeasible: PyVRP warns, as it should
            warnings.simplefilter("ignore", PenaltyBoundWarning)
            best = pm.search(data, budget, seed).best
        if not best.is_feasible() or not best.is_complete():
            return None
        routes = [r for r in best.routes() if len(r)]
        heads, order = pm.sinks_and_order(
            scenario, np.concatenate(pm.route_stops(best, location_node[1:])), "routes"
        )
        plan = split_route(scenario, heads, order, uav, uavs=uavs, objective="makespan")
        longest = max(r.duration() for r in routes) / MILLISECONDS_PER_SECOND
        return heads, order, plan, longest

    found = probe(None)
    if found is None:
        raise RuntimeError(f"PyVRP found no routes for {scenario.name!r}")
    heads, order, plan, upper = found
    best_value = plan.makespan_s * p_flight + float(cost[heads].sum())
    history = [Probe(None, True, upper, plan.makespan_s)]
    while len(history) < probes and upper - lower > tolerance * upper:
        limit = (lower + upper) / 2.0
        found = probe(limit)
        if found is None:
            history.append(Probe(limit, False, float("nan"), float("nan")))
            lower = limit
            continue
        h, o, p, longest = found
        history.append(Probe(limit, True, longest, p.makespan_s))
        upper = min(longest, limit)
        value = p.makespan_s * p_flight + float(cost[h].sum())
        if value < best_value - 1e-9 * best_value:
            heads, order, plan, best_value = h, o, p, value
    return MakespanReference(
        heads=heads,
        order=order,
        plan=plan,
        lower_bound_s=lower,
        probes=tuple(history),
        wall_s=time.perf_counter() - start,
    )
