"""The CHP's best reply when the route is flown in sorties from several sites: sinks and order per sortie.

``core.routing.localsearch`` improves the route as one tour from the base. That is what the UAV flies while
one battery carries it; with launch sites (``Scenario.sites``) every sortie takes off from and lands at its
own site, so the sinks that make the base's tour shortest can be far from the sites that fly them.
``polish_sorties`` descends on the route's actual cost (``RouteObjective.cost``): for the route's exact
split, every sortie in turn gets, from each site, its order by 2-opt and Or-opt and its exact best sinks (a
shortest path through its clusters' candidate layers from the site and back, with the sensor term); the
cheapest is kept; the route is split again and the pass repeats while the cost falls.

The split only cuts the visiting order where it stands, and an order made for the base's tour can hide a
better plan: clusters near the base at both ends of the tour and the rest best flown from a launch site, say.
So the descent also tries to *cut a sortie's loop in two*: every stretch of the sortie becomes a sortie of
its own and the rest another (its two pieces joined where the stretch was, or by the loop's ends), each
priced from its own best site with the current sinks, all stretches at once with cumulative sums (and each
part as a cycle entered at its best edge). The most promising cuts (``CUT_CANDIDATES`` per sortie, both
parts within the battery, up to ``CUT_SLACK`` worse than the sortie: the parts' own sinks may pay for it)
give each part its own order and exact sinks from its best site, are put one after the other in the order
and descended as above, and the first that lowers the route's cost is kept. Sorties are
independent, so a sortie's stretch may also move next to another's (*joins*), where the split can fly the
two as one: the split prices every such move, and the cheapest few below the route's cost are descended.
"""

from __future__ import annotations

import itertools

import numpy as np

from core.model.energy import flight_power, hover_power
from core.routing.localsearch import EPS, improve_order

CUT_CANDIDATES = 3
"""Cuts of a sortie's loop descended per sortie and pass (the most promising by their estimated gain)."""
CUT_SLACK = 0.05
"""A cut priced with the current sinks may cost up to this share of the sortie's energy more and still be
descended (its parts' own sinks may pay for it)."""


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


def _reorder(scenario, site: int, seg: np.ndarray, sinks: np.ndarray, by_cluster: bool = True):
    """(seg, sinks) of a sortie reordered by 2-opt and Or-opt from ``site`` with its sinks fixed; ``sinks``
    is indexed by cluster (``by_cluster``) or holds the sortie's sinks in ``seg``'s order."""
    nodes = sinks[seg] if by_cluster else sinks
    sub = improve_order(_sortie_distances(scenario, site, nodes), np.arange(len(seg)), True)
    return seg[sub], nodes[sub]


def _sortie_distances(scenario, site: int, nodes: np.ndarray) -> np.ndarray:
    """(k+1, k+1) distances between a sortie's sinks, index k its site (``improve_order``'s layout)."""
    k = len(nodes)
    out = np.zeros((k + 1, k + 1))
    out[:k, :k] = scenario.distance_matrix[np.ix_(nodes, nodes)]
    out[k, :k] = out[:k, k] = scenario.site_distances[site, nodes]
    return out


def polish_sorties(
    objective, heads: np.ndarray, order: np.ndarray, max_passes: int = 20, cuts: bool = True
) -> tuple[np.ndarray, np.ndarray, float]:
    """Descend on ``objective``'s cost of the route over its sorties, cutting sortie loops in two and moving
    sorties next to each other where that helps (module docstring; ``cuts=False``: the descent alone, and
    each sortie tried from its own site and the one its exact sinks prefer, not reordered from every site:
    the quick reply for many candidates).

    Returns (heads, order, cost), never costlier than the route given. A scenario without a base station has
    no sorties: the route comes back as it is.
    """
    s = objective.scenario
    heads = np.asarray(heads, dtype=np.int64).copy()
    order = np.asarray(order, dtype=np.int64).copy()
    if not s.has_base:
        return heads, order, objective.cost(heads, order, s.tour_length(heads, order))
    heads, order, cost = _descend(objective, heads, order, max_passes, every_site=cuts)
    for _ in range(2 * len(order) if cuts else 0):  # each kept move lowers the cost
        joins = [(heads, o) for o in _joins(objective, heads, order, cost)]
        for h, o in _cuts(objective, heads, order) + joins:
            h, o, c = _descend(objective, h, o, max_passes)
            if c < cost - EPS * max(1.0, abs(cost)):
                heads, order, cost = h, o, c
                break
        else:
            break
    return heads, order, cost


