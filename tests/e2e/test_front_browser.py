"""The Front tab in the browser: Sweep W draws every swept point, the central-sink and the game's points with
the core's values; Show point draws that point's sinks in the tab's scene; Cancel stops a sweep."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from core.routing.front import price_route, sweep_front
from dashboard.scene_paths import FRONT_SINKS
from dashboard.tab_view.overlays import route_nodes
from tests.helpers import VISIBLE, close_notifications, dashboard_page, small_dashboard

pytestmark = [pytest.mark.browser, pytest.mark.slow]

ITERATIONS = 200
"""PyVRP's iterations per point: the same front in the dashboard and here, however busy the machine is."""
FIGURE = """() => {
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
    (g) => g.layout && g.layout.title && g.layout.title.text.startsWith('UAV vs sensors'));
  if (!gd || !gd.data) return null;
  return Object.fromEntries(gd.data.map((t) => [t.name, {x: t.x, y: t.y, w: t.customdata || null}]));
}"""
SHOTS = os.environ.get("FRONT_SCREENSHOTS")
"""A folder to save the tab's screenshots in (for a person to look at), or unset."""


def figure_when(page, predicate, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while True:
        found = page.evaluate(FIGURE)
        if found is not None and predicate(found):
            return found
        assert time.monotonic() < deadline, f"the front's figure never showed what was expected: {found}"
        time.sleep(0.3)


@pytest.mark.parametrize("size", [(1440, 900), (1280, 720)])
def test_sweep_draws_the_front_and_a_point_is_shown_in_the_scene(browser, size):
    with small_dashboard() as app, dashboard_page(browser, app.url, size=size) as page:
        close_notifications(page)
        app.tabs.front.worker.max_iterations = ITERATIONS
        page.get_by_role("tab", name="Front", exact=True).first.click()
        page.get_by_role("button", name="Sweep W").click()
        page.get_by_text("Swept 8 of 8 points").first.wait_for(timeout=120_000)
        snap = app.latest
        expected = sweep_front(snap.scenario, snap.uav, snap.params, points=8, max_iterations=ITERATIONS)
        game = price_route(snap.scenario, snap.uav, snap.params, snap.best_heads, snap.best_order)
        found = figure_when(
            page,
            lambda f: "front (W swept)" in f and "central nodes" in f and "game's best route" in f,
        )
        front = found["front (W swept)"]
        assert len(front["x"]) == 8
        assert front["w"] == pytest.approx([p.sensor_weight for p in expected.points])
        assert front["x"] == [p.lifetime_rounds for p in expected.points]
        assert front["y"] == pytest.approx([p.uav_j / 1e3 for p in expected.points], rel=1e-6)
        assert found["central nodes"]["x"] == [expected.central.lifetime_rounds]
        assert found["central nodes"]["y"] == pytest.approx([expected.central.uav_j / 1e3], rel=1e-6)
        assert found["game's best route"]["x"] == [game.lifetime_rounds]
        assert found["game's best route"]["y"] == pytest.approx([game.uav_j / 1e3], rel=1e-6)

        # Show the sensors' end of the front: its sinks are drawn in this tab's scene.
        last = expected.points[-1]
        label = next(o for o in page_options(app) if o.startswith(f"W = {last.sensor_weight:.3g}:"))
        page.get_by_label("Show point").click()
        page.get_by_role("option", name=label, exact=True).click()
        page.wait_for_function(f"(name) => ({VISIBLE})(name) === true", arg=FRONT_SINKS, timeout=20_000)
        tab = app.tabs.tabs[0]
        shown = tab.front.shown
        assert shown is not None and np.array_equal(shown.heads, last.heads)
        _, sinks = route_nodes(snap.scenario, app.scene.frame, last.heads, last.order)
        assert np.allclose(tab.front.overlay.sinks.points, sinks)
        if SHOTS:
            time.sleep(1.5)
            page.screenshot(path=os.path.join(SHOTS, f"front-{size[0]}x{size[1]}.png"))


def page_options(app) -> tuple[str, ...]:
    return tuple(app.tabs.tabs[0].front.choice.options)


def test_cancel_stops_the_sweep_and_says_so(browser):
    with small_dashboard() as app, dashboard_page(browser, app.url) as page:
        close_notifications(page)
        worker = app.tabs.front.worker
        worker.time_limit_s = 1.0  # 9 searches of 1 s: time enough to press Cancel in the middle
        page.get_by_role("tab", name="Front", exact=True).first.click()
        page.get_by_role("button", name="Sweep W").click()
        page.get_by_text("of 8 points done").first.wait_for(timeout=30_000)
        page.get_by_role("button", name="Cancel the sweep").click()
        page.get_by_text("Sweep cancelled after").first.wait_for(timeout=30_000)
        state = worker.state
        assert not state.running and state.front is not None and state.front.cancelled
        assert len(state.front.points) < 8
        done = state.done
        time.sleep(2.0)
        assert worker.state.done == done  # progress stopped
        found = figure_when(page, lambda f: "front (W swept)" in f or len(state.front.points) == 0)
        if state.front.points:
            assert len(found["front (W swept)"]["x"]) == len(state.front.points)
