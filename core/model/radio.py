"""The sensors' side of the ledger: the first-order radio model of a cluster, and the radio range.

First-order radio model (Heinzelman, Chandrakasan and Balakrishnan: "Energy-efficient communication protocol
for wireless microsensor networks", HICSS 2000, and its free-space / multipath form with aggregation in
"An application-specific protocol architecture for wireless microsensor networks", IEEE Trans. Wireless
Commun. 1(4), 2002, whose constants are the defaults):

    E_tx(b, d) = E_elec b + eps_fs b d^2    (d < d0)         E_rx(b) = E_elec b
               = E_elec b + eps_mp b d^4    (d >= d0)        d0 = sqrt(eps_fs / eps_mp) ~ 87.7 m

One collection round (one flight): each member of a cluster sends its share of the cluster's data volume
(c_i / n_i bits, the volume split evenly over the n_i sensors) to the sink; the sink receives the others'
shares, aggregates all n_i signals (E_DA per bit per signal) and uploads c_i bits to the UAV hovering
``upload_distance_m`` above it (the flight height h). The sink's own share does not go over the air.

Network lifetime = the number of whole rounds until the first sensor's battery is empty, with the sinks kept
where they are: floor(min over sensors of capacity / energy per round).

Radio range: node j can be its cluster's sink only if it reaches every member within the range. A cluster in
which no node does has no candidate; ``sink_candidates`` reports it.

No-fly zones (``Scenario.no_fly``): a sensor inside one sends as usual (the radio goes through the zone:
members' distances stay straight), but is never a sink candidate, since the UAV may not hover over it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from core.model.params import UavParams


def _positive(name: str, value: float, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        rule = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {rule}, got {value!r}")


@dataclass(frozen=True)
class RadioParams:
    """Constants of the first-order radio model (Heinzelman et al. 2002) and the sensors' battery."""

    electronics_j_per_bit: float = 50e-9
    """E_elec: transmitter or receiver electronics (J/bit)."""
    free_space_j_per_bit_m2: float = 10e-12
    """eps_fs: amplifier, free-space model, below the crossover d0 (J/bit/m^2)."""
    multipath_j_per_bit_m4: float = 0.0013e-12
    """eps_mp: amplifier, two-ray multipath model, from d0 on (J/bit/m^4)."""
    aggregation_j_per_bit: float = 5e-9
    """E_DA: data aggregation at the sink (J/bit/signal)."""
    sensor_battery_j: float = 27_000.0
    """Energy of a sensor's battery (J): two AA alkaline cells, 2 x 1.5 V x 2.5 Ah (docs/model-notes.md)."""

    def __post_init__(self) -> None:
        for name in ("electronics_j_per_bit", "free_space_j_per_bit_m2", "multipath_j_per_bit_m4"):
            _positive(name, getattr(self, name))
        _positive("aggregation_j_per_bit", self.aggregation_j_per_bit, allow_zero=True)
        _positive("sensor_battery_j", self.sensor_battery_j)

    @property
    def crossover_m(self) -> float:
        """d0 = sqrt(eps_fs / eps_mp), where the two amplifier models meet (m)."""
        return math.sqrt(self.free_space_j_per_bit_m2 / self.multipath_j_per_bit_m4)


def tx_energy(bits: ArrayLike, distance_m: ArrayLike, radio: RadioParams) -> np.ndarray:
    """E_tx(b, d): energy to send ``bits`` over ``distance_m`` (J); arrays broadcast."""
    b = np.asarray(bits, dtype=float)
    d = np.asarray(distance_m, dtype=float)
    amp = np.where(
        d < radio.crossover_m, radio.free_space_j_per_bit_m2 * d**2, radio.multipath_j_per_bit_m4 * d**4
    )
    return b * (radio.electronics_j_per_bit + amp)


def rx_energy(bits: ArrayLike, radio: RadioParams) -> np.ndarray:
    """E_rx(b) = E_elec b (J)."""
    return np.asarray(bits, dtype=float) * radio.electronics_j_per_bit


def _member_distances(scenario, members: np.ndarray) -> np.ndarray:
    """(n, n) distances between a cluster's members (the scenario's own distance convention; straight through
    no-fly zones, which bend the UAV's legs, not the radio)."""
    if getattr(scenario, "no_fly", None) is None:
        return scenario.distance_matrix[np.ix_(members, members)]
    pts = scenario.positions[members]
    d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=-1))
    return np.floor(d + 0.5) if scenario.distance == "euc_2d" else d


def _upload(scenario, upload_distance_m: float | None) -> float:
    d = scenario.flight_height_m if upload_distance_m is None else upload_distance_m
    _positive("upload_distance_m", d, allow_zero=True)
    return float(d)


