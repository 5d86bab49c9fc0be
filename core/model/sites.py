"""Launch sites: where to take off from when one base cannot reach every cluster on one battery.

A small UAV flies ~20 km on one battery (Benchmarks, "Missions and batteries"), so a deployment tens of
kilometres wide cannot be served from one base however the sorties are split: the farthest cluster's
cheapest out-and-back already exceeds the battery. Field crews then drive the UAV to a few *launch sites*
and fly from each. ``choose_launch_sites`` picks the fewest such sites, among the sensors' own positions
(places a crew has already been to, to install the sensors), so that every cluster has a sink candidate a
sortie from some site can visit and come back from within the usable battery:

* a site s *covers* cluster c when site -> the cluster's best-placed candidate -> site, climb, descent and
  hover included, fits ``UavParams.usable_energy_j`` (the same test as ``core.model.sorties.cluster_reach``),
  in the wind and around no-fly zones as the flights are priced;
* the base station and any launch sites the scenario already has are kept;
* the fewest further sites is a set cover: exact (every combination, smallest first) while the distinct,
  undominated coverage sets allow it, greedy beyond (``exact_limit``). Among covers of that size the one
  needing the least summed out-and-back energy over the clusters (each from its nearest covering site) is
  kept: every combination of that size over all distinct coverage sets while ``exact_limit`` allows, then
  single-site swaps over every sensor position while one lowers it.

Which site each sortie flies from is then decided by the exact split (``core.model.sorties``), the game and
the reference (PyVRP with one depot per site); the driving between sites is not counted (Model note 30).
"""

from __future__ import annotations

import itertools
from math import comb

import numpy as np
from numpy.typing import ArrayLike

from core.model.energy import flight_power
from core.model.params import UavParams
from core.model.wind import energy_factor, hover_power_in_wind, price_detours


def site_needs(
    scenario, uav: UavParams, site_xy: ArrayLike, candidates: ArrayLike | None = None
) -> np.ndarray:
    """(P, K) the least energy (J) of a sortie from each of P points that serves cluster k alone: out to the
    cluster's best-placed sink candidate and back, climb, descent and hover included (inf: no candidate)."""
    if not scenario.has_base or scenario.distance == "explicit":
        raise ValueError("launch sites need a metric scenario with a base station")
    pts = np.asarray(site_xy, dtype=float).reshape(-1, 2)
    mask = np.ones(scenario.num_sensors, dtype=bool) if candidates is None else np.asarray(candidates, bool)
    if mask.shape != (scenario.num_sensors,):
        raise ValueError(f"candidates must be an (N,) mask with N = {scenario.num_sensors}")
    j_per_m = flight_power(uav) / uav.speed_mps
    wind = scenario.wind if scenario.wind is not None and not scenario.wind.calm else None
    p_hover = hover_power_in_wind(uav, wind)
    zones = getattr(scenario, "no_fly", None)
    hold_j = p_hover * scenario.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    need = np.full((len(pts), scenario.num_clusters), np.inf)
    for c, members in enumerate(scenario.members):
        nodes = np.asarray(members)[mask[members]]
        if len(nodes):  # one cluster at a time: P x N distances at once would not fit for large N
            to = scenario.positions[nodes][None, :, :] - pts[:, None, :]
            d = np.linalg.norm(to, axis=-1)
            if scenario.distance == "euc_2d":
                d = np.floor(d + 0.5)
            if zones is not None:  # around no-fly zones: the detoured lengths, as the flights have them
                d = zones.lengths(pts, scenario.positions[nodes], d)
                if scenario.distance == "euc_2d":
                    d = np.floor(d + 0.5)
            if wind is None:
                out_and_back = 2.0 * d
            else:  # out and back cost differently in a wind (core.model.wind)
                out = d * energy_factor(to[..., 0], to[..., 1], uav, wind)
                back = d * energy_factor(-to[..., 0], -to[..., 1], uav, wind)
                if zones is not None:  # a detour priced piece by piece, each way
                    price_detours(scenario, pts, scenario.positions[nodes], d, out, uav, wind)
                    price_detours(scenario, scenario.positions[nodes], pts, d.T, back.T, uav, wind)
                out_and_back = out + back
            need[:, c] = j_per_m * (out_and_back.min(axis=1) + 2.0 * scenario.flight_height_m) + hold_j[c]
    return need