def _joins(objective, heads: np.ndarray, order: np.ndarray, cost: float) -> list[np.ndarray]:
    """Orders in which one sortie's stretch is moved next to another's (either side), so that the split can
    fly the two as one: sorties are independent, so their order in the visiting order is free. The ones the
    split prices below ``cost`` come first, at most ``CUT_CANDIDATES``."""
    s = objective.scenario
    segments = [order[x.start : x.stop] for x in objective.plan(heads, order).sorties]
    found = []
    for a, b in itertools.permutations(range(len(segments)), 2):
        rest = [seg for k, seg in enumerate(segments) if k != b]
        at = a if a < b else a - 1
        new = np.concatenate(rest[: at + 1] + [segments[b]] + rest[at + 1 :])
        value = objective.cost(heads, new, s.tour_length(heads, new))
        if value < cost - EPS * max(1.0, abs(cost)):
            found.append((value, new))
    found.sort(key=lambda f: f[0])
    return [new for _, new in found[:CUT_CANDIDATES]]


def _cuts(objective, heads: np.ndarray, order: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Routes (heads, order) in which one sortie's loop is cut into two parts flown one after the other,
    each with its own order and exact sinks from its best site (module docstring): at most
    ``CUT_CANDIDATES`` per sortie, the most promising by their estimate with the current sinks."""
    s, uav = objective.scenario, objective.uav
    d, site_d = s.distance_matrix, s.site_distances
    j_per_m = flight_power(uav) / uav.speed_mps
    hold_j = hover_power(uav) * s.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    climb = 2.0 * s.flight_height_m
    mask = objective.mask if objective.restricted else None
    node_cost = None if objective.node_cost_m is None else objective.node_cost_m[: s.num_sensors]
    out = []
    for sortie in objective.plan(heads, order).sorties:
        seg = order[sortie.start : sortie.stop]
        m = len(seg)
        if m < 2:
            continue
        nodes = heads[seg]
        path = np.concatenate([[0.0], np.cumsum(d[nodes[:-1], nodes[1:]])])  # n_0 -> n_k
        held = np.concatenate([[0.0], np.cumsum(hold_j[seg])])
        i, j = np.triu_indices(m + 1, k=1)  # arc A = positions i..j-1; arc B = the others
        keep = ~((i == 0) & (j == m))
        i, j = i[keep], j[keep]
        inner_a = path[j - 1] - path[i]
        ends_a = (site_d[:, nodes[i]] + site_d[:, nodes[j - 1]]).min(axis=0)
        hold_a = held[j] - held[i]
        e_a = j_per_m * (ends_a + inner_a + climb) + hold_a
        # Arc B's two pieces, positions 0..i-1 and j..m-1 (one may be empty), joined either way round.
        first, last = np.maximum(i - 1, 0), np.minimum(j, m - 1)
        head_len = np.where(i > 0, path[first], 0.0)  # n_0 -> n_{i-1}
        tail_len = np.where(j < m, path[m - 1] - path[last], 0.0)  # n_j -> n_{m-1}
        both = (i > 0) & (j < m)
        variants = (  # (inner length, first node, last node, positions in flying order)
            # "extract": n_0 .. n_{i-1}, bridge to n_j .. n_{m-1} (the loop without arc A)
            (head_len + tail_len + np.where(both, d[nodes[first], nodes[last]], 0.0),
             np.where(i > 0, nodes[0], nodes[last]), np.where(j < m, nodes[m - 1], nodes[first]),
             lambda a, b: np.concatenate([np.arange(0, a), np.arange(b, m)])),
            # "wrap": n_j .. n_{m-1}, then n_0 .. n_{i-1} (closing the loop's ends instead)
            (head_len + tail_len + np.where(both, d[nodes[m - 1], nodes[0]], 0.0),
             np.where(j < m, nodes[last], nodes[0]), np.where(i > 0, nodes[first], nodes[m - 1]),
             lambda a, b: np.concatenate([np.arange(b, m), np.arange(0, a)])),
        )  # fmt: skip
        found = []
        for inner_b, start_b, end_b, positions in variants:
            ends_b = (site_d[:, start_b] + site_d[:, end_b]).min(axis=0)
            e_b = j_per_m * (ends_b + inner_b + climb) + (held[m] - hold_a)
            gain = sortie.energy_j - (e_a + e_b)
            ok = (gain > 0) & (e_a <= uav.usable_energy_j) & (e_b <= uav.usable_energy_j)
            found += [(float(gain[c]), int(i[c]), int(j[c]), positions) for c in np.flatnonzero(ok)]
        # Each part as a cycle, entered and left at its best edge from its best site (the descent then
        # finds that rotation): what the two fixed-order variants miss when a part wants another way round.
        extract = variants[0][3]
        for c in range(len(i)):
            a, b = int(i[c]), int(j[c])
            parts = (nodes[a:b], nodes[extract(a, b)])
            lengths = [_cycle_from_best_site(s, part) for part in parts]
            energies = [j_per_m * (ln + climb) for ln in lengths]
            energies[0] += hold_a[c]
            energies[1] += held[m] - hold_a[c]
            gain = sortie.energy_j - sum(energies)
            # with the current sinks a cut may look a little worse and still pay once each part has its
            # own sinks: the descent decides
            if gain > -CUT_SLACK * sortie.energy_j and max(energies) <= uav.usable_energy_j:
                found.append((float(gain), a, b, extract))
        found.sort(key=lambda f: -f[0])
        tried = set()
        for _, a, b, positions in found:
            if (a, b) in tried:  # the same parts, whichever estimate found them
                continue
            tried.add((a, b))
            if len(tried) > CUT_CANDIDATES:
                break
            # Each part flown as a sortie of its own: its order and exact sinks from its best site (with the
            # sinks it had, the split would often fly the two as one again).
            new_heads, pieces = heads.copy(), []
            for part in (seg[a:b], seg[positions(a, b)]):
                best = None
                for site in range(s.num_sites):
                    p, _ = _reorder(s, site, part, heads)
                    sinks, value = sortie_sinks(s, site, p, mask, node_cost)
                    if best is None or value < best[0]:
                        best = (value, p, sinks)
                _, part, sinks = best
                new_heads[part] = sinks
                pieces.append(part)
            new = order.copy()
            new[sortie.start : sortie.stop] = np.concatenate(pieces)
            out.append((new_heads, new))
    return out


def _cycle_from_best_site(scenario, nodes: np.ndarray) -> float:
    """The length of the cycle through ``nodes`` (in this order) flown from the best site, entered and left
    at its best edge: the cycle's length plus the least detour site -> u, v -> site instead of edge u -> v."""
    d, site_d = scenario.distance_matrix, scenario.site_distances
    if len(nodes) == 1:
        return float(2.0 * site_d[:, nodes[0]].min())
    u, v = nodes, np.roll(nodes, -1)
    cycle = float(d[u, v].sum())
    return cycle + float((site_d[:, u] + site_d[:, v] - d[u, v][None, :]).min())


def _descend(
    objective, heads: np.ndarray, order: np.ndarray, max_passes: int, every_site: bool = True
) -> tuple[np.ndarray, np.ndarray, float]:
    """The per-sortie descent (module docstring) from a route with a base station; ``every_site=False``:
    each sortie is reordered from its own site only."""
    s = objective.scenario
    heads, order = heads.copy(), order.copy()
    cost = objective.cost(heads, order, s.tour_length(heads, order))
    mask = objective.mask if objective.restricted else None
    node_cost = None if objective.node_cost_m is None else objective.node_cost_m[: s.num_sensors]
    for _ in range(max_passes):
        new_heads, new_order = heads.copy(), order.copy()
        for sortie in objective.plan(heads, order).sorties:
            given = order[sortie.start : sortie.stop]
            # From every site: the order for the sinks (or the order from its own site), the exact sinks for
            # that order; then the best site's order and sinks once more.
            own, _ = _reorder(s, sortie.site, given, heads)
            tries = []
            for site in range(s.num_sites):
                seg = _reorder(s, site, given, heads)[0] if every_site and site != sortie.site else own
                tries.append((site, seg, *sortie_sinks(s, site, seg, mask, node_cost)))
            site, seg, sinks, _ = min(tries, key=lambda t: t[3])
            seg, sinks = _reorder(s, site, seg, sinks, by_cluster=False)
            sinks, _ = sortie_sinks(s, site, seg, mask, node_cost)
            new_order[sortie.start : sortie.stop] = seg
            new_heads[seg] = sinks
        new_cost = objective.cost(new_heads, new_order, s.tour_length(new_heads, new_order))
        if new_cost >= cost - EPS * max(1.0, abs(cost)):
            break
        heads, order, cost = new_heads, new_order, new_cost
    return heads, order, cost
