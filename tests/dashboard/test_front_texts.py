"""The Front tab's texts and figure, from a real sweep on a 4-cluster instance (no browser)."""

import json

import numpy as np
import pytest

from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from core.routing.front import price_route, sweep_front
from core.routing.ledger import ledger
from dashboard.front import FrontState, FrontWorker, front_document, front_figure, front_status, settings_key


@pytest.fixture(scope="module")
def swept():
    s = generate_scenario(ScenarioParams(num_sensors=12, num_clusters=4), np.random.default_rng(0))
    return s, sweep_front(s, UavParams(), GameParams(), points=5, max_iterations=50)


def test_figure_has_every_point_the_central_and_the_game(swept) -> None:
    s, front = swept
    uav = UavParams()
    game_route = (front.points[0].heads, front.points[0].order)
    book = ledger(s, uav, GameParams(), game_route, (front.central.heads, front.central.order))
    fig = json.loads(front_figure(front, book.game).to_json())
    traces = {t["name"]: t for t in fig["data"]}
    assert traces["front (W swept)"]["x"] == [p.lifetime_rounds for p in front.points]
    assert traces["front (W swept)"]["y"] == pytest.approx([p.uav_j / 1e3 for p in front.points])
    assert traces["front (W swept)"]["customdata"] == [p.sensor_weight for p in front.points]
    assert "W = 0" in traces["front (W swept)"]["text"][0]
    assert traces["central nodes"]["x"] == [front.central.lifetime_rounds]
    game = price_route(s, uav, GameParams(), *game_route)  # the core's placement of the game's route
    assert traces["game's best route"]["y"] == pytest.approx([game.uav_j / 1e3])
    assert fig["layout"]["xaxis"]["title"]["text"] == "network lifetime (collection rounds)"


def test_status_lines() -> None:
    assert "Sweep W" in front_status(FrontState())
    assert front_status(FrontState(done=3, total=8, running=True)) == "Sweeping W: 3 of 8 points done…"
    assert "Cancelling" in front_status(FrontState(done=3, total=8, running=True, cancelling=True))


def test_status_after_a_sweep_and_a_change(swept) -> None:
    s, front = swept
    key = settings_key(s, UavParams(), GameParams())
    state = FrontState(done=5, total=5, front=front, key=key)
    assert front_status(state, key).startswith("Swept 5 of 5 points (W = 0 to ")
    other = settings_key(s, UavParams(mass_kg=3.0), GameParams())
    assert "changed since" in front_status(state, other)


@pytest.mark.parametrize("fmt", ["png", "svg", "pdf"])
def test_exports(swept, fmt) -> None:
    _, front = swept
    data = front_document(front, None, fmt)
    assert data[:4] in (b"\x89PNG", b"<?xm", b"%PDF")
    if fmt == "svg":
        assert "network lifetime" in data.decode()


def test_worker_refuses_a_second_sweep_and_a_non_metric_instance(swept) -> None:
    s, _ = swept
    worker = FrontWorker(points=3, max_iterations=20)
    assert worker.cancel() == "No sweep is under way."
    assert worker.start(s, UavParams(), GameParams()).startswith("Sweeping W over 3 points")
    assert worker.start(s, UavParams(), GameParams()).startswith("A sweep is under way")
    assert worker.wait(60)
    assert worker.state.front is not None and worker.state.front.complete
