"""What the game minimises for a route: the UAV's energy over its battery-feasible sorties, plus the sensors'.

``RouteObjective`` prices a route (sinks and visiting order):

* UAV part: the energy of its exact optimal split into sorties (``core.model.sorties``); while the route fits
  one battery, one UAV flies it and the base is the only site, that is the one-flight energy E_total of
  eq (1), so at the paper's scale with the default battery the game plays exactly the paper's objective.
  With launch sites every sortie flies from the site that makes it shortest. With ``objective="makespan"`` the
  UAV part is the longest UAV's time in seconds, converted to joules at the flight power (so that the sensor
  term below adds in the same unit).
* sensor part: ``sensor_weight`` x the sensors' energy of one collection round with these sinks
  (``core.model.radio.sink_costs``; 0 by default, the paper's objective).

It also holds the radio-range sink candidates (``GameParams.radio_range_m``): the CHP chooses among them, the
exact best sinks keep to them, and the baselines' "central node" of a cluster is its candidate nearest the
cluster's centroid (the central node itself whenever it is in range).
"""

from __future__ import annotations

import numpy as np

from core.model.energy import flight_power
from core.model.params import GameParams, UavParams
from core.model.radio import RadioParams, SinkCandidates, sink_candidates, sink_costs
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan, split_route
from core.model.wind import hover_power_in_wind, in_wind, one_flight_energy


def central_candidates(scenario: Scenario, mask: np.ndarray) -> np.ndarray:
    """(K,) each cluster's candidate nearest its centroid: the central node when it is a candidate."""
    central = scenario.central_nodes.copy()
    for c, members in enumerate(scenario.members):
        if mask[central[c]]:
            continue
        allowed = members[mask[members]]
        if scenario.distance == "explicit":
            sub = scenario.distance_matrix[np.ix_(allowed, members)]
            central[c] = allowed[int(np.argmin(sub.sum(axis=1)))]
        else:
            centroid = scenario.positions[members].mean(axis=0)
            central[c] = allowed[
                int(np.argmin(np.linalg.norm(scenario.positions[allowed] - centroid, axis=1)))
            ]
    return central


