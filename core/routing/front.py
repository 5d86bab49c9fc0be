"""The UAV-vs-sensors front: the routes the energy objective picks as the sensor weight W grows.

The game minimises the UAV's energy + W x the sensors' radio energy of one collection round
(``core.routing.objective``). W = 0 is the paper's objective (the UAV alone); a large W puts every sink
where its cluster spends the least. ``sweep_front`` solves the problem for a grid of W with the
near-optimal classical reference (``core.routing.reference.solve_reference``, W entering as the node costs
W x ``sink_costs`` / (J per metre of flight), folded into PyVRP's edges) and prices each route as the
ledger does (``core.routing.ledger.route_side``: the UAV over its sorties, the sensors per round, the
network lifetime in collection rounds).

The grid (``weight_grid``) comes from the instance's own energy scales. For every cluster, moving its sink
from the W = 0 route's sink a to the member b where the cluster spends the least lengthens the tour by at
most 2 d(a, b) (the triangle inequality), so from W_c = 2 d(a, b) x (J per metre) / (cost(a) - cost(b))
on that move surely pays (a move along the route costs less, so it pays earlier). The positive weights are
spread geometrically from a quarter of the smallest W_c to the largest: below it the front is the UAV's
end, above it the sensors'. A deployment where every
W = 0 sink already is its cluster's cheapest has no trade-off; its grid then spans a hundredth to a
hundred times the W at which the sensors' term equals the UAV's energy.

Each point keeps, among all the routes the sweep found, the one with the least UAV + W x sensors for its
own W. For W1 < W2 the two chosen routes r1, r2 then satisfy U1 + W1 S1 <= U2 + W1 S2 and
U2 + W2 S2 <= U1 + W2 S1; adding them gives (W2 - W1)(S1 - S2) >= 0: a larger W never gives more sensor
energy (nor less UAV energy), whatever the solver's time budget.

With ``max_iterations`` the sweep is deterministic for a seed (PyVRP stops after that many iterations,
however busy the machine is); with a time budget alone it is so once the budget lets the search settle,
as it does on small instances. It reports its progress after each
point (``progress(done, total)``) and stops between points when ``cancel`` is set.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.model.params import GameParams, UavParams
from core.model.radio import RadioParams, sink_costs
from core.model.scenario import Scenario
from core.routing.ledger import route_side
from core.routing.objective import RouteObjective
from core.routing.reference import solve_reference

DEFAULT_POINTS = 8
"""Grid size of a sweep: W = 0 and seven positive weights."""
DEFAULT_TIME_LIMIT_S = 0.5
"""PyVRP's budget for each point (s)."""


@dataclass(frozen=True)
class FrontPoint:
    """One route on the front, priced on both sides.

    Attributes:
        sensor_weight: the W whose objective chose the route (NaN for a route no W chose: the central
            nodes', the running game's).
        heads: (K,) each cluster's sink (node index).
        order: (K,) visiting order (cluster indices).
        tour_length: the tour's horizontal length (m, or the instance's unit).
        uav_j: the UAV's energy over the route's sorties (J), as the ledger prices it.
        sorties: how many sorties it needs.
        sensor_j: all sensors' energy in one collection round with these sinks (J).
        lifetime_rounds: whole collection rounds until the first sensor's battery is empty.
    """

    sensor_weight: float
    heads: np.ndarray
    order: np.ndarray
    tour_length: float
    uav_j: float
    sorties: int
    sensor_j: float
    lifetime_rounds: int

    def cost_j(self, sensor_weight: float) -> float:
        """UAV + W x sensors for ``sensor_weight`` W (J)."""
        return self.uav_j + float(sensor_weight) * self.sensor_j


@dataclass(frozen=True)
class Front:
    """A sweep's result.

    Attributes:
        weights: the grid of W swept (ascending; W = 0 first; empty when cancelled before W = 0).
        points: one point per W done, in the grid's order (all of them unless cancelled).
        central: the central-sink route (each cluster's central node, or under a radio range its candidate
            nearest the centroid; the best order through them), priced the same way.
        cancelled: the sweep stopped before the end of the grid.
    """

    weights: tuple[float, ...]
    points: tuple[FrontPoint, ...]
    central: FrontPoint | None
    cancelled: bool

    @property
    def complete(self) -> bool:
        return not self.cancelled and len(self.points) == len(self.weights)


def price_route(
    scenario: Scenario,
    uav: UavParams,
    params: GameParams,
    heads: np.ndarray,
    order: np.ndarray,
    radio: RadioParams | None = None,
    sensor_weight: float = float("nan"),
) -> FrontPoint:
    """Place a route on the front's axes (the running game's best route, the central-sink route): its UAV
    energy over its sorties under ``params``' battery and fleet, the sensors' energy per round and the
    network lifetime."""
    radio = radio or RadioParams()
    heads = np.asarray(heads, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)
    objective = RouteObjective(scenario, uav, dataclasses.replace(params, sensor_weight=0.0), radio)
    side = route_side(objective, heads, order, radio)
    return FrontPoint(
        sensor_weight=float(sensor_weight),
        heads=heads,
        order=order,
        tour_length=float(scenario.tour_length(heads, order)),
        uav_j=side.uav_j,
        sorties=side.sorties,
        sensor_j=side.sensor_j,
        lifetime_rounds=side.lifetime_rounds,
    )


