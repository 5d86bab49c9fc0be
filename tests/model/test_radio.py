"""The first-order radio model, the network lifetime (hand-computed) and the radio-range sink mask."""

import math

import numpy as np
import pytest

from core.model.params import UavParams
from core.model.radio import (
    RadioParams,
    cluster_energy,
    lifetime_rounds,
    reach,
    round_energy,
    sink_candidates,
    sink_costs,
    tx_energy,
)
from core.model.scenario import Scenario, paper_scenario


def _three_sensor_scenario():
    """Cluster 0: sensors at (0,0) (the sink), (50,0) and (0,200); cluster 1: one sensor; 3 Mbit each."""
    return Scenario(
        positions=np.array([[0.0, 0.0], [50.0, 0.0], [0.0, 200.0], [1000.0, 0.0]]),
        cluster=np.array([0, 0, 0, 1]),
        node_ids=np.array([1, 2, 3, 4]),
        cluster_ids=np.array([0, 1]),
        base_station=np.array([-500.0, 0.0]),
        flight_height_m=100.0,
        data_volume_bits=np.array([3e6, 3e6]),
    )


def test_crossover_and_transmit_energy_by_hand():
    radio = RadioParams()
    assert radio.crossover_m == pytest.approx(math.sqrt(10 / 0.0013))  # 87.7 m
    assert radio.crossover_m == pytest.approx(87.7, abs=0.05)
    # 1 Mbit over 50 m (free space) and over 200 m (multipath).
    assert tx_energy(1e6, 50.0, radio) == pytest.approx(1e6 * (50e-9 + 10e-12 * 50**2))  # 0.075 J
    assert tx_energy(1e6, 200.0, radio) == pytest.approx(1e6 * (50e-9 + 0.0013e-12 * 200**4))  # 2.13 J


def test_three_sensor_cluster_lifetime_matches_hand_computation():
    scenario = _three_sensor_scenario()
    radio = RadioParams(sensor_battery_j=27_000.0)
    uav = UavParams()
    heads = np.array([0, 3])
    e = round_energy(scenario, heads, uav, radio)
    # Each member sends its share, 3 Mbit / 3 = 1 Mbit, to the sink at (0, 0).
    member_near = 1e6 * (50e-9 + 10e-12 * 2500)  # 0.075 J
    member_far = 1e6 * (50e-9 + 0.0013e-12 * 200.0**4)  # 2.13 J
    # The sink receives 2 Mbit, aggregates 3 signals of 1 Mbit, uploads 3 Mbit 100 m up to the UAV.
    sink = 2e6 * 50e-9 + 5e-9 * 3e6 + 3e6 * (50e-9 + 0.0013e-12 * 100.0**4)  # 0.1 + 0.015 + 0.54 J
    lone_sink = 5e-9 * 3e6 + 3e6 * (50e-9 + 0.0013e-12 * 100.0**4)  # cluster 1: its sink alone
    assert e == pytest.approx([sink, member_near, member_far, lone_sink])
    assert cluster_energy(scenario, heads, uav, radio) == pytest.approx(
        [sink + member_near + member_far, lone_sink]
    )
    # The far member empties first: floor(27000 / 2.13) = 12676 rounds.
    assert member_far == pytest.approx(2.13)
    assert lifetime_rounds(e, radio) == 12676
    # Moving the sink to the far sensor: now the sensor at (50, 0) is 206 m away.
    e2 = round_energy(scenario, np.array([2, 3]), uav, radio)
    d = math.hypot(50, 200)
    assert e2[1] == pytest.approx(1e6 * (50e-9 + 0.0013e-12 * d**4))
    assert lifetime_rounds(e2, radio) == math.floor(27_000 / e2.max())


def test_sink_costs_price_every_choice_like_cluster_energy():
    scenario = paper_scenario(1)
    uav, radio = UavParams(), RadioParams()
    costs = sink_costs(scenario, uav, radio)
    rng = np.random.default_rng(0)
    for _ in range(5):
        heads = np.array([rng.choice(m) for m in scenario.members])
        assert costs[heads] == pytest.approx(cluster_energy(scenario, heads, uav, radio))


def test_radio_range_mask_checked_independently():
    scenario = paper_scenario(0)
    for radio_range in (250.0, 400.0, 500.0):
        cands = sink_candidates(scenario, radio_range)
        for j in range(scenario.num_sensors):
            members = np.flatnonzero(scenario.cluster == scenario.cluster[j])
            far = max(np.linalg.norm(scenario.positions[members] - scenario.positions[j], axis=1))
            assert cands.mask[j] == (far <= radio_range)
        uncovered = [c for c in range(scenario.num_clusters) if not cands.mask[scenario.cluster == c].any()]
        assert list(cands.uncovered) == uncovered
    assert sink_candidates(scenario, None).mask.all()
    # A range below every node's reach leaves clusters uncovered, and the message names them.
    tight = sink_candidates(scenario, 100.0)
    assert tight.uncovered and "needs" in tight.message(scenario)
    assert reach(scenario).min() > 0


def test_bad_radio_values():
    with pytest.raises(ValueError, match="sensor_battery_j"):
        RadioParams(sensor_battery_j=0)
    with pytest.raises(ValueError, match="radio_range_m"):
        sink_candidates(paper_scenario(0), -5.0)
