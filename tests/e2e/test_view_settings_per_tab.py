"""The route drawn, the UAV animation and the height exaggeration are each browser tab's own:
a presenter's changes in one page leave the audience's page as it was; every page draws the best route so
far, the one the comparison compares."""

from __future__ import annotations

import time

import numpy as np
import pytest

from core.model.params import GameParams
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import small_scenario

pytestmark = pytest.mark.browser

STATE = """(name) => {
  const node = window.__viserSceneTree.getState()[name];
  if (!node) return null;
  const p = node.message && node.message.props && node.message.props.points;
  let maxZ = null;
  if (p && p.length) {
    const a = Array.from(p);
    maxZ = Math.max(...a.filter((_, i) => i % 3 === 2));
  }
  return {visible: node.visibility === undefined ? true : node.visibility, maxZ};
}"""


@pytest.fixture(scope="module")
def app():
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=small_scenario(),
            game=GameParams(nop_epochs=100_000, rounds=20),
            autostart=False,  # started once the views are set (training from the start: 60 s against 35)
            baseline_time_limit_s=0.2,
        )
    )
    assert a.trainer.wait_ready(30)
    yield a
    a.close()


def state(page, name):
    return page.evaluate(STATE, name)


def wait_state(page, name, check, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        s = state(page, name)
        if s is not None and check(s):
            return s
        time.sleep(0.2)
    raise AssertionError(f"{name}: {state(page, name)}")


def type_into_slider(page, label: str, text: str) -> None:
    """The slider's number box (the input in the label's row), typed key by key, then Enter."""
    row = f"xpath=//label[text()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
    field = page.locator(row).locator("input").last
    field.select_text()
    page.keyboard.type(text, delay=40)
    page.keyboard.press("Enter")
    # A person's pause before the next control: viser sends a page's GUI messages through one 50 ms
    # throttle that keeps only the newest, so a click within 50 ms would replace the last keystroke.
    page.wait_for_timeout(120)


def test_route_animation_and_heights_are_per_tab(app, browser):
    # Small pages: where the UAV flies, software WebGL draws all the time (cost ~ pixels).
    contexts = [browser.new_context(viewport={"width": 1024, "height": 640}) for _ in range(2)]
    a, b = (c.new_page() for c in contexts)
    try:
        for page in (a, b):
            page.set_default_timeout(60_000)
            page.goto(app.url)
            page.wait_for_function(
                "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']"
            )
        shared = wait_state(a, "/uav/route", lambda s: s["maxZ"] is not None and s["maxZ"] > 0)
        tabs = sorted(app.tabs.tabs, key=lambda t: t.client.client_id)
        assert len(tabs) == 2
        # The scene draws the best route so far (what the comparison compares, and says so)
        assert app.view.route == "best"
        assert "best route so far" in app.panel.results.comparison.content
        # The presenter (page a) draws heights x6, flies the UAV 500x and adds the current route.
        a.get_by_role("tab", name="View").click()
        type_into_slider(a, "Height exaggeration ×", "6")
        type_into_slider(a, "UAV animation (× real speed)", "500")
        a.get_by_text("Fly the UAV along the route").first.click()
        a.get_by_label("Route drawn (this tab)").click()
        a.get_by_role("option", name="best + current route").click()
        own = wait_state(a, "/tab/live/uav/route", lambda s: s["visible"] and s["maxZ"] is not None)
        assert own["maxZ"] == pytest.approx(shared["maxZ"] * 2.0, rel=1e-3)  # 6 / 3
        wait_state(a, "/uav/route", lambda s: not s["visible"])
        wait_state(a, "/tab/current/route", lambda s: s["visible"])
        wait_state(a, "/tab/live/ground/scale_bar/label", lambda s: s["visible"])
        assert tabs[0].options.animation_speed == 500 and tabs[0].options.vertical_exaggeration == 6
        assert tabs[0].options.fly_uav
        # ... the audience's page (b) is untouched
        time.sleep(1.0)
        assert state(b, "/uav/route")["visible"] and state(b, "/tab/live/uav/route") is None
        assert state(b, "/uav/route")["maxZ"] == pytest.approx(shared["maxZ"], rel=1e-3)
        assert state(b, "/tab/current/route")["visible"] is False
        assert tabs[1].options == type(tabs[1].options)()
        assert app.view.vertical_exaggeration == 3.0 and app.view.animation_speed == 100.0
        # the presenter's own UAV flies along the best route (its own model, at its own speed)
        first = np.array(tabs[0].own_live.scene_view.uav.position, copy=True)
        time.sleep(1.0)
        assert not np.allclose(tabs[0].own_live.scene_view.uav.position, first)
        # Training starts: the presenter's own layer follows the best route as the shared layer does
        initial = app.scene.route_segments[0][:, :, :2].copy()

        def follows() -> bool:
            shared_xy = app.scene.route_segments[0][:, :, :2]
            own_xy = tabs[0].own_live.scene_view.route_segments[0][:, :, :2]
            return (
                (shared_xy.shape != initial.shape or not np.allclose(shared_xy, initial))
                and own_xy.shape == shared_xy.shape
                and np.allclose(own_xy, shared_xy, atol=1e-4)
            )

        app.start()
        deadline = time.monotonic() + 30
        while not follows() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert follows(), "the presenter's own route did not follow the new best route"
        # Restore view defaults: back to the shared layer
        a.get_by_role("button", name="Restore view defaults").click()
        wait_state(a, "/uav/route", lambda s: s["visible"])
        wait_state(a, "/tab/live/uav/route", lambda s: not s["visible"])
        wait_state(a, "/tab/current/route", lambda s: not s["visible"])

        # The shared UAV model waits at the route's start in every page, and is not moved (no redraws), until
        # a page flies it; then it flies in that page only, and stops again once no page flies it.
        def shared_uav_moves() -> bool:
            first = np.array(app.scene.uav.position, copy=True)
            time.sleep(1.0)
            return not np.allclose(app.scene.uav.position, first)

        wait_state(a, "/uav/parked", lambda s: s["visible"])
        assert state(a, "/uav/model")["visible"] is False and not tabs[0].options.fly_uav
        assert not shared_uav_moves()
        a.get_by_text("Fly the UAV along the route").first.click()
        wait_state(a, "/uav/model", lambda s: s["visible"])
        wait_state(a, "/uav/parked", lambda s: not s["visible"])
        assert shared_uav_moves()
        assert state(b, "/uav/model")["visible"] is False and state(b, "/uav/parked")["visible"]
        a.get_by_text("UAV model").first.click()
        wait_state(a, "/uav/model", lambda s: not s["visible"])
        wait_state(a, "/uav/parked", lambda s: not s["visible"])
        time.sleep(0.5)
        assert not shared_uav_moves()
        a.get_by_text("UAV model").first.click()
        wait_state(a, "/uav/model", lambda s: s["visible"])
        assert shared_uav_moves()
    finally:
        for c in contexts:
            c.close()
