"""The CHP's best reply when the route is flown in sorties from several sites: sinks and order per sortie.

``core.game.localsearch`` improves the route as one tour from the base. That is what the UAV flies while
one battery carries it; with launch sites (``Scenario.sites``) every sortie takes off from and lands at its
own site, so the sinks that make the base's tour shortest can be far from the sites that fly them.
``polish_sorties`` descends on the route's actual cost (``RouteObjective.cost``): for the route's exact
split, every sortie in turn gets, from each site, its order by 2-opt and Or-opt and its exact best sinks (a
shortest path through its clusters' candidate layers from the site and back, with the sensor term); the
cheapest is kept; the route is split again and the pass repeats while the cost falls.
"""

from __future__ import annotations

import numpy as np

from core.game.localsearch import EPS, improve_order


def sortie_sinks(
    scenario,
    site: int,
    clusters: np.ndarray,
    candidates: np.ndarray | None = None,
    node_cost: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """The exact best sinks of a sortie flying ``clusters`` in this order from ``site`` and back.

    Returns (sinks, cost): (len(clusters),) node indices and the sortie's horizontal length plus the
    sinks' ``node_cost`` (distance units; ``node_cost`` is indexed by node).
    """
    d, to_site = scenario.distance_matrix, scenario.site_distances[site]
    layers = []
    for c in clusters:
        m = scenario.members[c]
        if candidates is not None and candidates[m].any():
            m = m[candidates[m]]
        layers.append(m)
    extra = (lambda nodes: 0.0) if node_cost is None else (lambda nodes: np.asarray(node_cost)[nodes])
    cost = to_site[layers[0]] + extra(layers[0])
    back = []
    for prev, cand in zip(layers[:-1], layers[1:]):
        total = cost[:, None] + d[np.ix_(prev, cand)] + extra(cand)
        back.append(total.argmin(axis=0))
        cost = total.min(axis=0)
    total = cost + to_site[layers[-1]]
    j = int(total.argmin())
    sinks = np.empty(len(layers), dtype=np.int64)
    for i in range(len(layers) - 1, -1, -1):
        sinks[i] = layers[i][j]
        if i:
            j = int(back[i - 1][j])
    return sinks, float(total.min())


def _sortie_distances(scenario, site: int, nodes: np.ndarray) -> np.ndarray:
    """(k+1, k+1) distances between a sortie's sinks, index k its site (``improve_order``'s layout)."""
    k = len(nodes)
    out = np.zeros((k + 1, k + 1))
    out[:k, :k] = scenario.distance_matrix[np.ix_(nodes, nodes)]
    out[k, :k] = out[:k, k] = scenario.site_distances[site, nodes]
    return out


def polish_sorties(
    objective, heads: np.ndarray, order: np.ndarray, max_passes: int = 20
) -> tuple[np.ndarray, np.ndarray, float]:
    """Descend on ``objective``'s cost of the route over its sorties (module docstring).

    Returns (heads, order, cost), never costlier than the route given. A scenario without a base station has
    no sorties: the route comes back as it is.
    """
    s = objective.scenario
    heads = np.asarray(heads, dtype=np.int64).copy()
    order = np.asarray(order, dtype=np.int64).copy()
    cost = objective.cost(heads, order, s.tour_length(heads, order))
    if not s.has_base:
        return heads, order, cost
    mask = objective.mask if objective.restricted else None
    node_cost = None if objective.node_cost_m is None else objective.node_cost_m[: s.num_sensors]
    for _ in range(max_passes):
        new_heads, new_order = heads.copy(), order.copy()
        for sortie in objective.plan(heads, order).sorties:
            given = order[sortie.start : sortie.stop]
            best = (np.inf, given, heads[given])
            for site in range(s.num_sites):
                seg, sinks = given, heads[given]
                for _ in range(2):  # the order for the sinks, then the sinks for that order
                    sub = improve_order(_sortie_distances(s, site, sinks), np.arange(len(seg)), True)
                    seg = seg[sub]
                    sinks, value = sortie_sinks(s, site, seg, mask, node_cost)
                if value < best[0] - EPS:
                    best = (value, seg, sinks)
            _, seg, sinks = best
            new_order[sortie.start : sortie.stop] = seg
            new_heads[seg] = sinks
        new_cost = objective.cost(new_heads, new_order, s.tour_length(new_heads, new_order))
        if new_cost >= cost - EPS * max(1.0, abs(cost)):
            break
        heads, order, cost = new_heads, new_order, new_cost
    return heads, order, cost
