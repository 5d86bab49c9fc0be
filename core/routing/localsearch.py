"""Local search for both partners: tour moves with the sinks fixed, and the exact best sinks for an order.

The NOP's DQN learns a visiting order; its greedy tour is a good start but rarely 2-opt optimal.
``two_opt`` and ``or_opt`` polish an order with the sinks fixed (``improve_order``, the NOP's side); both
are steepest descent on a cycle of row indices into a distance matrix, each pass pricing every move of one
kind at once with numpy, so a pass over K = 100 clusters costs well under a millisecond. ``best_heads``
chooses the exact best sink of every cluster for a fixed order (the CHP's side); ``descend`` alternates the
two to a fixed point, and ``double_bridge`` is the kick the game plays on from after an equilibrium.
``reinsert_clusters`` moves both at once (a cluster taken out and put back at its cheapest place with its
cheapest sink); ``descend(..., reinsertion=True)`` adds it to the alternation (Model note 32: played where
legs bend, around no-fly zones and in a wind; note 37: from 100 clusters on, with the kicks of a game's
finish, in still air too).
"""

from __future__ import annotations

import numpy as np

from core.model.scenario import cycle_lengths

EPS = 1e-9


def two_opt(
    d: np.ndarray, cycle: np.ndarray, max_moves: int = 10_000, asymmetric: bool = False
) -> np.ndarray:
    """Steepest-descent 2-opt on a cycle. Position 0 stays first.

    ``asymmetric``: ``d`` differs from its transpose (a wind): a move also prices the reversed segment's
    inner legs, flown the other way (from prefix sums, still one numpy step per pass)."""
    t = np.asarray(cycle, dtype=np.int64).copy()
    n = len(t)
    if n < 4:
        return t
    i_idx, j_idx = np.triu_indices(n, k=2)
    keep = ~((i_idx == 0) & (j_idx == n - 1))  # those two edges are adjacent on the cycle
    i_idx, j_idx = i_idx[keep], j_idx[keep]
    for _ in range(max_moves):
        a, b = t, np.roll(t, -1)
        delta = d[a[i_idx], a[j_idx]] + d[b[i_idx], b[j_idx]] - d[a[i_idx], b[i_idx]] - d[a[j_idx], b[j_idx]]
        if asymmetric:  # the segment t[i+1..j] is flown backwards: its inner legs change cost
            fwd = np.concatenate([[0.0], np.cumsum(d[a, b])])
            rev = np.concatenate([[0.0], np.cumsum(d[b, a])])
            delta = delta + (rev[j_idx] - rev[i_idx + 1]) - (fwd[j_idx] - fwd[i_idx + 1])
        m = int(np.argmin(delta))
        if delta[m] >= -EPS:
            break
        i, j = int(i_idx[m]), int(j_idx[m])
        t[i + 1 : j + 1] = t[i + 1 : j + 1][::-1].copy()
    return t


def or_opt(
    d: np.ndarray,
    cycle: np.ndarray,
    max_segment: int = 3,
    reverse: bool = True,
    max_moves: int = 10_000,
    asymmetric: bool = False,
) -> np.ndarray:
    """Steepest-descent Or-opt: move a run of 1..``max_segment`` nodes elsewhere (reversed too if allowed).

    Position 0 (the start: base station or the rooted cluster) never moves. ``asymmetric``: a reversed run
    also prices its inner legs flown the other way.
    """
    t = np.asarray(cycle, dtype=np.int64).copy()
    n = len(t)
    for _ in range(max_moves):
        best = (-EPS, None)
        for seg in range(1, min(max_segment, n - 2) + 1):
            # Segments start at positions 1..n-seg (never containing position 0).
            starts = np.arange(1, n - seg + 1)
            s0, s1 = t[starts], t[starts + seg - 1]
            prev, nxt = t[starts - 1], t[(starts + seg) % n]
            gain = d[prev, s0] + d[s1, nxt] - d[prev, nxt]  # (S,)
            # Insert between x = t[p] and y = t[p+1] for every edge p not touching the segment.
            p = np.arange(n)
            x, y = t[p], t[(p + 1) % n]
            ins = d[x[None, :], s0[:, None]] + d[s1[:, None], y[None, :]] - d[x, y][None, :]
            if reverse:
                ins_r = d[x[None, :], s1[:, None]] + d[s0[:, None], y[None, :]] - d[x, y][None, :]
                if asymmetric and seg > 1:
                    inner = starts[:, None] + np.arange(seg - 1)[None, :]  # legs t[q] -> t[q+1] of the run
                    turn = (d[t[inner + 1], t[inner]] - d[t[inner], t[inner + 1]]).sum(axis=1)
                    ins_r = ins_r + turn[:, None]
            else:
                ins_r = np.full_like(ins, np.inf)
            # Edge p is free when p is outside [start-1, start+seg-1] (cyclically).
            off = (p[None, :] - (starts[:, None] - 1)) % n
            free = off > seg
            for r, cost in enumerate((ins, ins_r)):
                delta = np.where(free, cost, np.inf) - gain[:, None]
                m = np.unravel_index(int(np.argmin(delta)), delta.shape)
                if delta[m] < best[0]:
                    best = (float(delta[m]), (seg, int(starts[m[0]]), int(p[m[1]]), r == 1))
        if best[1] is None:
            break
        seg, start, p, rev = best[1]
        piece = t[start : start + seg].copy()
        if rev:
            piece = piece[::-1]
        after = int(t[p])  # insert after this node, wherever it lands once the piece is out
        rest = np.concatenate([t[:start], t[start + seg :]])
        k = int(np.flatnonzero(rest == after)[0])
        t = np.concatenate([rest[: k + 1], piece, rest[k + 1 :]])
    return t