def round_energy(
    scenario,
    heads: ArrayLike,
    uav: UavParams,
    radio: RadioParams,
    upload_distance_m: float | None = None,
) -> np.ndarray:
    """(N,) energy each sensor spends in one collection round with the sinks ``heads`` (K node indices), J."""
    heads = np.asarray(heads, dtype=np.int64)
    volumes = scenario.cluster_data_volume(uav.data_volume_bits)
    up = _upload(scenario, upload_distance_m)
    out = np.zeros(scenario.num_sensors)
    for c, members in enumerate(scenario.members):
        sink = int(heads[c])
        share = volumes[c] / len(members)
        others = members[members != sink]
        out[others] = tx_energy(share, scenario.distance_matrix[others, sink], radio)
        out[sink] = (
            rx_energy(share * len(others), radio)
            + radio.aggregation_j_per_bit * volumes[c]
            + tx_energy(volumes[c], up, radio)
        )
    return out


def cluster_energy(
    scenario, heads: ArrayLike, uav: UavParams, radio: RadioParams, upload_distance_m: float | None = None
) -> np.ndarray:
    """(K,) energy all sensors of each cluster spend in one round (J)."""
    per_sensor = round_energy(scenario, heads, uav, radio, upload_distance_m)
    return np.bincount(scenario.cluster, weights=per_sensor, minlength=scenario.num_clusters)


def lifetime_rounds(per_sensor_j: ArrayLike, radio: RadioParams) -> int:
    """Whole rounds until the first sensor's battery (``radio.sensor_battery_j``) is empty."""
    e = np.asarray(per_sensor_j, dtype=float)
    worst = float(e.max())
    if worst <= 0:
        raise ValueError("no sensor spends energy: the lifetime is unbounded")
    return int(math.floor(radio.sensor_battery_j / worst * (1 + 1e-12)))


def sink_costs(
    scenario, uav: UavParams, radio: RadioParams, upload_distance_m: float | None = None
) -> np.ndarray:
    """(N,) the energy of node j's whole cluster in one round if j is its sink (J).

    ``cluster_energy`` for every possible sink at once: the CHP's sensor term (``--sensor-weight``).
    """
    volumes = scenario.cluster_data_volume(uav.data_volume_bits)
    up = _upload(scenario, upload_distance_m)
    out = np.zeros(scenario.num_sensors)
    for c, members in enumerate(scenario.members):
        n = len(members)
        share = volumes[c] / n
        d = _member_distances(scenario, members)
        tx = tx_energy(share, d, radio)
        np.fill_diagonal(tx, 0.0)
        sink_side = (
            rx_energy(share * (n - 1), radio)
            + radio.aggregation_j_per_bit * volumes[c]
            + tx_energy(volumes[c], up, radio)
        )
        out[members] = tx.sum(axis=0) + sink_side  # column j: every member sending to j
    return out


def reach(scenario) -> np.ndarray:
    """(N,) the radio range node j needs to reach every member of its cluster (m): its farthest member."""
    out = np.zeros(scenario.num_sensors)
    for members in scenario.members:
        out[members] = _member_distances(scenario, members).max(axis=1)
    return out


@dataclass(frozen=True)
class SinkCandidates:
    """Which nodes may be sinks under a radio range.

    Attributes:
        radio_range_m: the range (m); None = unlimited (every node is a candidate).
        mask: (N,) True where the node reaches every member of its cluster within range.
        uncovered: cluster indices in which no node does (their mask is all False).
        reach_m: (N,) the range each node needs (``reach``).
    """

    radio_range_m: float | None
    mask: np.ndarray
    uncovered: tuple[int, ...]
    reach_m: np.ndarray

    def message(self, scenario) -> str:
        """One line naming the clusters without a candidate and the range each would need."""
        if not self.uncovered:
            return ""
        outside = ~np.asarray(getattr(scenario, "in_no_fly", np.zeros(scenario.num_sensors, dtype=bool)))
        need = [
            f"{int(scenario.cluster_ids[c])} (needs "
            f"{self.reach_m[scenario.members[c][outside[scenario.members[c]]]].min():.0f} m)"
            for c in self.uncovered
        ]
        where = " from outside the no-fly zones" if not outside.all() else ""
        return (
            f"radio range {self.radio_range_m:g} m: no node reaches all members of cluster(s) "
            + ", ".join(need)
            + where
        )


def sink_candidates(scenario, radio_range_m: float | None) -> SinkCandidates:
    """The radio-range sink mask: node j is a candidate iff it reaches all its cluster's members in range and
    lies outside the no-fly zones (``Scenario.in_no_fly``, which leaves every cluster a node outside)."""
    need = reach(scenario)
    outside = ~np.asarray(getattr(scenario, "in_no_fly", np.zeros(scenario.num_sensors, dtype=bool)))
    if radio_range_m is None:
        return SinkCandidates(None, outside.copy(), (), need)
    _positive("radio_range_m", radio_range_m)
    mask = (need <= float(radio_range_m)) & outside
    uncovered = tuple(c for c, members in enumerate(scenario.members) if not mask[members].any())
    return SinkCandidates(float(radio_range_m), mask, uncovered, need)
