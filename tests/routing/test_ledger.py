"""The limbic-vs-central ledger, checked by hand on two 3-sensor clusters."""

import math

import numpy as np
import pytest

from core.game.events import route_energy
from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.routing.ledger import ledger

E_ELEC, EPS_FS, EPS_MP, E_DA = 50e-9, 10e-12, 0.0013e-12, 5e-9
D0 = math.sqrt(EPS_FS / EPS_MP)


def tx(bits: float, d: float) -> float:
    return bits * (E_ELEC + (EPS_FS * d**2 if d < D0 else EPS_MP * d**4))


def two_clusters() -> Scenario:
    """Cluster 0 on a line at x = 0, 50, 200 (central node: 50); cluster 1 at x = 1000, 1030, 1100 (1030)."""
    return Scenario(
        positions=np.array([[0.0, 0], [50, 0], [200, 0], [1000, 0], [1030, 0], [1100, 0]]),
        cluster=np.array([0, 0, 0, 1, 1, 1]),
        node_ids=np.arange(1, 7),
        cluster_ids=np.arange(2),
        base_station=np.array([-500.0, 0.0]),
        flight_height_m=100.0,
    )


def by_hand(sinks: tuple[int, int], x: list[float]) -> tuple[float, float]:
    """(all sensors' energy in one round, the largest one sensor's) for sinks given as node indices."""
    c = 20e6  # bits per cluster (UavParams' default data volume)
    share = c / 3
    spent = []
    for members, sink in (([0, 1, 2], sinks[0]), ([3, 4, 5], sinks[1])):
        for m in members:
            if m == sink:
                spent.append(E_ELEC * 2 * share + E_DA * c + tx(c, 100.0))  # receive 2, aggregate 3, upload
            else:
                spent.append(tx(share, abs(x[m] - x[sink])))
    return sum(spent), max(spent)


def test_ledger_matches_a_hand_computation():
    s = two_clusters()
    x = list(s.positions[:, 0])
    assert list(s.central_nodes) == [1, 4]
    uav = UavParams()
    game = (np.array([0, 3]), np.array([0, 1]))  # the sinks nearest the base: a shorter flight
    central = (s.central_nodes, np.array([0, 1]))
    book = ledger(s, uav, GameParams(), game, central)

    # UAV: one flight each, eq (1): base -500 -> sink 0 -> sink 1 -> base.
    game_len = 500 + 1000 + 1500
    central_len = 550 + 980 + 1530
    assert book.game.uav_j == pytest.approx(float(route_energy(s, uav, game_len)))
    assert book.central.uav_j == pytest.approx(float(route_energy(s, uav, central_len)))
    assert book.uav_saved_j == pytest.approx(book.central.uav_j - book.game.uav_j)
    assert book.uav_saved_j > 0 and book.game.sorties == book.central.sorties == 1

    game_total, game_worst = by_hand((0, 3), x)
    central_total, central_worst = by_hand((1, 4), x)
    assert book.game.sensor_j == pytest.approx(game_total)
    assert book.central.sensor_j == pytest.approx(central_total)
    assert book.sensor_added_j == pytest.approx(game_total - central_total)
    assert book.sensor_added_j > 0  # the member at x = 200 now sends 200 m instead of 150 m
    assert book.game.lifetime_rounds == math.floor(27_000 / game_worst)
    assert book.central.lifetime_rounds == math.floor(27_000 / central_worst)
    assert book.lifetime_change_rounds == book.game.lifetime_rounds - book.central.lifetime_rounds < 0
    assert book.game.reach_m == 200.0 and book.central.reach_m == 150.0
    assert book.radio_range_m is None and book.sensor_weight == 0.0


def test_ledger_counts_sorties_when_the_battery_binds():
    s = two_clusters()
    one = float(route_energy(s, UavParams(), 3000.0))
    uav = UavParams(battery_wh=0.7 * one / 3600 / 0.8)  # each sink alone fits, both together do not
    game = (np.array([0, 3]), np.array([0, 1]))
    book = ledger(s, uav, GameParams(), game, (s.central_nodes, np.array([0, 1])))
    assert book.game.sorties == 2
    assert book.game.uav_j > one  # two flights from the base: more than eq (1) for one


def test_a_radio_range_that_leaves_a_cluster_without_a_sink_is_refused():
    s = two_clusters()
    with pytest.raises(ValueError, match="radio range 100 m"):
        ledger(
            s,
            UavParams(),
            GameParams(radio_range_m=100.0),
            (s.central_nodes, np.arange(2)),
            (s.central_nodes, np.arange(2)),
        )