def improve_cycle(d: np.ndarray, cycle: np.ndarray) -> np.ndarray:
    """2-opt and Or-opt, alternated until neither improves; on an asymmetric ``d`` (a wind, or an explicit
    matrix) both price the legs a reversed segment flies the other way."""
    asymmetric = not bool(np.array_equal(d, d.T))
    t = np.asarray(cycle, dtype=np.int64).copy()
    length = float(cycle_lengths(d, t))
    while True:
        t = two_opt(d, t, asymmetric=asymmetric)
        t = or_opt(d, t, asymmetric=asymmetric)
        new = float(cycle_lengths(d, t))
        if new >= length - EPS:
            return t
        length = new


def improve_order(head_distances: np.ndarray, order: np.ndarray, has_base: bool) -> np.ndarray:
    """A visiting order at least as short as ``order`` through the same sinks.

    Args:
        head_distances: (K+1, K+1) from ``Scenario.head_distances`` (index K = the start).
        order: (K,) cluster indices; without a base station it starts with cluster 0 (the rooted cycle).
        has_base: whether the tour starts and ends at the base station (index K).
    """
    order = np.asarray(order, dtype=np.int64)
    k = len(order)
    if has_base:
        cycle = improve_cycle(head_distances, np.concatenate([[k], order]))
        return cycle[1:]
    cycle = improve_cycle(head_distances[:k, :k], order)
    return np.roll(cycle, -int(np.flatnonzero(cycle == order[0])[0]))


def best_heads(
    scenario,
    order: np.ndarray,
    fixed: dict[int, int] | None = None,
    candidates: np.ndarray | None = None,
    node_cost: np.ndarray | None = None,
) -> np.ndarray:
    """The exact best sink of every cluster for a fixed visiting order (a shortest path through the layers).

    With a base station the path runs base -> cluster order[0] -> ... -> order[-1] -> base. Without one the
    tour is a cycle; it is cut at its smallest cluster and every node of that cluster is tried as the start.
    Cost: sum of n_i n_(i+1) per start, a few milliseconds for the shared instances.

    ``fixed`` (cluster -> node index) pins those clusters' sinks: their layer holds that one node.
    ``candidates`` ((N,) bool, e.g. the radio-range mask) keeps every other layer to those nodes.
    ``node_cost`` ((N+1,), in distance units) is added for each chosen sink (the sensors' energy term).
    """
    order = np.asarray(order, dtype=np.int64)
    d = scenario.distance_matrix
    members = scenario.members
    if candidates is not None:
        members = [m[candidates[m]] if candidates[m].any() else m for m in members]
    if fixed:
        members = list(members)
        for c, node in fixed.items():
            members[c] = np.array([node], dtype=np.int64)
    if scenario.has_base:
        starts, seq = [scenario.base_index], order
    else:
        cut = int(np.argmin([len(members[c]) for c in order]))
        seq = np.roll(order, -cut)
        starts, seq = list(members[seq[0]]), seq[1:]
    best_cost, best = np.inf, None
    for start in starts:
        cost = np.zeros(1)
        prev = np.array([start])
        back = []
        for c in seq:
            cand = members[c]
            total = cost[:, None] + d[np.ix_(prev, cand)]
            if node_cost is not None:
                total = total + node_cost[cand][None, :]
            back.append(total.argmin(axis=0))
            cost = total.min(axis=0)
            prev = cand
        total = cost + d[prev, start]
        if node_cost is not None and not scenario.has_base:
            total = total + node_cost[start]
        j = int(total.argmin())
        if total[j] < best_cost - EPS:
            best_cost = float(total[j])
            heads = np.empty(scenario.num_clusters, dtype=np.int64)
            for c, arg in zip(seq[::-1], back[::-1]):
                heads[c] = members[c][j]
                j = int(arg[j])
            if not scenario.has_base:
                heads[order[np.flatnonzero(np.isin(order, seq, invert=True))[0]]] = start
            best = heads
    return best


