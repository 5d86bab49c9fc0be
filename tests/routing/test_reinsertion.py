"""Cluster reinsertion: a cluster's place in the order and its sink moved together (Model note 32)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core.model.nofly import NoFlyZones
from core.model.params import UavParams
from core.model.scenario import Scenario, ScenarioError
from core.model.wind import Wind, in_wind
from core.routing.localsearch import best_heads, descend, reinsert_clusters

WALL = NoFlyZones((np.array([[450.0, -50.0], [550.0, -50.0], [550.0, 800.0], [450.0, 800.0]]),), ("wall",))


def _walled(seed: int, k: int = 5, per: int = 3, base: bool = True, **kw) -> Scenario:
    rng = np.random.default_rng(seed)
    centres = np.column_stack([rng.uniform(100, 900, k), rng.uniform(0, 1000, k)])
    pos = np.repeat(centres, per, axis=0) + rng.normal(0, 80, (k * per, 2))
    return Scenario(
        positions=pos,
        cluster=np.repeat(np.arange(k), per),
        node_ids=np.arange(k * per),
        cluster_ids=np.arange(k),
        base_station=np.array([0.0, 500.0]) if base else None,
        flight_height_m=100.0,
        name=f"walled-{seed}",
        **kw,
    )


def _buildable(seed: int):
    """Walled 7-cluster scenarios from ``seed`` on, skipping those with a cluster wholly inside the wall."""
    for trial in itertools.count(seed, 100):
        try:
            yield _walled(trial, k=7, no_fly=WALL)
        except ScenarioError:
            continue


def _brute_force(s: Scenario, mask: np.ndarray) -> float:
    k = s.num_clusters
    orders = (
        itertools.permutations(range(k))
        if s.has_base
        else ((0, *p) for p in itertools.permutations(range(1, k)))
    )
    return min(s.tour_length(best_heads(s, np.array(o), candidates=mask), np.array(o)) for o in orders)


def test_a_cluster_on_the_wrong_side_of_a_wall_is_moved_with_its_sink():
    s = _walled(5, no_fly=WALL)
    mask = ~s.in_no_fly
    heads, order = np.array([2, 5, 8, 11, 14]), np.array([3, 2, 0, 1, 4])
    # The two best replies alone are stuck here: neither the order nor the sinks can improve by themselves.
    h, o, stuck = descend(s, heads, order, candidates=mask)
    assert stuck == pytest.approx(s.tour_length(heads, order))
    h2, o2, length = descend(s, heads, order, candidates=mask, reinsertion=True)
    assert length < stuck - 50.0
    assert length == pytest.approx(_brute_force(s, mask))
    assert sorted(o2) == list(range(5))
    assert all(mask[h2]) and all(s.cluster[h2] == np.arange(5))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("kind", ["walls", "wind", "cycle"])
def test_a_move_never_lengthens_the_tour_and_keeps_it_valid(seed, kind):
    rng = np.random.default_rng(100 + seed)
    if kind == "walls":
        s = next(_buildable(seed))
    elif kind == "wind":
        s = in_wind(_walled(seed, k=7, wind=Wind(8.0, 270.0)), UavParams())
    else:
        s = _walled(seed, k=7, base=False)
    mask = np.ones(s.num_sensors, bool) if kind != "walls" else ~s.in_no_fly
    order = rng.permutation(7)
    if not s.has_base:
        order = np.concatenate([[0], rng.permutation(np.arange(1, 7))])
    heads = np.array([rng.choice(m[mask[m]]) for m in s.members])
    h, o = reinsert_clusters(s, heads, order, candidates=mask)
    assert s.tour_length(h, o) <= s.tour_length(heads, order) + 1e-9
    assert sorted(o) == list(range(7)) and all(s.cluster[h] == np.arange(7)) and all(mask[h])
    if not s.has_base:
        assert o[0] == 0  # the rooted cycle keeps its root first
    # At its fixed point no single reinsertion is cheaper (checked move by move, from scratch).
    length = s.tour_length(h, o)
    for pos in range(0 if s.has_base else 1, 7):
        for place in range(7):
            for node in s.members[o[pos]][mask[s.members[o[pos]]]]:
                new_order = list(np.delete(o, pos))
                new_order.insert(place if s.has_base else max(place, 1), o[pos])
                new_heads = h.copy()
                new_heads[o[pos]] = node
                assert s.tour_length(new_heads, np.array(new_order)) >= length - 1e-6


def _game_at(s: Scenario, heads: np.ndarray, order: np.ndarray):
    from core.game.game import StackelbergGame

    game = StackelbergGame(s, "gf-dueling", 0)
    game.best_heads, game.best_order = heads.copy(), order.copy()
    game.best_length = s.tour_length(heads, order)
    game.best_cost = game.objective.cost(heads, order, game.best_length)
    return game


def test_the_game_moves_both_at_an_equilibrium_around_zones():
    s = _walled(5, no_fly=WALL)
    game = _game_at(s, np.array([2, 5, 8, 11, 14]), np.array([3, 2, 0, 1, 4]))
    stuck = game.best_length
    game._move_both()
    assert game.best_length < stuck - 50.0
    assert game.best_length == pytest.approx(_brute_force(s, ~s.in_no_fly))


def test_in_still_open_air_the_game_does_not_play_the_move():
    """Straight legs keep the plain alternation, so their results stay those from before the move."""
    s = _walled(5)
    heads, order = np.array([2, 5, 8, 11, 14]), np.array([3, 2, 0, 1, 4])
    h, o = reinsert_clusters(s, heads, order)
    assert s.tour_length(h, o) < s.tour_length(heads, order) - 1e-6  # the move would find something
    game = _game_at(s, heads, order)
    game._move_both()
    assert np.array_equal(game.best_order, order) and np.array_equal(game.best_heads, heads)


def _scan_reinsertion(s, heads, order, candidates=None, node_cost=None):
    """The move one cluster at a time: each cluster's places in the tour without it, scanned in turn."""
    d, members = s.distance_matrix, s.members
    if candidates is not None:
        members = [m[candidates[m]] if candidates[m].any() else m for m in members]
    heads, order = heads.copy(), order.copy()
    offset, first = (1, 0) if s.has_base else (0, 1)
    while True:
        stops = heads[order]
        if s.has_base:
            stops = np.concatenate([[s.base_index], stops])
        best_gain, best_move = 0.0, None
        for pos in range(first, len(order)):
            i = pos + offset
            v, prev, nxt = stops[i], stops[i - 1], stops[(i + 1) % len(stops)]
            saved = d[prev, v] + d[v, nxt] - d[prev, nxt]
            rest = np.delete(stops, i)
            a, b = rest, np.roll(rest, -1)
            cand = members[order[pos]]
            added = d[np.ix_(a, cand)] + d[np.ix_(cand, b)].T - d[a, b][:, None]
            if node_cost is not None:
                added = added + (node_cost[cand] - node_cost[v])[None, :]
            edge, j = np.unravel_index(int(np.argmin(added)), added.shape)
            gain = float(added[edge, j] - saved)
            if gain < best_gain - 1e-9 * max(1.0, abs(saved)):
                best_gain, best_move = gain, (pos, int(edge), int(cand[j]))
        if best_move is None:
            return heads, order
        pos, edge, node = best_move
        cluster = order[pos]
        order = np.insert(np.delete(order, pos), edge + 1 - offset, cluster)
        heads[cluster] = node


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("kind", ["walls", "wind", "cycle", "open"])
def test_the_priced_table_makes_the_moves_a_scan_of_every_place_makes(seed, kind):
    """The pass that keeps every insertion's price in a table (three columns re-priced per move) picks
    the same moves, ties included, as scanning each cluster's places one cluster at a time."""
    rng = np.random.default_rng(200 + seed)
    k = 7 if kind == "walls" else 11
    if kind == "walls":
        s = next(_buildable(seed))
    elif kind == "wind":
        s = in_wind(_walled(seed, k=k, per=4, wind=Wind(8.0, 270.0)), UavParams())
    else:
        s = _walled(seed, k=k, per=4, base=kind == "open")
    mask = ~s.in_no_fly if kind == "walls" else rng.random(s.num_sensors) < 0.7
    order = rng.permutation(k)
    if not s.has_base:
        order = np.concatenate([[0], rng.permutation(np.arange(1, k))])
    heads = np.array([rng.choice(m[mask[m]]) if mask[m].any() else m[0] for m in s.members])
    node_cost = rng.uniform(0, 60, s.num_sensors + 1) if seed % 2 else None
    for candidates in (None, mask):
        want = _scan_reinsertion(s, heads, order, candidates, node_cost)
        got = reinsert_clusters(s, heads, order, candidates, node_cost)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
