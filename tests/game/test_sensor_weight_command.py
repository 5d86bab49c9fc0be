"""SetSensorWeight: the sensors' weight changes during a game, re-pricing what the game keeps."""

import numpy as np
import pytest

from core.game.events import SetSensorWeight
from core.game.game import StackelbergGame
from core.model.params import GameParams, ScenarioParams
from core.model.radio import RadioParams, sink_costs
from core.model.scenario import generate_scenario


def small_game() -> StackelbergGame:
    s = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(4))
    params = GameParams(nop_epochs=80, rounds=2, chp_max_epochs=20, chp_patience=5, nop_parallel_tours=8)
    return StackelbergGame(s, "gf-dueling", 4, game=params)


def test_a_new_weight_reprices_the_best_route_and_the_chp():
    game = small_game()
    for _ in range(5):
        game.step()
    assert game.chp.node_cost_m is None
    uav_only = game.best_cost
    game.post(SetSensorWeight(30.0))
    game.step()
    assert game.params.sensor_weight == 30.0 and game.notice is None
    sensors = sink_costs(game.scenario, game.uav, RadioParams())
    expected = game.objective.cost(game.best_heads, game.best_order, game.best_length)
    assert game.best_cost == pytest.approx(expected)
    assert expected - game.objective.uav_energy(game.best_heads, game.best_order, game.best_length) == (
        pytest.approx(30.0 * sensors[game.best_heads].sum())
    )
    assert game.best_cost > uav_only
    # The CHP's rewards now include the sensor term: a chooser's move pays its cluster's energy change.
    np.testing.assert_allclose(game.chp.node_cost_m[:-1], 30.0 * sensors / game.objective.j_per_m, rtol=1e-12)


def test_a_negative_weight_is_refused_and_changes_nothing():
    game = small_game()
    game.post(SetSensorWeight(-1.0))
    game.step()
    assert game.notice is not None and "sensor_weight" in game.notice
    assert game.params.sensor_weight == 0.0 and game.chp.node_cost_m is None
    assert game.best_cost == pytest.approx(
        game.objective.uav_energy(game.best_heads, game.best_order, game.best_length)
    )