def reinsert_clusters(
    scenario,
    heads: np.ndarray,
    order: np.ndarray,
    candidates: np.ndarray | None = None,
    node_cost: np.ndarray | None = None,
    max_moves: int = 10_000,
) -> tuple[np.ndarray, np.ndarray]:
    """GTSP cluster reinsertion (the insertion move of Gutin & Karapetyan 2010), steepest descent.

    A move takes one cluster out of the tour and puts it back between the two consecutive stops where it
    costs least, with the sink (among ``candidates``) that costs least there: the order and that cluster's
    sink change together, which neither ``improve_order`` (sinks fixed) nor ``best_heads`` (order fixed)
    can do alone. Legs are priced from row to column of ``Scenario.distance_matrix`` (a wind's planning
    lengths, detours around zones); ``node_cost`` as in ``best_heads``. Without a base station the cycle's
    root (``order[0]``) keeps its place. Returns (heads, order), never longer than the route given.

    What inserting cluster c's sinks into the leg leaving each stop costs is kept in a (clusters, stops,
    sinks) table (without ``node_cost``, only each leg's cheapest sink: (clusters, stops)); a move changes
    three legs, so only their three columns are priced again. Among equal moves the first in tour order
    wins, as when each cluster's places are scanned in turn.
    """
    d = scenario.distance_matrix
    members = scenario.members
    if candidates is not None:
        members = [m[candidates[m]] if candidates[m].any() else m for m in members]
    heads = np.asarray(heads, dtype=np.int64).copy()
    order = np.asarray(order, dtype=np.int64).copy()
    k = len(order)
    base = scenario.has_base
    first = 0 if base else 1  # a rooted cycle keeps order[0] first
    n_stops = k + int(base)
    if k - first < 1 or n_stops < 3:
        return heads, order
    width = max(len(m) for m in members)
    cand = np.zeros((k, width), dtype=np.int64)  # each cluster's sinks, padded
    pad = np.ones((k, width), dtype=bool)
    for c, m in enumerate(members):
        cand[c, : len(m)], pad[c, : len(m)] = m, False
    # A stop is a cluster 0..K-1 or the base station K; its leg runs to the next stop of the tour.
    ident = np.concatenate([[k], order]) if base else order.copy()
    node = np.append(heads, scenario.base_index if base else -1)

    def legs_from(u: np.ndarray) -> np.ndarray:
        """(K, len(u), sinks): inserting each cluster's sinks into the legs leaving stops ``u``."""
        pos = where[u]
        a, b = node[u], node[ident[(pos + 1) % n_stops]]
        into = d[a[None, :, None], cand[:, None, :]] + d[cand[:, None, :], b[None, :, None]]
        return into - d[a, b][None, :, None]

    where = np.full(k + 1, n_stops, dtype=np.int64)  # the base has no stop in a cycle
    where[ident] = np.arange(n_stops)
    moving = order[first:]  # the clusters that may move, in tour order
    rows = np.arange(len(moving))
    if node_cost is None:  # a leg's cheapest sink per cluster suffices: (clusters, stops), not x sinks
        cheap = np.full((k, k + 1), np.inf)
        sink = np.zeros((k, k + 1), dtype=np.int64)

        def reprice(u: np.ndarray) -> None:
            legs = np.where(pad[:, None, :], np.inf, legs_from(u))
            j = legs.argmin(axis=2)
            sink[:, u], cheap[:, u] = j, np.take_along_axis(legs, j[..., None], axis=2)[..., 0]
    else:  # each sink's own sensor cost, less the present sink's, is added per pass, as the scan adds it
        table = np.full((k, k + 1, width), np.inf)

        def reprice(u: np.ndarray) -> None:
            table[:, u] = legs_from(u)

    reprice(ident)
    for _ in range(max_moves):
        i = where[moving]
        v, prev, nxt = node[moving], node[ident[i - 1]], node[ident[(i + 1) % n_stops]]
        saved = d[prev, v] + d[v, nxt] - d[prev, nxt]
        cs = cand[moving]
        merged = d[prev[:, None], cs] + d[cs, nxt[:, None]] - d[prev, nxt][:, None]  # back where it was
        if node_cost is None:
            merged = np.where(pad[moving], np.inf, merged)
            merged_sink = merged.argmin(axis=1)
            added = cheap[moving]  # (movers, stops): a copy
            added[rows, ident[i - 1]] = merged[rows, merged_sink]
            added[rows, moving] = np.inf  # the leg leaving the cluster itself is gone with it
            low = added.min(axis=1)
            # the first of the lowest in tour order (the leg's sink: its first cheapest), as a scan finds
            at_all = np.where(added == low[:, None], where[None, :], n_stops).min(axis=1)
        else:
            added = table[moving].copy()  # (movers, stops, sinks)
            added[rows, ident[i - 1]] = merged
            added[rows, moving] = np.inf
            added = added + (node_cost[cs] - node_cost[v][:, None])[:, None, :]
            added[np.broadcast_to(pad[moving][:, None, :], added.shape)] = np.inf
            low = added.min(axis=(1, 2))
            places = (where[:, None] * width + np.arange(width))[None]
            rank = np.where(added == low[:, None, None], places, np.inf)
            flat = rank.reshape(len(moving), -1).min(axis=1).astype(np.int64)
        best_gain, best = 0.0, None
        for r in range(len(moving)):  # the first of the best, with the tolerance of each cluster's own saving
            gain = float(low[r] - saved[r])
            if gain < best_gain - EPS * max(1.0, abs(float(saved[r]))):
                best_gain, best = gain, r
        if best is None:
            break
        cluster = int(moving[best])
        pred = int(ident[where[cluster] - 1])
        if node_cost is None:
            at = int(at_all[best])  # insert after the stop now at position ``at``
            after = int(ident[at])
            j = int(merged_sink[best]) if after == pred else int(sink[cluster, after])
        else:
            at, j = divmod(int(flat[best]), width)
            after = int(ident[at])
        if after != pred:  # else back where it was, with another sink
            rest = np.delete(ident, where[cluster])
            ident = np.insert(rest, int(np.flatnonzero(rest == after)[0]) + 1, cluster)
        node[cluster] = heads[cluster] = int(cand[cluster, j])
        where[ident] = np.arange(n_stops)
        reprice(np.unique([pred, after, cluster]))
        order = ident[1:] if base else ident.copy()
        moving = order[first:]
    return heads, order


