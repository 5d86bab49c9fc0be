"""Limbic vs central, computed: a route for hand-picked sinks, and what each cluster's sink move saved.

``route_for_sinks`` answers "what if these clusters used these sinks?": the sinks a person fixes stay, the
others are either chosen exactly for the order or kept where they are, and the visiting order is the
local search's (``core.routing.localsearch.descend``: 2-opt/Or-opt on the order, the exact best sinks, to a
fixed point), started from a route the caller gives (the game's best, say). It takes milliseconds at paper
scale, so a dashboard can price a click at once.

``cluster_breakdown`` explains the gap between the central-sink route (every sink at its cluster's central
node, the best order through them) and the game's route, cluster by cluster: how far each sink moved from
the central node and how much tour length and energy that move saves on the game's route (the route with
only that cluster's sink put back at its central node is that much longer). What the single moves do not
account for (a different visiting order, two neighbouring sinks that moved together) is ``rest``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from core.game.events import route_energy
from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.routing.localsearch import best_heads, descend, double_bridge
from core.routing.objective import RouteObjective

Others = Literal["best", "keep"]


@dataclass(frozen=True)
class PickedRoute:
    """The best route the local search finds with some sinks fixed by hand.

    Attributes:
        heads: (K,) sink node of every cluster (the fixed ones as given).
        order: (K,) visiting order (cluster indices).
        tour_length: horizontal closed-tour length in the instance's convention.
        energy_j: E_total (eq 1) under the UAV given, climb and descent included (over its sorties when an
            objective is given).
        cost_j: the route's cost as the game prices it (``RouteObjective.cost``: the UAV's energy plus
            W x the sensors' energy per round when the sensor weight W > 0); ``energy_j`` if no objective.
        fixed: the clusters whose sink was fixed, ascending.
        others: "best" (the other sinks chosen for the order) or "keep" (left where they were).
        wall_s: seconds the search took.
    """

    heads: np.ndarray
    order: np.ndarray
    tour_length: float
    energy_j: float
    fixed: tuple[int, ...]
    others: Others
    wall_s: float
    cost_j: float = float("nan")


def check_picks(scenario: Scenario, fixed: Mapping[int, int]) -> dict[int, int]:
    """``fixed`` as {cluster: node index}; ValueError in one line if a node is not a sensor of its cluster."""
    out: dict[int, int] = {}
    for c, node in fixed.items():
        c, node = int(c), int(node)
        if not 0 <= c < scenario.num_clusters:
            raise ValueError(f"cluster index {c} is not in 0..{scenario.num_clusters - 1}")
        if not 0 <= node < scenario.num_sensors or int(scenario.cluster[node]) != c:
            cid = int(scenario.cluster_ids[c])
            raise ValueError(f"node index {node} is not a sensor of cluster {cid}")
        out[c] = node
    return out


def route_for_sinks(
    scenario: Scenario,
    uav: UavParams,
    fixed: Mapping[int, int],
    heads: np.ndarray,
    order: np.ndarray,
    others: Others = "best",
    more_orders: Iterable[np.ndarray] = (),
    kicks: int = 16,
    seed: int = 0,
    objective: RouteObjective | None = None,
) -> PickedRoute:
    """The route with the sinks ``fixed`` (cluster -> node index) and the best order the local search finds.

    ``heads``/``order``: the route to start from (e.g. the game's best); the other clusters' sinks start
    there and, with ``others="best"``, are then chosen exactly for the order (``"keep"``: they stay).
    ``more_orders``: further visiting orders to start from (the best result is kept). Then ``kicks`` times
    the search starts again, alternately from the best order kicked by a double-bridge
    (``localsearch.double_bridge``) and from a random order (both drawn from ``seed``), the sinks first
    chosen for it, and the result is kept when shorter (iterated local search: a single descent stops in a
    local optimum). The result is never longer than the starting route with the fixed sinks put in: with
    nothing fixed and ``others="keep"`` it is at most the route given. Deterministic for a given ``seed``.

    ``objective`` (the game's ``RouteObjective``): the sinks keep to its radio-range candidates (a pick
    outside them is refused in one line), the search minimises the tour length plus the sensors' term of a
    sensor weight W > 0 (``objective.node_cost_m``, as the game's own local search does), ``energy_j`` is
    the route's energy over its battery sorties and ``cost_j`` its cost, as the game's best is priced;
    without it, every node may be a sink, the length alone is minimised and ``energy_j`` is eq (1).
    """
    start = time.perf_counter()
    if others not in ("best", "keep"):
        raise ValueError(f"others must be 'best' or 'keep', got {others!r}")
    picks = check_picks(scenario, fixed)
    mask = objective.mask if objective is not None and objective.restricted else None
    if mask is not None:
        for c, node in picks.items():
            if not mask[node]:
                raise ValueError(
                    f"node {int(scenario.node_ids[node])} cannot be the sink of cluster "
                    f"{int(scenario.cluster_ids[c])}: a member is beyond the radio range "
                    f"({objective.candidates.radio_range_m:g} m)"
                )
    k = scenario.num_clusters
    base = np.asarray(heads, dtype=np.int64).copy()
    if base.shape != (k,):
        raise ValueError(f"heads must have {k} entries, got {base.shape}")
    for c, node in picks.items():
        base[c] = node
    keep = others == "keep"
    node_cost = objective.node_cost_m if objective is not None else None

    def value(h: np.ndarray, length: float) -> float:
        return length if node_cost is None else length + float(node_cost[h].sum())

    best: tuple[float, np.ndarray, np.ndarray, float] | None = None
    for start_order in (order, *more_orders):
        start_order = np.asarray(start_order, dtype=np.int64)
        if sorted(start_order.tolist()) != list(range(k)):
            raise ValueError(f"an order must be a permutation of the {k} clusters")
        h, o, length = descend(
            scenario, base, start_order, fixed_heads=keep, fixed=picks, candidates=mask, node_cost=node_cost
        )
        if best is None or value(h, length) < best[3] - 1e-9:
            best = (length, h, o, value(h, length))
    rng = np.random.default_rng(seed)
    for i in range(max(0, int(kicks))):
        if i % 2:  # a fresh random order: on a few clusters a double-bridge has few distinct kicks
            kicked = rng.permutation(k)
            if not scenario.has_base:
                kicked = np.concatenate([[0], kicked[kicked != 0]])
        else:
            kicked = double_bridge(best[2], rng, fixed_first=not scenario.has_base)
        # the sinks follow the kick first
        h = best[1] if keep else best_heads(scenario, kicked, picks, mask, node_cost)
        h, o, length = descend(
            scenario, h, kicked, fixed_heads=keep, fixed=picks, candidates=mask, node_cost=node_cost
        )
        if value(h, length) < best[3] - 1e-9:
            best = (length, h, o, value(h, length))
    length, h, o, _ = best
    energy_j = float(
        route_energy(scenario, uav, length) if objective is None else objective.uav_energy(h, o, length)
    )
    return PickedRoute(
        heads=np.asarray(h, dtype=np.int64).copy(),
        order=np.asarray(o, dtype=np.int64).copy(),
        tour_length=float(length),
        energy_j=energy_j,
        fixed=tuple(sorted(picks)),
        others=others,
        wall_s=time.perf_counter() - start,
        cost_j=energy_j if objective is None else float(objective.cost(h, o, length)),
    )


# ---------------------------------------------------------------------------------------------- breakdown

SORT_KEYS = ("cluster", "moved", "length_saved", "energy_saved_j", "position")


@dataclass(frozen=True)
class ClusterRow:
    """One cluster of ``cluster_breakdown``.

    Attributes:
        cluster: cluster index; ``cluster_id`` the id its file gives it.
        central_node / sink_node: node ids (as the file names them) of the central node and the game's sink.
        moved: distance from the central node to the sink (instance unit: metres for a WSN), 0 if it stayed.
        length_saved: how much longer the game's route gets with this one sink put back at its central node.
        energy_saved_j: the energy of that length (E_total is affine in the length).
        position: where the game's route visits the cluster (1 = first).
    """

    cluster: int
    cluster_id: int
    central_node: int
    sink_node: int
    moved: float
    length_saved: float
    energy_saved_j: float
    position: int


@dataclass(frozen=True)
class Breakdown:
    """Central-sink route vs the game's route, per cluster, and the part no single move explains."""

    rows: tuple[ClusterRow, ...]
    central_length: float
    game_length: float
    central_energy_j: float
    game_energy_j: float
    rest_length: float
    """Total saving minus the per-cluster savings: the visiting order and sinks that moved together."""
    rest_energy_j: float

    @property
    def length_saved(self) -> float:
        return self.central_length - self.game_length

    @property
    def energy_saved_j(self) -> float:
        return self.central_energy_j - self.game_energy_j

    @property
    def moved_count(self) -> int:
        return sum(1 for r in self.rows if r.sink_node != r.central_node)

    def sorted(self, key: str = "energy_saved_j", descending: bool = True) -> list[ClusterRow]:
        """The rows sorted by one of ``SORT_KEYS`` (ties in cluster order)."""
        if key not in SORT_KEYS:
            raise ValueError(f"sort key must be one of {', '.join(SORT_KEYS)}, got {key!r}")
        rows = sorted(self.rows, key=lambda r: r.cluster)
        return sorted(rows, key=lambda r: getattr(r, key), reverse=descending)


def cluster_breakdown(
    scenario: Scenario,
    uav: UavParams,
    central_order: np.ndarray,
    heads: np.ndarray,
    order: np.ndarray,
    central_heads: np.ndarray | None = None,
) -> Breakdown:
    """Per cluster: how far the game's sink moved off the central node and what that saves on its route.

    ``central_order``: the central-sink route's visiting order; ``central_heads`` its sinks (under a radio
    range each cluster's candidate nearest its centroid, ``objective.central_candidates``; None:
    ``scenario.central_nodes``), which a sink put back returns to;
    ``heads``/``order``: the game's route. Lengths are of the tour from the base; energies are the UAV's
    over the route's sorties (``RouteObjective.uav_energy``: eq (1) while one flight from the base fits one
    battery, else the exact split, from the launch sites too). In a wind (``scenario.air``) the energies are
    priced from the planning lengths and every length given (moved, saved, the tours) is over the ground.
    """
    heads = np.asarray(heads, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)
    central = scenario.central_nodes if central_heads is None else np.asarray(central_heads, dtype=np.int64)
    ground = scenario.ground  # itself in still air
    d = ground.distance_matrix
    game_length = scenario.tour_length(heads, order)
    central_length = scenario.tour_length(central, central_order)
    game_ground = ground.tour_length(heads, order) if ground is not scenario else game_length
    objective = RouteObjective(scenario, uav, GameParams())
    game_j = float(objective.uav_energy(heads, order, game_length))
    position = np.empty(scenario.num_clusters, dtype=np.int64)
    position[order] = np.arange(1, len(order) + 1)
    rows = []
    for c in range(scenario.num_clusters):
        if heads[c] == central[c]:
            saved = saved_ground = 0.0
        else:
            back = heads.copy()
            back[c] = central[c]
            saved = scenario.tour_length(back, order) - game_length
            saved_ground = saved if ground is scenario else ground.tour_length(back, order) - game_ground
        rows.append(
            ClusterRow(
                cluster=c,
                cluster_id=int(scenario.cluster_ids[c]),
                central_node=int(scenario.node_ids[central[c]]),
                sink_node=int(scenario.node_ids[heads[c]]),
                moved=float(d[central[c], heads[c]]),
                length_saved=float(saved_ground),
                energy_saved_j=(
                    0.0
                    if heads[c] == central[c]
                    else float(objective.uav_energy(back, order, game_length + saved)) - game_j
                ),
                position=int(position[c]),
            )
        )
    central_j = float(objective.uav_energy(central, central_order, central_length))
    if ground is not scenario:
        central_length, game_length = ground.tour_length(central, central_order), game_ground
    rest = (central_length - game_length) - sum(r.length_saved for r in rows)
    return Breakdown(
        rows=tuple(rows),
        central_length=central_length,
        game_length=game_length,
        central_energy_j=central_j,
        game_energy_j=game_j,
        rest_length=float(rest),
        rest_energy_j=float((central_j - game_j) - sum(r.energy_saved_j for r in rows)),
    )