def weight_grid(
    scenario: Scenario,
    uav: UavParams,
    zero: FrontPoint,
    points: int = DEFAULT_POINTS,
    radio: RadioParams | None = None,
    candidates: np.ndarray | None = None,
) -> np.ndarray:
    """(points,) W = 0 and ``points - 1`` geometric weights from the instance's scales (module docstring).

    ``zero``: the W = 0 route; ``candidates``: the (N,) radio-range sink mask (None: every node).
    """
    if not isinstance(points, int) or isinstance(points, bool) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    radio = radio or RadioParams()
    costs = sink_costs(scenario, uav, radio)
    j_per_m = RouteObjective(scenario, uav, GameParams(), radio).j_per_m
    mask = np.ones(scenario.num_sensors, dtype=bool) if candidates is None else np.asarray(candidates, bool)
    ratios = []
    for c, members in enumerate(scenario.members):
        allowed = members[mask[members]]
        a = int(zero.heads[c])
        b = int(allowed[np.argmin(costs[allowed])])
        gain = costs[a] - costs[b]
        if gain > 0:
            ratios.append(2.0 * float(scenario.distance_matrix[a, b]) * j_per_m / gain)
    if ratios:
        low, high = min(ratios) / 4.0, max(ratios)
    else:
        even = zero.uav_j / zero.sensor_j
        low, high = even / 100.0, even * 100.0
    if points == 2:
        return np.array([0.0, high])
    return np.concatenate([[0.0], np.geomspace(low, high, points - 1)])


def sweep_front(
    scenario: Scenario,
    uav: UavParams,
    params: GameParams,
    points: int = DEFAULT_POINTS,
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    seed: int = 0,
    radio: RadioParams | None = None,
    cancel: threading.Event | None = None,
    progress: Callable[[int, int], None] | None = None,
    max_iterations: int | None = None,
) -> Front:
    """Sweep W over ``weight_grid`` and return the front (module docstring).

    Args:
        scenario: a metric instance with a base station or without one.
        uav: the UAV (energy per metre, hover, battery) and the data volume (the sensors' traffic).
        params: the battery sorties, the fleet and the radio range (its ``sensor_weight`` is ignored:
            the sweep sets its own).
        points: the grid's size (>= 2).
        time_limit_s: PyVRP's budget per point (and for the central-sink route) (s).
        seed: PyVRP's seed: the same seed and budget give the same front.
        radio: the radio model (default ``RadioParams()``).
        cancel: set it to stop the sweep after the point in progress.
        progress: called as ``progress(done, total)`` after each point (and with 0 before the first).
        max_iterations: PyVRP's iterations per point instead of ``time_limit_s`` (deterministic).

    Raises:
        ValueError: the radio range leaves a cluster without a sink candidate; bad ``points``.
    """
    radio = radio or RadioParams()
    if not isinstance(points, int) or isinstance(points, bool) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    base = RouteObjective(scenario, uav, dataclasses.replace(params, sensor_weight=0.0), radio)
    mask = base.mask if base.restricted else None
    if progress is not None:
        progress(0, points)

    def stopped() -> bool:
        return cancel is not None and cancel.is_set()

    def solve(weight: float) -> FrontPoint:
        node_cost = None
        if weight > 0:
            node_cost = np.append(weight * sink_costs(scenario, uav, radio) / base.j_per_m, 0.0)
        found = solve_reference(
            scenario,
            time_limit_s=time_limit_s,
            seed=seed,
            candidates=mask,
            node_cost=node_cost,
            max_iterations=max_iterations,
        )
        return price_route(scenario, uav, params, found.heads, found.order, radio, weight)

    central = None
    if not stopped():
        found = solve_reference(
            scenario,
            heads_allowed=base.central,
            time_limit_s=time_limit_s,
            seed=seed,
            max_iterations=max_iterations,
        )
        central = price_route(scenario, uav, params, found.heads, found.order, radio)
    found_points: list[FrontPoint] = []
    weights = np.zeros(0)  # known once the W = 0 route is
    if not stopped():
        found_points.append(solve(0.0))
        weights = weight_grid(scenario, uav, found_points[0], points, radio, mask)
        if progress is not None:
            progress(1, points)
    for w in weights[1:]:
        if stopped():
            break
        found_points.append(solve(float(w)))
        if progress is not None:
            progress(len(found_points), points)
    # Each W keeps the cheapest route found at any W for its own cost: the front is then monotone.
    chosen = []
    for point in found_points:
        w = point.sensor_weight
        best = min(found_points, key=lambda p: (p.cost_j(w), p.sensor_j))
        chosen.append(dataclasses.replace(best, sensor_weight=w))
    return Front(
        weights=tuple(float(w) for w in weights),
        points=tuple(chosen),
        central=central,
        cancelled=len(found_points) < points,
    )
