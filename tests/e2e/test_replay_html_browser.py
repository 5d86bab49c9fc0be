"""The exported replay opened from disk in headless Chromium with no network: the slider and the arrow keys
move the drawn route to each frame's route, and the page logs no error."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.game.game import StackelbergGame
from core.game.timeline import Timeline
from core.model.params import GameParams, ScenarioParams
from core.model.scenario import generate_scenario
from core.runs.replay_html import DIV_ID, central_route, game_from_timeline, write_replay_html
from tests.helpers import eventually

pytestmark = pytest.mark.browser

ROUTE = "best route (one tour from the base)"
STATE_JS = (
    """(name) => {
  const gd = document.getElementById(%r);
  const i = gd.data.findIndex((t) => t.name === name);
  return {active: gd._fullLayout.sliders[0].active, drawn: Array.from(gd.data[i].customdata),
          frames: gd._transitionData._frames.map((f) => [f.name, Array.from(f.data[0].customdata)])};
}"""
    % DIV_ID
)


@pytest.fixture(scope="module")
def replay_file(tmp_path_factory):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        scenario = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(5))
        params = GameParams(
            nop_epochs=160, rounds=2, chp_max_epochs=40, chp_patience=5, tolerance=0.01, nop_parallel_tours=8
        )
        game = StackelbergGame(scenario, "gf-dueling", 5, game=params)
        timeline = Timeline()
        game.subscribe(timeline.observe)
        game.run()
        central = central_route(scenario, game.params, time_limit_s=0.2)
        replay = game_from_timeline(timeline, scenario, uav=game.uav, params=game.params, central=central)
        return write_replay_html(tmp_path_factory.mktemp("replay") / "replay.html", replay, max_frames=40)
    finally:
        torch.set_num_threads(threads)


def test_the_file_plays_offline_and_the_slider_moves_the_route(browser, replay_file):
    context = browser.new_context(viewport={"width": 1440, "height": 900}, offline=True)
    fetched, errors = [], []

    def only_files(route):  # offline already; anything but the file itself is counted and refused
        if route.request.url.startswith("file://"):
            route.continue_()
        else:
            fetched.append(route.request.url)
            route.abort()

    context.route("**/*", only_files)
    page = context.new_page()
    page.on("console", lambda m: m.type == "error" and errors.append(m.text))
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(replay_file.as_uri())
        page.wait_for_selector(".slider-rail-rect")
        state = page.evaluate(STATE_JS, ROUTE)
        frames = state["frames"]
        assert len(frames) == 40 and state["active"] == 0 and state["drawn"] == frames[0][1]
        assert frames[-1][1] != frames[0][1]  # the route changes over the game

        # A click at the rail's right end moves to the last frame and draws its route.
        rail = page.locator(".slider-rail-rect").bounding_box()
        page.mouse.click(rail["x"] + rail["width"] - 2, rail["y"] + rail["height"] / 2)
        eventually(lambda: page.evaluate(STATE_JS, ROUTE)["active"] == 39, timeout=10)
        eventually(lambda: page.evaluate(STATE_JS, ROUTE)["drawn"] == frames[-1][1], timeout=10)
        assert page.locator(".gtitle").text_content().startswith(f"Epoch {frames[-1][0]} of")

        # The arrow keys step back and forth, one frame at a time.
        target = next(i for i in range(38, -1, -1) if frames[i][1] != frames[-1][1])
        for _ in range(39 - target):
            page.keyboard.press("ArrowLeft")
        eventually(lambda: page.evaluate(STATE_JS, ROUTE)["active"] == target, timeout=10)
        eventually(lambda: page.evaluate(STATE_JS, ROUTE)["drawn"] == frames[target][1], timeout=10)
        assert page.locator(".gtitle").text_content().startswith(f"Epoch {frames[target][0]} of")
        page.keyboard.press("ArrowRight")
        eventually(lambda: page.evaluate(STATE_JS, ROUTE)["drawn"] == frames[target + 1][1], timeout=10)
        assert page.locator(".slider-container").text_content().count(f"Epoch {frames[target + 1][0]}") == 1
    finally:
        context.close()
    assert not fetched, fetched
    assert not errors, errors
