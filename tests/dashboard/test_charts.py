"""Plotly charts of the dashboard: energies under the current UAV, the baseline line, bounded point counts."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from core.game.game import StackelbergGame
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from dashboard.charts import decimate_indices, energy_figure, utility_figure


@pytest.fixture(scope="module")
def snapshot():
    s = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    game = StackelbergGame(s, "gf-dueling", seed=0, game=GameParams(nop_epochs=200, rounds=2))
    game.run(max_epochs=150)
    return game.snapshot()


def test_decimation_keeps_first_and_last_and_bounds_the_count():
    assert list(decimate_indices(5, 10)) == [0, 1, 2, 3, 4]
    idx = decimate_indices(100_000, 400)
    assert len(idx) <= 400 and idx[0] == 0 and idx[-1] == 99_999
    assert np.all(np.diff(idx) > 0)


def test_energy_chart_draws_the_history_in_kj_and_the_baseline_level(snapshot):
    fig = json.loads(energy_figure(snapshot, baseline_energy_j=250_000.0).to_json())
    names = [t["name"] for t in fig["data"]]
    assert names == ["training route", "greedy route", "best so far"]
    best = np.array(fig["data"][2]["y"], dtype=float)
    expected = snapshot.energy(snapshot.history.column("best_tour_length")) / 1000
    np.testing.assert_allclose(best, expected, rtol=1e-5)
    assert np.all(np.diff(best) <= 1e-6)  # best so far never rises
    (line,) = fig["layout"]["shapes"]
    assert line["y0"] == line["y1"] == pytest.approx(250.0)


def test_energy_chart_follows_the_uav_parameters(snapshot):
    heavy = dataclasses.replace(snapshot, uav=UavParams(mass_kg=5.0))
    light = json.loads(energy_figure(snapshot).to_json())["data"][2]["y"]
    more = json.loads(energy_figure(heavy).to_json())["data"][2]["y"]
    assert all(b > a for a, b in zip(light, more))


def test_long_histories_are_decimated(snapshot):
    fig = json.loads(energy_figure(snapshot, max_points=20).to_json())
    assert all(len(t["x"]) <= 20 for t in fig["data"])
    assert fig["data"][0]["x"][-1] == snapshot.history.n  # the latest epoch is always drawn


def test_utility_chart_splits_partners_and_draws_epsilon(snapshot):
    fig = json.loads(utility_figure(snapshot).to_json())
    chp, nop, eps = fig["data"]
    partner = snapshot.history.column("partner")
    assert len(chp["x"]) == int((partner == 0).sum()) and len(nop["x"]) == int((partner == 1).sum())
    assert eps["yaxis"] == "y2" and all(0 <= v <= 1 for v in eps["y"])


def test_empty_figures_are_valid_json():
    assert json.loads(energy_figure(None).to_json())["data"] == []
    assert json.loads(utility_figure(None).to_json())["data"] == []


def test_charts_offer_no_upload_to_chart_studio():
    config = json.loads(energy_figure(None).to_json())["config"]
    assert config["showSendToCloud"] is False and config["showEditInChartStudio"] is False
    assert "sendDataToCloud" in config["modeBarButtonsToRemove"]


def test_each_game_has_its_own_axes_revision():
    """viser pins layout.uirevision; the axes' own revision changes with the game, so a page forgets the
    old game's zoom and ranges (D9), and keeps them between two updates of one game."""
    for figure in (energy_figure, utility_figure):
        one = json.loads(figure(None, game=1).to_json())["layout"]
        again = json.loads(figure(None, game=1).to_json())["layout"]
        two = json.loads(figure(None, game=2).to_json())["layout"]
        axes = [k for k in one if k.startswith(("xaxis", "yaxis"))]
        assert {"xaxis", "yaxis"} <= set(axes)
        for k in axes:
            assert one[k]["uirevision"] == again[k]["uirevision"] != two[k]["uirevision"]
            assert one[k]["uirevision"]  # a falsy revision would keep nothing


def test_a_figure_without_data_has_fixed_axes():
    """A new game's first figure has nothing to autorange: fixed axes, so a page drops the old ranges."""
    assert json.loads(energy_figure(None).to_json())["layout"]["xaxis"]["range"] == [0, 1]
    assert json.loads(utility_figure(None).to_json())["layout"]["yaxis"]["range"] == [0, 1]
    with_baseline = json.loads(energy_figure(None, baseline_energy_j=300_000.0).to_json())["layout"]
    assert with_baseline["yaxis"]["range"] == [0, 600]  # the baseline's dashed line stays in view
