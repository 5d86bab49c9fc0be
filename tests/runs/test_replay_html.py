"""The replay as one self-contained HTML file: frames that are the timeline's routes, the sampling of a long
game, the run folder's routes.jsonl it is built from, and ``python -m core replay``."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import torch

from core.cli import main
from core.game.game import StackelbergGame
from core.game.timeline import Timeline
from core.model.params import GameParams, ScenarioParams
from core.model.scenario import generate_scenario
from core.runs.recorder import ROUTES, RunError, RunRecorder
from core.runs.replay_html import (
    ReplayGame,
    central_route,
    game_from_run,
    game_from_timeline,
    replay_figure,
    replay_html,
    sample_epochs,
)
from core.runs.resume import read_routes, repair_routes


def tiny_game(seed: int = 5) -> StackelbergGame:
    scenario = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(seed))
    params = GameParams(
        nop_epochs=160, rounds=2, chp_max_epochs=40, chp_patience=5, tolerance=0.01, nop_parallel_tours=8
    )
    return StackelbergGame(scenario, "gf-dueling", seed, game=params)


@pytest.fixture(scope="module")
def played():
    """A tiny game played to its end with a timeline listening, and its central-node route."""
    torch.set_num_threads(1)
    game = tiny_game()
    timeline = Timeline()
    game.subscribe(timeline.observe)
    game.run()
    return game, timeline, central_route(game.scenario, game.params, time_limit_s=0.2)


def test_frames_are_the_timelines_best_routes(played):
    game, timeline, central = played
    replay = game_from_timeline(timeline, game.scenario, uav=game.uav, params=game.params, central=central)
    figure = json.loads(json.dumps(replay_figure(replay, max_frames=1000)))  # as the page gets it: JSON
    s = game.scenario
    names = [t["name"] for t in figure["data"]]
    route_i = names.index("best route (one tour from the base)")
    sinks_i = names.index("sinks chosen")
    frames = figure["frames"]
    assert [int(f["name"]) for f in frames] == list(range(timeline.first_epoch, timeline.last_epoch + 1))
    drawn = set()
    history_energy = np.asarray(timeline.history.column("best_energy_j"))
    for frame in frames:
        epoch = int(frame["name"])
        best = timeline.at(epoch).best
        assert frame["traces"] == [route_i, sinks_i]
        route, sinks = frame["data"]
        visited = [int(best.heads[k]) for k in best.order]
        assert route["customdata"] == [-1, *visited, -1]  # from the base, through the sinks, back
        np.testing.assert_allclose(route["x"][1:-1], s.positions[visited, 0] / 1000.0, atol=1e-5)
        np.testing.assert_allclose(route["y"][1:-1], s.positions[visited, 1] / 1000.0, atol=1e-5)
        np.testing.assert_allclose([route["x"][0], route["y"][0]], s.base_station / 1000.0, atol=1e-5)
        assert sinks["customdata"] == [int(h) for h in best.heads]
        np.testing.assert_allclose(sinks["x"], s.positions[best.heads, 0] / 1000.0, atol=1e-5)
        title = frame["layout"]["title"]["text"]
        assert title.startswith(f"Epoch {epoch} of {timeline.last_epoch}")
        if epoch >= 1:
            assert f"{history_energy[epoch - 1] / 1000:,.1f} kJ" in title
        drawn.add(tuple(visited))
    assert len(drawn) >= 2  # the route changed during the game, and the frames follow it
    # The central-node route is drawn once, through the central nodes, and never moves.
    central_trace = next(t for t in figure["data"] if t["name"].startswith("central-node route"))
    central_nodes = s.central_nodes[central.order]
    np.testing.assert_allclose(central_trace["x"][1:-1], s.positions[central_nodes, 0] / 1000.0, atol=1e-5)
    # The slider's steps are the frames, in order.
    steps = figure["layout"]["sliders"][0]["steps"]
    assert [st["args"][0] for st in steps] == [[f["name"]] for f in frames]


def test_a_long_game_is_sampled_evenly_with_both_ends():
    epochs = sample_epochs(0, 5000)
    assert len(epochs) == 200 and epochs[0] == 0 and epochs[-1] == 5000
    gaps = np.diff(epochs)
    assert gaps.min() >= 25 and gaps.max() <= 26
    assert sample_epochs(3, 7) == [3, 4, 5, 6, 7] and sample_epochs(4, 4) == [4]
    with pytest.raises(ValueError, match="max_frames"):
        sample_epochs(0, 10, 1)


def test_the_page_is_self_contained_and_says_how_it_was_sampled(played):
    game, timeline, central = played
    replay = game_from_timeline(timeline, game.scenario, uav=game.uav, params=game.params, central=central)
    page = replay_html(replay, max_frames=10)
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, flags=re.I)  # nothing fetched: no script src at all
    assert not re.search(r"<link[^>]*https?://", page, flags=re.I)
    assert len(page) > 1_000_000  # plotly.js inline
    assert "10 of the" in page and "evenly spaced (first and last" in page
    # The frames as the page holds them (parsed from the page, not the figure built for it).
    at = page.index("Plotly.addFrames(")
    frames, _ = json.JSONDecoder().raw_decode(page, page.index("[", at))
    names = [int(f["name"]) for f in frames]
    assert names == sample_epochs(timeline.first_epoch, timeline.last_epoch, 10) and len(names) == 10
    for frame in frames:
        best = timeline.at(int(frame["name"])).best
        assert frame["data"][0]["customdata"] == [-1, *[int(best.heads[k]) for k in best.order], -1]


def test_a_recorded_run_keeps_its_routes_and_replays_on_the_command_line(tmp_path, capsys):
    game = tiny_game()
    timeline = Timeline()
    game.subscribe(timeline.observe)
    with RunRecorder.create(tmp_path / "runs", game, instance="tiny", checkpoint_every=50) as recorder:
        game.run()
    run = recorder.run_dir
    recorded = read_routes(run)
    assert recorded[0].epoch == 0  # the route the game starts from, before its first epoch
    replay = game_from_run(run, central_time_limit_s=None)
    for epoch in range(timeline.first_epoch, game.epoch + 1):  # the same best route at every epoch
        a, b = replay.route_at(epoch), timeline.at(epoch).best
        np.testing.assert_array_equal(a.heads, b.heads)
        np.testing.assert_array_equal(a.order, b.order)
        assert a.tour_length == b.tour_length

    assert replay.last_epoch == game.epoch and replay.central is None
    out = tmp_path / "replay.html"
    assert main(["replay", str(run), "--html", str(out), "--central-time-limit", "0.2"]) == 0
    said = capsys.readouterr().out
    assert f"epochs 0 to {game.epoch}" in said and str(out) in said
    page = out.read_text()
    assert "central-node route" in page and not re.search(r"<script[^>]*\bsrc\s*=", page, flags=re.I)

    # A torn last line (a kill mid-write) is ignored; the run still replays.
    with open(run / ROUTES, "ab") as f:
        f.write(b'{"epoch": 99999, "heads": [1, 2')
    assert read_routes(run)[-1].epoch == recorded[-1].epoch

    # One-line errors: no run, an output path that cannot be written, no routes.jsonl, no route yet.
    for argv, says in (
        (["replay", str(tmp_path / "nope"), "--html", str(out)], "no such run folder"),
        (["replay", str(run), "--html", str(tmp_path / "no" / "x.html")], "no such folder for --html"),
        (["replay", str(run), "--html", str(tmp_path)], "is a folder"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and says in err and err.count("\n") == 1
    (run / ROUTES).write_bytes(b"")
    assert main(["replay", str(run), "--html", str(out)]) == 2
    assert "no route recorded yet" in capsys.readouterr().err
    (run / ROUTES).unlink()
    with pytest.raises(RunError, match="routes.jsonl"):
        game_from_run(run, central_time_limit_s=None)


def test_resume_cuts_the_routes_found_after_the_checkpoint(tmp_path):
    path = tmp_path / ROUTES
    lines = [{"epoch": e, "heads": [e, 1], "order": [0, 1], "tour_length": 1.0 * e} for e in (0, 5, 12, 30)]
    path.write_text("".join(json.dumps(x) + "\n" for x in lines) + '{"epoch": 31')
    kept = repair_routes(path, upto_epoch=12)
    assert [r.epoch for r in kept] == [0, 5, 12]
    assert [json.loads(x)["epoch"] for x in path.read_text().splitlines()] == [0, 5, 12]


def test_a_replay_needs_a_route():
    game = tiny_game()
    with pytest.raises(ValueError, match="at least one recorded route"):
        ReplayGame(game.scenario, (), 0, np.zeros(0), np.zeros(0), np.zeros(0))
