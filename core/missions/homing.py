"""The energy to come home: at every waypoint of a sortie, the battery left and what the way back needs.

A sortie climbs h at its site, flies to its sinks in order, hovers c_i / r_trans over each and flies back to
descend h at the site (Model note 2). At the arrival over sink i the UAV has used the climb, the legs so far
and the hovers before i; what is *left* is the usable battery (``UavParams.usable_energy_j``: the reserve is
never planned for) minus that. The *return* from sink i is the straight leg from there back to the sortie's
site, at flight height, and the descent: in a wind priced at its airspeed (``core.model.wind``), around
no-fly zones by the scenario's own leg lengths. Home is *in reach* from sink i when its return needs no more
than what is left on arrival (the UAV may turn back there without collecting). The *point of no return* is
the last sink from which home is in reach, where some later sink is not (None: home is in reach from every
sink). A plan with a sink from which home is out of reach is refused on export as an over-battery one is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.energy import flight_power
from core.model.params import UavParams
from core.model.wind import hover_power_in_wind, in_wind


@dataclass(frozen=True)
class Homing:
    """A sortie's battery and way home at each of its sinks, in visiting order.

    Attributes:
        left_j: (K,) usable energy left on arrival over each sink (J; negative: into the reserve).
        return_j: (K,) energy of the straight way back from each sink to the site, descent included (J).
        landing_left_j: usable energy left on landing at the site (J).
        point_of_no_return: index (into the sortie's sinks) of the last sink from which home is in reach
            while a later one is out of reach; None when home is in reach from every sink.
    """

    left_j: np.ndarray
    return_j: np.ndarray
    landing_left_j: float
    point_of_no_return: int | None

    @property
    def margin_j(self) -> np.ndarray:
        """(K,) what is left over once home is reached from each sink (J; < 0: out of reach)."""
        return self.left_j - self.return_j

    @property
    def in_reach(self) -> bool:
        """Home is in reach from every sink, and the landing is within the usable battery."""
        return bool(np.all(self.margin_j >= -1e-6)) and self.landing_left_j >= -1e-6

    def first_out_of_reach(self) -> int | None:
        """Index of the first sink from which home is out of reach (None: none)."""
        out = np.flatnonzero(self.margin_j < -1e-6)
        return int(out[0]) if len(out) else None


def homing(scenario, uav: UavParams, nodes: np.ndarray, clusters: np.ndarray, site: int = 0) -> Homing | None:
    """The ``Homing`` of a sortie from site ``site`` (``Scenario.sites``) through the sinks ``nodes`` (node
    indices, visiting order; ``clusters`` their cluster indices). None for a scenario without a base station
    (a cycle has no home to come back to)."""
    if not scenario.has_base:
        return None
    s = in_wind(scenario, uav)  # planning lengths: energy per metre is the still-air flight power
    nodes = np.asarray(nodes, dtype=np.int64)
    clusters = np.asarray(clusters, dtype=np.int64)
    j_per_m = flight_power(uav) / uav.speed_mps
    h = float(s.flight_height_m)
    hold_j = (
        hover_power_in_wind(uav, s.wind)
        * s.cluster_data_volume(uav.data_volume_bits)[clusters]
        / uav.transmission_rate_bps
    )
    out = s.site_distances[site, nodes[0]]
    legs = s.distance_matrix[nodes[:-1], nodes[1:]]
    flown = np.concatenate([[out], out + np.cumsum(legs)])  # planning length to each sink
    hovered = np.concatenate([[0.0], np.cumsum(hold_j)[:-1]])  # hovers before each sink
    used = j_per_m * (h + flown) + hovered
    left = uav.usable_energy_j - used
    back = s.site_return_distances[site, nodes]
    ret = j_per_m * (back + h)
    landing = float(left[-1] - hold_j[-1] - ret[-1])
    ok = left - ret >= -1e-6
    pnr = None
    if not ok.all():
        first_bad = int(np.flatnonzero(~ok)[0])
        good_before = np.flatnonzero(ok[:first_bad])
        pnr = int(good_before[-1]) if len(good_before) else -1
    return Homing(left, ret, landing, pnr)
