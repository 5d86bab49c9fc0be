"""Plotly charts of the dashboard: energies under the current UAV, the baseline line, bounded point counts."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from core.game.game import StackelbergGame
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from dashboard.charts import best_energy_steps, decimate_indices, energy_figure, utility_figure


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
    old game's zoom and ranges, and keeps them between two updates of one game."""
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


def test_the_empty_figure_and_the_games_data_have_different_axes_revisions(snapshot):
    """The fixed axes of a game's empty figure are not kept for its data: plotly would keep "autorange
    off" under one revision and draw the curve on its default axes (x -1..6, y -1..4)."""
    for figure in (energy_figure, utility_figure):
        empty = json.loads(figure(None, game=3).to_json())["layout"]
        data = json.loads(figure(snapshot, game=3).to_json())["layout"]
        for k in [k for k in empty if k.startswith(("xaxis", "yaxis"))]:
            assert empty[k]["uirevision"] != data[k]["uirevision"]
        assert "range" not in data["xaxis"] and "autorange" not in data["xaxis"]  # plotly autoranges it


def _played_with_timeline(uav: UavParams):
    from core.game.timeline import Timeline

    s = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    game = StackelbergGame(s, "gf-dueling", seed=0, game=GameParams(nop_epochs=200, rounds=2), uav=uav)
    timeline = Timeline()
    game.subscribe(timeline.observe)
    game.run(max_epochs=150)
    return game.snapshot(), timeline


def test_the_best_line_is_priced_over_its_sorties_and_ends_at_the_status_figure():
    snap, timeline = _played_with_timeline(UavParams(battery_wh=40.0))
    one_flight = float(snap.energy(snap.best_tour_length))
    assert snap.best_energy_j > one_flight * 1.01  # the battery forces sorties: the two prices differ
    steps = best_energy_steps(
        timeline.best_routes(), lambda r: snap.route_energy_j(r.heads, r.order, r.tour_length)
    )
    fig = json.loads(energy_figure(snap, best_steps=steps).to_json())
    names = [t["name"] for t in fig["data"]]
    assert names == [
        "training route (one flight)",
        "greedy route (one flight)",
        "best so far (over its sorties)",
    ]
    best = np.array(fig["data"][2]["y"], dtype=float)
    assert best[-1] == pytest.approx(snap.best_energy_j / 1000, rel=1e-5)  # what the status says (6 digits)
    lower = snap.energy(snap.history.column("best_tour_length")) / 1000  # one flight: a lower bound
    assert np.all(best >= lower * (1 - 1e-5))
    assert snap.current_energy_j >= float(snap.energy(snap.tour_length)) * (1 - 1e-9)


def test_without_sorties_the_best_line_is_the_one_flight_energy():
    snap, timeline = _played_with_timeline(UavParams(battery_wh=10_000.0))  # even a random tour fits
    steps = best_energy_steps(
        timeline.best_routes(), lambda r: snap.route_energy_j(r.heads, r.order, r.tour_length)
    )
    fig = json.loads(energy_figure(snap, best_steps=steps).to_json())
    assert [t["name"] for t in fig["data"]] == ["training route", "greedy route", "best so far"]
    expected = snap.energy(snap.history.column("best_tour_length")) / 1000
    np.testing.assert_allclose(np.array(fig["data"][2]["y"], dtype=float), expected, rtol=1e-5)


def test_the_replay_mark_script_names_the_epoch_or_none():
    from dashboard.charts import REPLAY_MARK_JS, replay_mark_js

    assert replay_mark_js(1160) == (
        "window.__replayEpoch = 1160; if (window.Plotly && window.Plotly.__replayMark) "
        "window.Plotly.__replayMark(1160);"
    )
    assert "__replayMark(null)" in replay_mark_js(None)
    assert "%(" not in REPLAY_MARK_JS and "replayed epoch" in REPLAY_MARK_JS
