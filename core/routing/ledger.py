"""Both sides of the limbic-vs-central ledger: what the UAV saves, what the sensors pay, the network lifetime.

The paper counts only the UAV's energy. Moving a cluster's sink off its central node shortens the flight but
makes the members send further, and a member's transmit energy grows with d^2 below the radio model's
crossover and d^4 beyond it (``core.model.radio``). ``ledger`` prices two routes - the game's (limbic
sinks) and the central-sink baseline's - on both sides, with the game's own objective:

* UAV: the energy of each route over its battery sorties (``RouteObjective.uav_energy``: eq (1) while one
  flight fits one battery), and the saving of the game's route, in J and % of the central route's;
* sensors: the energy all sensors spend in one collection round with each route's sinks, and what the
  game's sinks add (negative: they save);
* lifetime: whole rounds until the first sensor's battery is empty with each set of sinks, and the change;
* reach: the longest member-to-sink distance with each set of sinks (what a radio range must cover).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.params import GameParams, UavParams
from core.model.radio import RadioParams, lifetime_rounds, round_energy
from core.model.scenario import Scenario
from core.routing.objective import RouteObjective


@dataclass(frozen=True)
class Side:
    """One route on both sides of the ledger.

    Attributes:
        uav_j: the UAV's energy over the route's sorties (J).
        sorties: how many sorties it needs.
        sensor_j: all sensors' energy in one collection round with its sinks (J).
        lifetime_rounds: whole rounds until the first sensor is empty.
        reach_m: the longest distance from a member to its cluster's sink (m, or the instance's unit).
    """

    uav_j: float
    sorties: int
    sensor_j: float
    lifetime_rounds: int
    reach_m: float


@dataclass(frozen=True)
class Ledger:
    """The game's route (limbic sinks) against the central-sink route, both sides.

    Attributes:
        game, central: the two routes' sides.
        radio_range_m: the range both routes' sinks were held to (None: unlimited).
        sensor_weight: W, the weight of the sensors' energy in the game's cost.
    """

    game: Side
    central: Side
    radio_range_m: float | None
    sensor_weight: float

    @property
    def uav_saved_j(self) -> float:
        """UAV energy the game's route saves against the central one (J; negative: it costs more)."""
        return self.central.uav_j - self.game.uav_j

    @property
    def uav_saved_percent(self) -> float:
        return 100.0 * self.uav_saved_j / self.central.uav_j

    @property
    def sensor_added_j(self) -> float:
        """Sensor energy per round the game's sinks add against the central nodes (J; negative: saved)."""
        return self.game.sensor_j - self.central.sensor_j

    @property
    def sensor_added_percent(self) -> float:
        return 100.0 * self.sensor_added_j / self.central.sensor_j

    @property
    def lifetime_change_rounds(self) -> int:
        """Network lifetime with the game's sinks minus with the central nodes (rounds)."""
        return self.game.lifetime_rounds - self.central.lifetime_rounds


def route_side(objective: RouteObjective, heads: np.ndarray, order: np.ndarray, radio: RadioParams) -> Side:
    """One route (heads (K,), order (K,)) on both sides, priced with ``objective``'s UAV and sorties."""
    s = objective.scenario
    heads = np.asarray(heads, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)
    length = s.tour_length(heads, order)
    per_sensor = round_energy(s, heads, objective.uav, radio)
    reach = max(float(s.distance_matrix[members, heads[c]].max()) for c, members in enumerate(s.members))
    return Side(
        uav_j=float(objective.uav_energy(heads, order, length)),
        sorties=1 if objective.fits_one_flight(length) else len(objective.plan(heads, order).sorties),
        sensor_j=float(per_sensor.sum()),
        lifetime_rounds=lifetime_rounds(per_sensor, radio),
        reach_m=reach,
    )


def ledger(
    scenario: Scenario,
    uav: UavParams,
    params: GameParams,
    game_route: tuple[np.ndarray, np.ndarray],
    central_route: tuple[np.ndarray, np.ndarray],
    radio: RadioParams | None = None,
) -> Ledger:
    """Price the game's route and the central-sink route, each given as (heads (K,), order (K,)).

    ``params`` gives the battery sorties, the fleet, the radio range and the sensor weight
    (``RouteObjective``); ``radio`` the radio model (default ``RadioParams()``).
    """
    radio = radio or RadioParams()
    objective = RouteObjective(scenario, uav, params, radio)
    return Ledger(
        game=route_side(objective, *game_route, radio),
        central=route_side(objective, *central_route, radio),
        radio_range_m=params.radio_range_m,
        sensor_weight=float(params.sensor_weight),
    )