def choose_launch_sites(
    scenario, uav: UavParams, candidates: ArrayLike | None = None, exact_limit: int = 200_000
) -> np.ndarray:
    """The fewest further launch sites (module docstring): an (L, 2) array of positions (m), (0, 2) when the
    scenario's sites already reach every cluster.

    Args:
        scenario: a metric scenario with a base station (and perhaps launch sites already).
        uav: the UAV (power model and battery).
        candidates: optional (N,) mask of the nodes that may be sinks (the radio-range candidates).
        exact_limit: the most combinations the exact search may try before it settles for greedy.

    Raises:
        ValueError: a cluster that no site could serve, not even one at its own sink (its hover and climb
            alone exceed the battery), or without a sink candidate; the message names it.
    """
    limit = uav.usable_energy_j
    placed = site_needs(scenario, uav, scenario.sites, candidates).min(axis=0)
    open_ = np.flatnonzero(placed > limit)
    if not len(open_):
        return np.zeros((0, 2))
    pool = scenario.positions
    need = site_needs(scenario, uav, pool, candidates)[:, open_]  # (N, U)
    covers = need <= limit
    alone = covers.any(axis=0)
    if not alone.all():
        c = int(open_[np.flatnonzero(~alone)[0]])
        if not np.isfinite(need[:, np.flatnonzero(~alone)[0]]).any():
            raise ValueError(f"cluster {int(scenario.cluster_ids[c])} has no sink candidate")
        raise ValueError(
            f"cluster {int(scenario.cluster_ids[c])} cannot be served on {limit / 3600:.1f} Wh usable even "
            "from a launch site at its own sink (its climb and hover alone exceed the battery)"
        )
    # One representative per distinct coverage set (the one needing the least energy), undominated only.
    spent = np.where(covers, need, 0.0).sum(axis=1)
    best: dict[bytes, int] = {}
    for p in np.flatnonzero(covers.any(axis=1)):
        key = np.packbits(covers[p]).tobytes()
        if key not in best or spent[p] < spent[best[key]]:
            best[key] = int(p)
    distinct = list(best.values())
    reps = np.array(distinct, dtype=np.int64)
    sets = covers[reps].astype(np.int64)
    size = sets.sum(axis=1)
    inside = sets @ sets.T == size[:, None]  # inside[p, q]: p's clusters are all q's
    dominated = (inside & (size[None, :] > size[:, None])).any(axis=1)
    reps = [int(p) for p in reps[~dominated]]
    greedy = _greedy(covers, need, reps)
    chosen = greedy
    tried = 0
    for size in range(1, len(greedy) + 1):
        if tried + comb(len(reps), size) > exact_limit:
            break
        tried += comb(len(reps), size)
        found = [
            combo for combo in itertools.combinations(reps, size) if covers[list(combo)].any(axis=0).all()
        ]
        if found:
            chosen = list(found[0])
            break
    chosen = _least_energy(need, covers, chosen, distinct, exact_limit)
    return pool[np.array(sorted(chosen), dtype=np.int64)].copy()


def _least_energy(need: np.ndarray, covers: np.ndarray, chosen: list[int], distinct: list[int], limit: int):
    """The cover of ``len(chosen)`` sites with the least ``_cover_energy``: every combination over the
    distinct coverage sets while ``limit`` allows, then single-site swaps over every position."""
    size = len(chosen)
    value = _cover_energy(need, covers, chosen)
    if comb(len(distinct), size) <= limit:
        for combo in itertools.combinations(distinct, size):
            if covers[list(combo)].any(axis=0).all():
                v = _cover_energy(need, covers, combo)
                if v < value - 1e-9 * max(1.0, value):
                    chosen, value = list(combo), v
    improved = True
    while improved:
        improved = False
        for i in range(size):
            for p in range(len(covers)):
                trial = chosen[:i] + [p] + chosen[i + 1 :]
                if p in chosen or not covers[trial].any(axis=0).all():
                    continue
                v = _cover_energy(need, covers, trial)
                if v < value - 1e-9 * max(1.0, value):
                    chosen, value, improved = trial, v, True
    return chosen


def _cover_energy(need: np.ndarray, covers: np.ndarray, sites) -> float:
    """Summed over the clusters: the least out-and-back energy from the given sites."""
    return float(np.where(covers[list(sites)], need[list(sites)], np.inf).min(axis=0).sum())


def _greedy(covers: np.ndarray, need: np.ndarray, reps: list[int]) -> list[int]:
    """Greedy set cover: the site covering most open clusters, ties to the least energy over them."""
    open_ = np.ones(covers.shape[1], dtype=bool)
    chosen: list[int] = []
    while open_.any():
        gain = covers[reps][:, open_].sum(axis=1)
        energy = np.where(covers[reps][:, open_], need[reps][:, open_], 0.0).sum(axis=1)
        top = np.flatnonzero(gain == gain.max())
        p = reps[int(top[np.argmin(energy[top])])]
        chosen.append(p)
        open_ &= ~covers[p]
    return chosen