class RouteObjective:
    """The game's cost of a route (module docstring); lower is better.

    Raises ``ValueError`` (one line) when the radio range leaves a cluster without a sink candidate.
    """

    def __init__(
        self, scenario: Scenario, uav: UavParams, params: GameParams, radio: RadioParams | None = None
    ) -> None:
        scenario = in_wind(scenario, uav)  # planning lengths in a wind (core.model.wind)
        self.scenario = scenario
        self.uav = uav
        self.uavs = params.uavs
        # One UAV: the time-optimal and the energy-optimal split are the same (core.model.sorties).
        self.kind = params.objective if params.uavs > 1 else "energy"
        self.weight = float(params.sensor_weight)
        self.battery_sorties = bool(params.battery_sorties)
        self.radio = radio or RadioParams()
        self.candidates: SinkCandidates = sink_candidates(scenario, params.radio_range_m)
        if self.candidates.uncovered:
            raise ValueError(self.candidates.message(scenario))
        self.mask = self.candidates.mask
        self.restricted = not bool(self.mask.all())
        self.central = central_candidates(scenario, self.mask)
        self.j_per_m = flight_power(uav) / uav.speed_mps
        self._volumes = scenario.cluster_data_volume(uav.data_volume_bits)
        self._p_hover = hover_power_in_wind(uav, scenario.wind)
        self._hover_j = self._p_hover * float(self._volumes.sum() / uav.transmission_rate_bps)
        self._hover_s = self._hover_j / self._p_hover  # as the still-air bounds always computed it
        self._climb = 2.0 * scenario.flight_height_m if scenario.has_base else 0.0
        self._hold_j = self._p_hover * self._volumes / uav.transmission_rate_bps  # (K,) per cluster
        self._site_d = scenario.site_distances  # (S, N): out from each site
        self._site_back = scenario.site_return_distances  # (S, N): back to each site
        self.sensor_j = sink_costs(scenario, uav, self.radio) if self.weight else None
        # The sensor term in metres of flight, per node (index N = the base: 0), for the CHP and best sinks.
        self.node_cost_m = None
        if self.sensor_j is not None:
            self.node_cost_m = np.append(self.weight * self.sensor_j / self.j_per_m, 0.0)

    def single_flight_j(self, length: float) -> float:
        """E_total of the route flown as one flight, eq (1): a lower bound of its split energy."""
        return float(one_flight_energy(self.scenario, self.uav, float(length)))

    def plan(self, heads: np.ndarray, order: np.ndarray) -> SortiePlan:
        """The route's sorties (exact split for ``uavs`` UAVs and the objective)."""
        return split_route(self.scenario, heads, order, self.uav, uavs=self.uavs, objective=self.kind)

    def fits_one_flight(self, length: float) -> bool:
        """One UAV flies the route from the base in one flight, and no launch site could make it cheaper."""
        return (
            self.uavs == 1
            and self.scenario.num_sites <= 1
            and self.single_flight_j(length) <= self.uav.usable_energy_j
        )

    def uav_energy(self, heads: np.ndarray, order: np.ndarray, length: float) -> float:
        """The UAV energy the route needs over its sorties (J)."""
        if self.fits_one_flight(length):
            return self.single_flight_j(length)
        return self.plan(heads, order).energy_j

    def split_energy(self, heads: np.ndarray, order: np.ndarray) -> float:
        """The energy of the route's exact optimal split (J): ``plan(...).energy_j`` for the energy
        objective, computed without building the plan (the game prices thousands of routes)."""
        s = self.scenario
        if not s.has_base:
            return self.plan(heads, order).energy_j
        d = s.distance_matrix
        stops = np.asarray(heads, dtype=np.int64)[np.asarray(order, dtype=np.int64)]
        k = len(stops)
        to_base = self._site_d[:, stops]  # (S, K)
        back = self._site_back[:, stops]
        legs = np.concatenate([[0.0], np.cumsum(d[stops[:-1], stops[1:]])])
        hold = np.concatenate([[0.0], np.cumsum(self._hold_j[order])])
        i = np.arange(k)[:, None]
        j = np.arange(1, k + 1)[None, :]
        ii, jj = np.broadcast_arrays(i, j)
        ends = to_base[:, ii] + back[:, jj - 1]
        ends = ends[0] if len(to_base) == 1 else ends.min(axis=0)
        length = ends + legs[jj - 1] - legs[ii] + self._climb
        energy = self.j_per_m * length + hold[jj] - hold[ii]
        ok = (ii < jj) & ((energy <= self.uav.usable_energy_j) | (jj - ii == 1))
        energy = np.where(ok, energy, np.inf)
        best = np.zeros(k + 1)
        for end in range(1, k + 1):
            best[end] = np.min(best[:end] + energy[:end, end - 1])
        return float(best[k])

    def sensor_energy(self, heads: np.ndarray) -> float:
        """The sensors' energy of one round with these sinks (J)."""
        costs = (
            self.sensor_j if self.sensor_j is not None else sink_costs(self.scenario, self.uav, self.radio)
        )
        return float(costs[np.asarray(heads, dtype=np.int64)].sum())

    def lower_bound(self, heads: np.ndarray, length: float) -> float:
        """A cost no split of this route can go below: the one-flight energy plus the sensor term (with
        launch sites only the hover, one climb and the sensor term: a sortie from a site may be shorter)."""
        if self.scenario.num_sites > 1:
            if self.kind == "energy":
                bound = self._hover_j + self._climb * self.j_per_m
            else:
                seconds = self._hover_s + self._climb / self.uav.speed_mps
                bound = seconds / self.uavs * flight_power(self.uav)
        elif self.kind == "energy":
            bound = self.single_flight_j(length)
        else:  # the UAVs' times add up to at least the one-flight time
            p = flight_power(self.uav)
            bound = (self.single_flight_j(length) - self._hover_j) / p + self._hover_s
            bound = bound / self.uavs * p
        return bound + self._sensor_term(heads)

    def cost(self, heads: np.ndarray, order: np.ndarray, length: float) -> float:
        """The game's cost of the route (J, or J-equivalent for the makespan objective)."""
        if self.kind == "energy":
            one_flight = not self.battery_sorties or self.fits_one_flight(length)
            uav = self.single_flight_j(length) if one_flight else self.split_energy(heads, order)
        else:
            uav = self.plan(heads, order).makespan_s * flight_power(self.uav)
        return uav + self._sensor_term(heads)

    def _sensor_term(self, heads: np.ndarray) -> float:
        if self.sensor_j is None:
            return 0.0
        return self.weight * float(self.sensor_j[np.asarray(heads, dtype=np.int64)].sum())
