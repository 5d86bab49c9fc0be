"""The Replay tab in a real browser: live, its slider shows the live epoch the text names; replaying, the
tab's energy chart marks the epoch replayed (a vertical line), in that browser tab only."""

from __future__ import annotations

import re
import time

import pytest

from core.model.params import GameParams
from tests.helpers import VIEWPORT, eventually, one_torch_thread, small_dashboard

pytestmark = pytest.mark.browser

ROW = "xpath=//label[text()='Epoch']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
"""The Replay slider's row: the slider (role slider) and its number box."""

MARKS = """() => {
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
    (g) => g.layout && g.layout.title && g.layout.title.text.startsWith('Energy per epoch'));
  if (!gd || !gd._fullLayout) return null;
  return (gd._fullLayout.shapes || []).filter((s) => s.name === 'replayed epoch').map((s) => [s.x0, s.x1]);
}"""


@pytest.fixture(scope="module")
def app():
    game = GameParams(nop_epochs=100_000, rounds=20)
    with one_torch_thread(), small_dashboard(game=game, chart_hz=2.0, training_nice=10) as a:
        yield a


@pytest.fixture(scope="module")
def pages(app, browser):
    contexts = []
    for _ in range(2):
        context = browser.new_context(viewport=VIEWPORT)
        page = context.new_page()
        page.set_default_timeout(90_000)
        page.goto(app.url)
        page.get_by_role("tab", name="UAV").wait_for()
        contexts.append(context)
    eventually(lambda: len(app.tabs.tabs) == 2, timeout=60)
    yield [c.pages[0] for c in contexts]
    for context in contexts:
        context.close()


def slider(page) -> tuple[int, str]:
    """(the slider's value, the text in its number box) as the page shows them."""
    row = page.locator(ROW)
    return int(row.get_by_role("slider").get_attribute("aria-valuenow")), row.locator(
        "input"
    ).last.input_value()


def shows_epoch(page, epoch: int, timeout: float = 30.0) -> None:
    eventually(lambda: slider(page) == (epoch, str(epoch)), timeout=timeout)


def test_the_slider_shows_the_live_epoch_and_the_chart_marks_the_replayed_one(app, pages):
    a, b = pages
    a.get_by_role("button", name="Start", exact=True).click()
    eventually(lambda: app.latest.epoch >= 60, timeout=120)
    a.get_by_role("button", name="Pause", exact=True).click()
    eventually(lambda: app.latest.paused, timeout=30)
    live = app.latest.epoch
    for page in (a, b):
        page.get_by_role("tab", name="Replay", exact=True).click()
        page.get_by_text(f"Live (epoch {live})").first.wait_for()
        shows_epoch(page, live)  # the slider shows what the text says (it showed 0)
    assert a.evaluate(MARKS) == []  # live: nothing marked
    # The person clicks a quarter of the way along the slider's track: the tab replays that epoch.
    box = a.locator(ROW).locator(".mantine-Slider-track").bounding_box()
    a.mouse.click(box["x"] + 0.25 * box["width"], box["y"] + box["height"] / 2)
    text = a.get_by_text(re.compile(rf"Replay: epoch \d+ of {live}")).first
    text.wait_for()
    replayed = int(re.search(r"epoch (\d+) of", text.inner_text()).group(1))
    assert 0 < replayed < live
    shows_epoch(a, replayed)
    a.wait_for_function(f"() => {{ const m = ({MARKS})(); return m && m.length === 1; }}", timeout=30_000)
    assert a.evaluate(MARKS) == [[replayed, replayed]]  # a vertical line at the epoch replayed
    time.sleep(1.0)
    assert b.evaluate(MARKS) == [] and slider(b) == (live, str(live))  # the other tab stays live
    a.screenshot(path="/tmp/replay-marked.png")
    a.get_by_role("button", name="Live", exact=True).click()
    shows_epoch(a, live)
    a.wait_for_function(f"() => {{ const m = ({MARKS})(); return m && m.length === 0; }}", timeout=30_000)
    # Training again: the live slider follows the game.
    a.get_by_role("tab", name="Run", exact=True).click()
    a.get_by_role("button", name="Resume", exact=True).click()
    eventually(lambda: slider(a)[0] > live + 5, timeout=60)