def double_bridge(order: np.ndarray, rng: np.random.Generator, fixed_first: bool = False) -> np.ndarray:
    """The classic 4-opt kick A B C D -> A C B D on three random cut points (2-opt cannot undo it)."""
    order = np.asarray(order, dtype=np.int64)
    lo = 1 if fixed_first else 0
    n = len(order)
    if n - lo < 4:
        return order.copy()
    a, b, c = np.sort(rng.choice(np.arange(lo + 1, n), size=3, replace=False))
    return np.concatenate([order[:a], order[b:c], order[a:b], order[c:]])


def descend(
    scenario,
    heads: np.ndarray,
    order: np.ndarray,
    fixed_heads: bool = False,
    fixed: dict[int, int] | None = None,
    candidates: np.ndarray | None = None,
    node_cost: np.ndarray | None = None,
    reinsertion: bool = False,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Alternate the two best replies (order by ``improve_order``, sinks by ``best_heads``) to a fixed point.

    Returns (heads, order, tour length), never costlier than the route given. ``fixed_heads``: order only;
    ``fixed`` (cluster -> node index): those sinks stay, the others are chosen (``heads`` should hold them).
    ``candidates`` ((N,) bool): sinks are chosen among these nodes only (``best_heads``). ``node_cost``
    ((N+1,) or (N,), distance units): the cost descended is the tour length plus the chosen sinks' costs.
    ``reinsertion``: each pass starts with ``reinsert_clusters`` (order and sinks moved together).
    """
    heads = np.asarray(heads, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)

    def cost(h: np.ndarray, length: float) -> float:
        return length if node_cost is None else length + float(np.asarray(node_cost)[h].sum())

    length = scenario.tour_length(heads, order)
    value = cost(heads, length)
    while True:
        start_heads, start_order = heads, order
        if reinsertion and not fixed_heads and not fixed:
            start_heads, start_order = reinsert_clusters(scenario, heads, order, candidates, node_cost)
        new_order = improve_order(scenario.head_distances(start_heads), start_order, scenario.has_base)
        new_heads = (
            start_heads if fixed_heads else best_heads(scenario, new_order, fixed, candidates, node_cost)
        )
        new_length = scenario.tour_length(new_heads, new_order)
        new_value = cost(new_heads, new_length)
        if new_value >= value - EPS * max(1.0, abs(value)):
            return heads, order, length
        heads, order, length, value = new_heads, new_order, new_length, new_value
