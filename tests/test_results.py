"""RouteResult: the one result document of the solver, the runs, the experiments and the dashboard export."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.game.game import StackelbergGame
from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.results import RouteResult, Training
from core.solve import solve

TINY = GameParams(nop_epochs=48, rounds=2, chp_max_epochs=20, chp_patience=5)

DOCUMENT_KEYS = [
    "instance",
    "algo",
    "seed",
    "heads",
    "cluster_ids",
    "order",
    "tour",
    "tour_length",
    "flight_length_m",
    "energy_j",
    "sorties",
    "feasible",
    "uavs",
    "objective",
    "sensor_weight",
    "sensor_energy_j",
    "cost_j",
    "wall_s",
    "epochs",
    "chp_epochs",
    "nop_epochs",
    "rounds",
    "equilibrium",
    "equilibria",
    "env_steps",
    "train_wall_s",
    "local_search",
    "restart_at_equilibrium",
    "learning_rate_nop",
    "learning_rate_chp",
    "chp_network",
    "uav",
    "scenario",
]


@pytest.fixture(scope="module")
def game(request):
    from tests.helpers import limbic_scenario

    g = StackelbergGame(limbic_scenario(seed=1), "gf-dueling", seed=3, game=TINY)
    g.run()
    return g


def test_game_document_keys_and_values(game):
    doc = RouteResult.from_game(game, instance="tiny").to_dict()
    assert list(doc) == DOCUMENT_KEYS
    res = game.result()
    s = game.scenario
    assert doc["heads"] == [int(s.node_ids[h]) for h in res.heads]
    assert doc["order"] == [int(s.cluster_ids[c]) for c in res.order]
    assert doc["tour"] == [int(s.node_ids[res.heads[c]]) for c in res.order]
    assert doc["tour_length"] == s.tour_length(res.heads, res.order)
    assert doc["energy_j"] == res.energy_j and doc["flight_length_m"] == res.flight_length_m
    assert doc["epochs"] == res.epochs and doc["equilibria"] == res.equilibria
    assert doc["learning_rate_chp"] == game.chp.params.learning_rate
    assert doc["instance"] == "tiny" and doc["wall_s"] == res.wall_s
    # One sortie for a route one battery flies: the whole tour, the route's energy, its share of the battery.
    assert doc["feasible"] is True and doc["uavs"] == 1 and doc["objective"] == "energy"
    (sortie,) = doc["sorties"]
    assert sortie["tour"] == doc["tour"] and sortie["energy_j"] == doc["energy_j"] and sortie["uav"] == 0
    assert sortie["battery_used"] == pytest.approx(doc["energy_j"] / (game.uav.battery_wh * 3600))
    json.dumps(doc, allow_nan=False)  # plain JSON


def test_round_trip(game):
    result = RouteResult.from_game(game)
    doc = result.to_dict()
    back = RouteResult.from_dict(json.loads(json.dumps(doc)))
    assert back == result
    assert back.to_dict() == doc
    extra = RouteResult.from_dict({**doc, "run_dir": "runs/x", "history": {"epoch": [1.0]}, "run": "x"})
    assert extra.to_dict() == {**doc, "run_dir": "runs/x", "history": {"epoch": [1.0]}, "run": "x"}


def test_from_snapshot_equals_from_game(game):
    assert RouteResult.from_snapshot(game.snapshot()) == RouteResult.from_game(game)


def test_solve_returns_what_from_game_gives(tiny_scenario):
    result = solve(tiny_scenario, "dueling", 2, game=TINY)
    game = StackelbergGame(tiny_scenario, "dueling", 2, game=TINY)
    game.run()
    expected = RouteResult.from_game(game)
    wall = {"wall_s", "train_wall_s"}
    got = {k: v for k, v in result.to_dict().items() if k not in wall}
    assert got == {k: v for k, v in expected.to_dict().items() if k not in wall}
    assert result.training.learning_rate_chp is None  # the baseline has no CHP: null in the document


def test_reference_document_keeps_its_keys(tiny_scenario):
    doc = solve(tiny_scenario, "reference", 0, time_limit_s=0.2).to_dict()
    assert "chp_epochs" not in doc and "equilibria" not in doc
    assert doc["epochs"] == 0 and doc["equilibrium"] is False
    assert RouteResult.from_dict(doc).to_dict() == doc


def test_sorties_in_the_document_for_a_small_battery(game):
    from core.model.sorties import split_route

    res = game.result()
    alone = max(split_route(game.scenario, res.heads, np.array([c]), game.uav).energy_j for c in res.order)
    small = UavParams(battery_wh=max(1.1 * alone, res.energy_j / 1.8) / 3600 / 0.8)
    r = RouteResult.from_route(game.scenario, small, "hand", 0, res.heads, res.order, res.tour_length)
    doc = r.to_dict()
    assert len(doc["sorties"]) >= 2 and doc["feasible"]
    assert [n for x in doc["sorties"] for n in x["tour"]] == doc["tour"]
    assert doc["energy_j"] == pytest.approx(sum(x["energy_j"] for x in doc["sorties"]))
    assert all(x["battery_used"] <= 0.8 for x in doc["sorties"])
    assert RouteResult.from_dict(json.loads(json.dumps(doc))) == r
    assert "sorties" in r.battery_line
    with pytest.raises(ValueError, match="sorties"):
        RouteResult.from_dict({**doc, "sorties": [{"tour": "x"}]})
    old = {k: v for k, v in doc.items() if k not in ("sorties", "feasible")}
    assert RouteResult.from_dict(old).sorties is None  # documents from before sorties still read


def test_the_sensors_side_and_the_weighted_cost_are_in_the_document(tiny_scenario):
    from core.model.radio import RadioParams, sink_costs

    w = 2.5
    result = solve(tiny_scenario, "reference", 0, time_limit_s=0.2, game=GameParams(sensor_weight=w))
    doc = result.to_dict()
    heads = np.searchsorted(tiny_scenario.node_ids, doc["heads"])  # node ids -> indices
    by_hand = float(sink_costs(tiny_scenario, UavParams(), RadioParams())[heads].sum())  # default radio
    assert doc["sensor_weight"] == w and doc["sensor_energy_j"] == pytest.approx(by_hand)
    assert doc["cost_j"] == pytest.approx(doc["energy_j"] + w * by_hand)
    assert RouteResult.from_dict(json.loads(json.dumps(doc))) == result
    assert f"cost {doc['cost_j']:,.0f} J (UAV + 2.5 x sensors)" in result.sensor_line
    old = {k: v for k, v in doc.items() if k not in ("sensor_weight", "sensor_energy_j", "cost_j")}
    assert RouteResult.from_dict(old).sensor_energy_j is None  # older documents still read
    with pytest.raises(ValueError, match="'sensor_energy_j' must be"):
        RouteResult.from_dict({**doc, "sensor_energy_j": "lots"})


def test_explicit_instance_has_no_scenario_document():
    d = np.array([[0, 1, 2, 3], [1, 0, 4, 5], [2, 4, 0, 6], [3, 5, 6, 0]], dtype=float)
    s = Scenario(
        np.zeros((4, 2)), [0, 0, 1, 1], [1, 2, 3, 4], [1, 2], distance="explicit", explicit_distances=d
    )
    r = RouteResult.from_route(s, UavParams(), "hand", 0, np.array([0, 2]), np.array([0, 1]), 4.0)
    assert r.scenario is None and r.to_dict()["scenario"] is None
    assert r.tour == (1, 3) and r.order == (1, 2)


def test_order_is_read_from_the_tour_when_missing(game):
    doc = RouteResult.from_game(game).to_dict()
    old = {k: v for k, v in doc.items() if k != "order"}
    assert RouteResult.from_dict(old).order == tuple(doc["order"])


BAD = [
    (lambda d: [1], "a result must be a JSON object"),
    (lambda d: {k: v for k, v in d.items() if k != "tour"}, "no 'tour'"),
    (lambda d: {**d, "seed": "0"}, "'seed' must be an integer"),
    (lambda d: {**d, "seed": True}, "'seed' must be an integer"),
    (lambda d: {**d, "tour_length": "long"}, "'tour_length' must be a finite number"),
    (lambda d: {**d, "heads": [1, 2.5]}, "'heads' must be a list of integer ids"),
    (lambda d: {**d, "equilibrium": 1}, "'equilibrium' must be true or false"),
    (lambda d: {k: v for k, v in d.items() if k != "env_steps"}, "no 'env_steps'"),
    (lambda d: {**d, "learning_rate_chp": "x"}, "'learning_rate_chp' must be a finite number or null"),
    (lambda d: {**d, "uav": {"wings": 2}}, "uav has an unknown field 'wings'"),
    (lambda d: {**d, "uav": {"speed_mps": -1.0}}, "uav: speed_mps must be"),
    (lambda d: {**d, "scenario": 3}, "'scenario' must be an object or null"),
]


@pytest.mark.parametrize("edit, message", BAD, ids=[m for _, m in BAD])
def test_bad_document_one_line_error(game, edit, message):
    doc = edit(RouteResult.from_game(game).to_dict())
    with pytest.raises(ValueError) as info:
        RouteResult.from_dict(doc, source="r.json")
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(info.value).startswith("r.json: ")


def test_training_fields_are_the_documented_ones():
    names = [f for f in Training.__dataclass_fields__]
    assert set(names) <= set(DOCUMENT_KEYS)
