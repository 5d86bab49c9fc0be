"""Battery-feasible sorties: the exact optimal split of a visiting order into flights from and to the base.

A route that needs more energy than one battery holds is flown as several *sorties*, each leaving the base,
visiting a contiguous run of the order's sinks and coming back (the battery is swapped in between). For a
given visiting order the best split is a shortest path over the order (route-first, cluster-second: Beasley
1983, "Route first - cluster second methods for vehicle routing", Omega 11(4)): node i of the path is "the
first i stops are served", and an arc i -> j is the sortie base -> stop i -> ... -> stop j-1 -> base, allowed
when its energy fits the usable battery (``UavParams.usable_energy_j``). Every sortie climbs to h and
descends at the base (2h, Model note 2) and hovers c_i / r_trans at each of its sinks (eq 6).

With launch sites (``Scenario.sites``: the base station and the places the UAV is driven to) every sortie
takes off from and lands at one site, the one that makes it shortest: an arc's cost is its least over the
sites, so the split stays exact (Model note 30).

With M UAVs flying in parallel every UAV flies a contiguous stretch of the order (possibly none), split into
its own sorties; a UAV's time is the sum of its sorties' flight and hover times (battery swaps take no time).

* ``objective="energy"``: the least total energy. Sorties are independent, so that is the one-UAV split,
  whatever M; the sorties are then dealt to the UAVs in contiguous runs with the shortest longest UAV time.
* ``objective="makespan"``: the shortest longest UAV time, exactly (a DP over the stretches). The hover time
  of a stretch does not depend on its split, and a sortie's time and energy are both affine in its length,
  so each stretch's time-optimal split is also its energy-optimal one.

A stop that cannot be served even alone (out and back exceeds the usable battery) makes the plan infeasible:
it is then flown alone, and ``SortiePlan.feasible`` is False. ``cluster_reach`` says, before any game, which
clusters no sink of theirs can serve from the base, and the smallest battery that reaches them all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from core.model.energy import flight_power, hover_power
from core.model.params import UavParams
from core.model.wind import hover_power_in_wind, in_wind

OBJECTIVES = ("energy", "makespan")


@dataclass(frozen=True)
class SortieCost:
    """Who flies a sortie, from where, and what it costs: the fields a plan's ``Sortie`` and a result's
    ``core.results.SortieRecord`` share.

    Attributes:
        uav: which UAV flies it (0-based).
        length_m: flown length, climb and descent included (m).
        energy_j: its energy, eq (1) (J).
        time_s: its flight plus hover time (s).
        battery_used: ``energy_j`` over the full battery's energy (a fraction; the reserve is not usable).
        site: where it takes off and lands: 0 the base station, i >= 1 launch site i (``Scenario.sites``).
    """

    uav: int
    length_m: float
    energy_j: float
    time_s: float
    battery_used: float
    site: int = 0


@dataclass(frozen=True, kw_only=True)
class Sortie(SortieCost):
    """One flight from the base and back: the stops ``order[start:stop]`` of the visiting order, and its
    ``SortieCost`` fields.

    Attributes:
        start, stop: the half-open range of visit positions it serves.
    """

    start: int
    stop: int


@dataclass(frozen=True)
class SortiePlan:
    """Sorties in flying order, UAV by UAV (UAV 0's first, ...).

    Attributes:
        sorties: the sorties; they partition the visiting order, in order.
        energy_j: total energy of all sorties (J).
        makespan_s: the longest UAV's time (s).
        feasible: every sortie fits the usable battery.
        usable_energy_j: the limit each sortie was held to (J).
        uavs: number of UAVs planned for.
        objective: "energy" or "makespan".
    """

    sorties: tuple[Sortie, ...]
    energy_j: float
    makespan_s: float
    feasible: bool
    usable_energy_j: float
    uavs: int
    objective: str

    @property
    def battery_used_max(self) -> float:
        """The largest share of a full battery any sortie uses."""
        return max((s.battery_used for s in self.sorties), default=0.0)


class _Costs:
    """Length, energy and time of every candidate sortie order[i:j], from cumulative sums (O(S) each).

    Energies come from the planning lengths (``out``, ``back``, ``legs``: in a wind they differ from the
    ground lengths, ``core.model.wind``); flown lengths and times from the ``ground`` ones (the same arrays in
    still air)."""

    def __init__(
        self,
        to_base,
        legs,
        hold_s,
        climb_m: float,
        uav: UavParams,
        back=None,
        ground=None,
        hover_w: float | None = None,
    ) -> None:
        self.out = self._sites(to_base)  # (S, K): site s to stop k
        self.back = self.out if back is None else self._sites(back)  # (S, K): stop k back to site s
        self.legs_cum = np.concatenate([[0.0], np.cumsum(np.asarray(legs, dtype=float))])
        self.same = ground is None
        if self.same:
            self.g_out, self.g_back, self.g_legs_cum = self.out, self.back, self.legs_cum
        else:
            g_out, g_back, g_legs = ground
            self.g_out, self.g_back = self._sites(g_out), self._sites(g_back)
            self.g_legs_cum = np.concatenate([[0.0], np.cumsum(np.asarray(g_legs, dtype=float))])
        self.hold_cum = np.concatenate([[0.0], np.cumsum(np.asarray(hold_s, dtype=float))])
        self.climb = float(climb_m)
        self.j_per_m = flight_power(uav) / uav.speed_mps
        self.p_hover = hover_power(uav) if hover_w is None else float(hover_w)
        self.speed = uav.speed_mps
        self.limit = uav.usable_energy_j
        self.battery = uav.battery_j

    @staticmethod
    def _sites(a) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        return a[None, :] if a.ndim == 1 else a

    def _ends(self, i, j, ground: bool = False) -> np.ndarray:
        """(S, ...) site -> stop i plus stop j-1 -> site, for every site (i, j scalars or arrays)."""
        i, j = np.broadcast_arrays(np.asarray(i), np.asarray(j))
        if ground:
            return self.g_out[:, i] + self.g_back[:, j - 1]
        return self.out[:, i] + self.back[:, j - 1]

    def site(self, i: int, j: int) -> int:
        """The site sortie i..j-1 flies from: the one that makes it cheapest (the lowest index on a tie)."""
        return int(np.argmin(self._ends(i, j), axis=0))

    def planning_length(self, i: int, j: int) -> float:
        return self._ends(i, j).min(axis=0) + (self.legs_cum[j - 1] - self.legs_cum[i]) + self.climb

    def length(self, i: int, j: int) -> float:
        """The flown (ground) length, from the site ``site`` chooses."""
        if self.same:
            return self.planning_length(i, j)
        chosen = np.argmin(self._ends(i, j), axis=0)
        ends = np.take_along_axis(self._ends(i, j, ground=True), np.asarray(chosen)[None, ...], axis=0)[0]
        return ends + (self.g_legs_cum[j - 1] - self.g_legs_cum[i]) + self.climb

    def hold(self, i: int, j: int) -> float:
        return self.hold_cum[j] - self.hold_cum[i]

    def energy(self, i: int, j: int) -> float:
        return self.j_per_m * self.planning_length(i, j) + self.p_hover * self.hold(i, j)

    def time(self, i: int, j: int) -> float:
        return self.length(i, j) / self.speed + self.hold(i, j)

    def allowed(self, i: int, j: int) -> bool:
        """A sortie may be planned if it fits the battery; a single stop always may (flagged infeasible)."""
        return j - i == 1 or self.energy(i, j) <= self.limit

    def sortie(self, i: int, j: int, uav: int) -> Sortie:
        e = float(self.energy(i, j))
        return Sortie(
            start=i,
            stop=j,
            uav=uav,
            length_m=float(self.length(i, j)),
            energy_j=e,
            time_s=float(self.time(i, j)),
            battery_used=e / self.battery,
            site=self.site(i, j),
        )


def _paths(costs: _Costs, lo: int, hi: int, cost) -> tuple[np.ndarray, np.ndarray]:
    """Shortest paths from stop ``lo`` over the stops lo..hi-1, arc (i, j) = sortie i..j-1 at ``cost(i, j)``.

    Returns (best, prev): best[j - lo] is the least summed cost of serving stops lo..j-1 and prev[j - lo] the
    start of its last sortie, for every j in lo..hi. Ties (equal to rounding) go to fewer sorties. ``cost``
    takes an array of starts and one end (numpy, one vector step per end).
    """
    n = hi - lo
    best = np.full(n + 1, np.inf)
    best[0] = 0.0
    count = np.zeros(n + 1, dtype=np.int64)
    prev = np.zeros(n + 1, dtype=np.int64)
    for j in range(1, n + 1):
        starts = np.arange(lo, lo + j)
        allowed = (starts == lo + j - 1) | (costs.energy(starts, lo + j) <= costs.limit)
        values = np.where(allowed, best[:j] + cost(starts, lo + j), np.inf)
        least = float(values.min())
        ties = np.flatnonzero(values <= least + 1e-9 * max(1.0, abs(least)))
        i = int(ties[np.argmin(count[ties])])
        best[j], prev[j], count[j] = values[i], i, count[i] + 1
    return best, prev + lo


def _segments(prev: np.ndarray, lo: int, hi: int) -> list[tuple[int, int]]:
    """The sorties (i, j) of the shortest path from ``lo`` to ``hi`` found by ``_paths``."""
    segments = []
    j = hi
    while j > lo:
        i = int(prev[j - lo])
        segments.append((i, j))
        j = i
    return segments[::-1]


def _deal(times: list[float], uavs: int) -> list[int]:
    """Cut a sequence of sortie times into at most ``uavs`` contiguous runs with the least longest run.

    Returns the UAV of each sortie (0-based, non-decreasing).
    """
    n = len(times)
    if uavs == 1:  # one run holds every sortie: the table below would find that in n^2 / 2 steps
        return [0] * n
    cum = np.concatenate([[0.0], np.cumsum(times)])
    f = np.full((uavs + 1, n + 1), np.inf)
    arg = np.zeros((uavs + 1, n + 1), dtype=np.int64)
    f[0, 0] = 0.0
    for m in range(1, uavs + 1):
        for j in range(n + 1):
            for i in range(j + 1):
                value = max(f[m - 1, i], cum[j] - cum[i])
                if value < f[m, j]:
                    f[m, j], arg[m, j] = value, i
    owner = [0] * n
    j, m = n, uavs
    while m > 0:
        i = int(arg[m, j])
        for s in range(i, j):
            owner[s] = m - 1
        j, m = i, m - 1
    # Renumber so that the UAVs that fly are 0, 1, ... in order.
    used = sorted(set(owner))
    return [used.index(o) for o in owner]


def split_order(
    to_base_m: ArrayLike,
    legs_m: ArrayLike,
    hold_s: ArrayLike,
    uav: UavParams,
    climb_m: float = 0.0,
    uavs: int = 1,
    objective: str = "energy",
    *,
    back_m: ArrayLike | None = None,
    ground: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    hover_w: float | None = None,
) -> SortiePlan:
    """The exact optimal split of a visiting order into battery-feasible sorties (module docstring).

    Args:
        to_base_m: (K,) distance between the base and each stop, in visiting order (m); or (S, K), from
            each of S sites (the base first): each sortie then flies from the site that makes it shortest.
        legs_m: (K-1,) distance from each stop to the next (m).
        hold_s: (K,) hover time at each stop (s).
        uav: the UAV (power model and battery).
        climb_m: extra length every sortie flies (climb and descent at the base, 2h) (m).
        uavs: M, the number of UAVs flying in parallel.
        objective: "energy" (least total energy) or "makespan" (shortest longest UAV time).
        back_m: like ``to_base_m``, from each stop back to the site(s), where it differs (a wind); None: the
            same as ``to_base_m``.
        ground: (to_base, back, legs) ground lengths for the flown lengths and times, where the lengths
            above are planning lengths (a wind, ``core.model.wind``); None: the same.
        hover_w: the power of hovering at a stop (W); None: P_hover of eq (4).
    """
    to_base = np.asarray(to_base_m, dtype=float)
    if to_base.ndim not in (1, 2) or (to_base.ndim == 2 and not len(to_base)):
        raise ValueError(f"to_base_m must have shape (K,) or (S, K) with S >= 1, got {to_base.shape}")
    k = to_base.shape[-1]
    if k == 0:
        raise ValueError("a visiting order needs at least one stop")
    if np.shape(legs_m) != (k - 1,) or np.shape(hold_s) != (k,):
        raise ValueError(f"legs_m must have K-1 = {k - 1} entries and hold_s K = {k}")
    if not (isinstance(uavs, int) and not isinstance(uavs, bool) and uavs >= 1):
        raise ValueError(f"uavs must be an integer >= 1, got {uavs!r}")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    costs = _Costs(to_base, legs_m, hold_s, climb_m, uav, back=back_m, ground=ground, hover_w=hover_w)

    if objective == "energy" or uavs == 1:
        _, prev = _paths(costs, 0, k, costs.energy)
        segments = _segments(prev, 0, k)
        owners = _deal([costs.time(i, j) for i, j in segments], uavs)
    else:
        # time[i, j]: the least time of one UAV flying stops i..j-1 (0 for none); prevs[i] its paths from i.
        time = np.zeros((k + 1, k + 1))
        prevs = []
        for i in range(k + 1):
            best, prev = _paths(costs, i, k, costs.time)
            time[i, i:] = best
            prevs.append(prev)
        f = np.full((uavs + 1, k + 1), np.inf)
        arg = np.zeros((uavs + 1, k + 1), dtype=np.int64)
        f[0, 0] = 0.0
        for m in range(1, uavs + 1):
            for j in range(k + 1):
                for i in range(j + 1):
                    value = max(f[m - 1, i], time[i, j])
                    if value < f[m, j] - 1e-9 * max(1.0, value):
                        f[m, j], arg[m, j] = value, i
        runs = []
        j, m = k, uavs
        while m > 0:
            i = int(arg[m, j])
            if i < j:
                runs.append(_segments(prevs[i], i, j))
            j, m = i, m - 1
        segments, owners = [], []
        for u, run in enumerate(runs[::-1]):
            segments += run
            owners += [u] * len(run)
    sorties = tuple(costs.sortie(i, j, u) for (i, j), u in zip(segments, owners))
    times = np.zeros(uavs)
    for s in sorties:
        times[s.uav] += s.time_s
    return SortiePlan(
        sorties=sorties,
        energy_j=float(sum(s.energy_j for s in sorties)),
        makespan_s=float(times.max()),
        feasible=all(s.energy_j <= costs.limit for s in sorties),
        usable_energy_j=costs.limit,
        uavs=uavs,
        objective=objective,
    )


def sites_phrase(sites) -> str:
    """' from 2 sites (base, launch site 3)' for the sites sorties fly from; '' when all fly from the base."""
    used = sorted(set(sites))
    if used in ([], [0]):
        return ""
    names = ", ".join("base" if s == 0 else f"launch site {s}" for s in used)
    return f" from {len(used)} site{'s' if len(used) > 1 else ''} ({names})"


def split_route(
    scenario,
    heads: ArrayLike,
    order: ArrayLike,
    uav: UavParams,
    uavs: int = 1,
    objective: str = "energy",
) -> SortiePlan:
    """``split_order`` for a scenario's route: the sinks ``heads[order]`` from the base, hold c_i / r_trans.

    A scenario without a base station (a GTSPLIB cycle) cannot be split: its one sortie is the whole cycle,
    feasible if it fits the battery.
    """
    scenario = in_wind(scenario, uav)  # planning lengths in its wind (core.model.wind); cached
    heads = np.asarray(heads, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)
    stops = heads[order]
    hold = scenario.cluster_data_volume(uav.data_volume_bits)[order] / uav.transmission_rate_bps
    d = scenario.distance_matrix
    p_hover = hover_power_in_wind(uav, scenario.wind)
    if not scenario.has_base:
        length = scenario.ground_tour_length(heads, order)
        planned = scenario.tour_length(heads, order)
        e = flight_power(uav) / uav.speed_mps * planned + p_hover * float(hold.sum())
        t = length / uav.speed_mps + float(hold.sum())
        sortie = Sortie(
            start=0,
            stop=len(order),
            uav=0,
            length_m=length,
            energy_j=e,
            time_s=t,
            battery_used=e / uav.battery_j,
        )
        return SortiePlan((sortie,), e, t, e <= uav.usable_energy_j, uav.usable_energy_j, uavs, objective)
    ground = None
    if scenario.air is not None:
        g = scenario.ground
        ground = (
            g.site_distances[:, stops],
            g.site_distances[:, stops],
            g.distance_matrix[stops[:-1], stops[1:]],
        )
    return split_order(
        scenario.site_distances[:, stops],
        d[stops[:-1], stops[1:]],
        hold,
        uav,
        climb_m=2.0 * scenario.flight_height_m,
        uavs=uavs,
        objective=objective,
        back_m=None if scenario.air is None else scenario.site_return_distances[:, stops],
        ground=ground,
        hover_w=None if scenario.air is None else p_hover,
    )


@dataclass(frozen=True)
class ClusterReach:
    """Whether the base (and its launch sites) can serve every cluster: each cluster's cheapest sortie that
    serves it alone.

    Attributes:
        need_j: (K,) the least energy of site -> the cluster's best-placed sink -> site, its hover included,
            over the cluster's sink candidates and the sites (J; inf for a cluster without a candidate).
        usable_energy_j: the limit one sortie is held to (J).
        reserve_percent: the battery's reserve (%), to turn a need into a battery size.
        sites: S, the number of sites it was measured from (1: the base alone).
    """

    need_j: np.ndarray
    usable_energy_j: float
    reserve_percent: float
    sites: int = 1

    @property
    def out_of_reach(self) -> tuple[int, ...]:
        """Cluster indices that no sortie from the base can serve within the usable battery."""
        return tuple(int(c) for c in np.flatnonzero(self.need_j > self.usable_energy_j))

    @property
    def min_battery_wh(self) -> float:
        """The smallest battery (Wh, at this reserve) with which every cluster is in reach from the sites."""
        return float(self.need_j.max()) / (1.0 - self.reserve_percent / 100.0) / 3600.0

    def message(self, scenario, where: str = "--battery-wh") -> str:
        """One line naming the clusters out of reach and the battery that would reach them ('' if none);
        ``where`` names the setting to change."""
        far = self.out_of_reach
        if not far:
            return ""
        shown = ", ".join(
            f"{int(scenario.cluster_ids[c])} "
            + (f"({self.need_j[c] / 3600:.0f} Wh)" if np.isfinite(self.need_j[c]) else "(no sink candidate)")
            for c in sorted(far, key=lambda c: -self.need_j[c])[:5]
        )
        more = f" and {len(far) - 5} more" if len(far) > 5 else ""
        if not np.isfinite(self.min_battery_wh):
            return f"{len(far)} cluster(s) have no sink candidate and cannot be served: {shown}{more}"
        sites = "the base" if self.sites == 1 else f"the base and its {self.sites - 1} launch site(s)"
        reaches = "one base reaches" if self.sites == 1 else "these sites reach"
        return (
            f"{len(far)} cluster(s) out of reach from {sites} on {self.usable_energy_j / 3600:.1f} Wh "
            f"usable, even alone out and back from their best sink: {shown}{more}; {reaches} "
            f"every cluster only with a battery of at least {np.ceil(self.min_battery_wh):.0f} Wh at "
            f"{self.reserve_percent:g} % reserve ({where}), or add launch sites (import --launch-sites auto)"
        )


def cluster_reach(scenario, uav: UavParams, candidates: ArrayLike | None = None) -> ClusterReach:
    """Each cluster's cheapest single-sink sortie from the base or a launch site (``ClusterReach``).

    ``candidates`` is an (N,) mask of the nodes that may be sinks (``radio.sink_candidates(...).mask``);
    None: every node. A scenario without a base station raises ValueError (a GTSPLIB cycle has no sorties).
    """
    if not scenario.has_base:
        raise ValueError("a scenario without a base station has no sorties to reach its clusters with")
    mask = np.ones(scenario.num_sensors, dtype=bool) if candidates is None else np.asarray(candidates, bool)
    if mask.shape != (scenario.num_sensors,):
        raise ValueError(f"candidates must be an (N,) mask with N = {scenario.num_sensors}")
    scenario = in_wind(scenario, uav)
    if scenario.air is None:
        out_and_back = 2.0 * scenario.site_distances.min(axis=0)
    else:
        out_and_back = (scenario.site_distances + scenario.site_return_distances).min(axis=0)
    length = out_and_back + 2.0 * scenario.flight_height_m
    hold = scenario.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    j_per_m, p_hover = flight_power(uav) / uav.speed_mps, hover_power_in_wind(uav, scenario.wind)
    need = np.full(scenario.num_clusters, np.inf)
    for c, members in enumerate(scenario.members):
        nodes = np.asarray(members)[mask[members]]
        if len(nodes):
            need[c] = j_per_m * float(length[nodes].min()) + p_hover * float(hold[c])
    return ClusterReach(need, uav.usable_energy_j, uav.reserve_percent, scenario.num_sites)
