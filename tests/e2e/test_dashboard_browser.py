"""End to end: the real dashboard in headless Chromium, read through viser's exposed scene tree."""

from __future__ import annotations

import contextlib
import re
import shutil
import time

import pytest

from core.model.params import GameParams
from core.model.scenario import paper_scenario
from dashboard.app import DashboardApp, DashboardConfig

pytestmark = pytest.mark.browser

NODES = (
    "/ground/grid",
    "/wsn/sensors",
    "/wsn/central",
    "/wsn/sinks",
    "/wsn/hulls",
    "/wsn/base",
    "/uav/route",
    "/uav/drops",
    "/uav/model",
    "/baseline/route",
)

# A fingerprint of a node's point array (typed arrays hashed byte by byte), or null while it is missing.
POINTS_HASH = """(name) => {
  const tree = window.__viserSceneTree;
  const node = tree && tree.getState()[name];
  const p = node && node.message && node.message.props && node.message.props.points;
  if (!p) return null;
  const bytes = p.buffer ? new Uint8Array(p.buffer, p.byteOffset, p.byteLength)
                         : new TextEncoder().encode(JSON.stringify(p));
  let h = 0;
  for (let i = 0; i < bytes.length; i++) h = (h * 31 + bytes[i]) >>> 0;
  return `${bytes.length}:${h}`;
}"""

# True once a node's points are not all zero (the route's node starts as zero-length segments).
POINTS_DRAWN = """(name) => {
  const node = window.__viserSceneTree && window.__viserSceneTree.getState()[name];
  const p = node && node.message && node.message.props && node.message.props.points;
  if (!p || !p.buffer) return false;
  const f = new Float32Array(p.buffer, p.byteOffset, p.byteLength / 4);
  return f.some((v) => v !== 0);
}"""


@pytest.fixture(scope="module")
def app():
    # As run_dashboard.py does: leave a core to the browser, whose software WebGL needs one (two torch
    # threads spinning against a busy browser slow training down many times over).
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(max(1, threads - 1))
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=paper_scenario(0),
            game=GameParams(nop_epochs=4000, rounds=5),
            autostart=False,
            baseline_time_limit_s=1.0,
        )
    )
    assert a.trainer.wait_ready(60)
    yield a
    a.close()
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def page(app, browser):
    """One page for the tests of this module (in file order): loading viser and plotly takes seconds."""
    p = browser.new_page(viewport={"width": 1600, "height": 900})
    p.set_default_timeout(60_000)
    p.goto(app.url)
    yield p
    p.close()


def connected(page) -> None:
    page.wait_for_function(
        "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']"
    )


def node_names(page) -> set[str]:
    return set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))


def epoch_in_page(page) -> int:
    text = page.locator("p", has_text="Epoch:").first.inner_text()
    return int(re.search(r"Epoch:\s*(\d+)", text).group(1))


def close_notifications(page) -> None:
    for button in page.locator(".mantine-Notification-closeButton").all():
        with contextlib.suppress(Exception):
            button.click(timeout=2000)


def test_scene_nodes_exist_and_the_route_changes_while_training(app, page, tmp_path):
    connected(page)
    assert set(NODES) <= node_names(page)
    assert page.evaluate(POINTS_HASH, "/wsn/sensors") is not None
    page.wait_for_function(f"() => ({POINTS_DRAWN})('/uav/route')")  # the first route, not the empty node
    before = page.evaluate(POINTS_HASH, "/uav/route")
    page.get_by_role("button", name="Start").click()
    page.wait_for_function(f"(before) => ({POINTS_HASH})('/uav/route') !== before", arg=before)
    assert app.latest.epoch > 0 and not app.latest.paused
    # Let the baseline, the charts and a few NOP epochs arrive (a calmer route), then keep a picture of it.
    page.wait_for_function("() => document.body.innerText.includes('Energy saving of the game')")
    deadline = time.monotonic() + 25
    while app.latest.nop_epochs < 30 and time.monotonic() < deadline:
        time.sleep(0.5)
    time.sleep(1.5)
    close_notifications(page)
    time.sleep(0.5)
    shot = tmp_path / "dashboard.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 50_000
    shutil.copyfile(shot, "/tmp/dashboard_screenshot.png")


def test_clicking_pause_stops_the_epoch_counter(app, page):
    connected(page)
    page.get_by_role("tab", name="Run", exact=True).click()
    if app.latest.paused or app.latest.epoch == 0:
        page.get_by_role("button", name="Start").click()
    page.wait_for_function("() => /Epoch:\\s*\\d+/.test(document.body.innerText)")
    first = epoch_in_page(page)
    deadline = time.monotonic() + 30
    while epoch_in_page(page) == first and time.monotonic() < deadline:
        time.sleep(0.2)
    assert epoch_in_page(page) > first, "the epoch counter should move while training"
    page.get_by_role("button", name="Pause").click()
    page.get_by_text("paused").first.wait_for()
    time.sleep(1.0)
    stopped = epoch_in_page(page)
    time.sleep(1.5)
    assert epoch_in_page(page) == stopped
    assert app.latest.paused and app.latest.epoch == stopped


def test_a_new_tab_gets_the_whole_scene_and_shares_the_controls(app, page, new_page):
    first = page
    connected(first)
    first.get_by_role("tab", name="Run", exact=True).click()
    second = new_page(app.url)
    connected(second)
    assert node_names(second) >= set(NODES)
    for name in ("/wsn/sensors", "/uav/route", "/wsn/sinks"):
        first.wait_for_function(
            f"(h) => ({POINTS_HASH})('{name}') === h", arg=second.evaluate(POINTS_HASH, name)
        )
    # A click in one tab drives the one game both tabs see.
    second.get_by_role("button", name="Resume").click()
    first.wait_for_function("() => document.body.innerText.includes('training')")
    first.get_by_role("button", name="Pause").click()
    second.get_by_text("paused").first.wait_for()


def test_nothing_offers_to_share(app, page):
    """Neither viser's share-URL button nor plotly's "Share chart" (an upload to Chart Studio) is there."""
    connected(page)
    page.get_by_text("Energy per epoch (E_total, kJ)").first.wait_for()
    assert page.get_by_role("button", name=re.compile("share", re.IGNORECASE)).count() == 0
    assert app.server.share_refused == 0


def test_typing_a_learning_rate_in_the_browser_reaches_the_optimizer(app, page):
    connected(page)
    page.get_by_role("tab", name="Learning").click()
    field = page.locator(
        "xpath=//label[normalize-space(.)='LR_NOP']/ancestor::div[.//textarea][1]//textarea"
    ).first
    field.click()
    page.keyboard.press("Control+A")
    page.keyboard.type("0.0004", delay=80)
    page.wait_for_timeout(80)
    page.keyboard.press("Enter")
    deadline = time.monotonic() + 30
    while app.trainer.game.nop.optimizer.param_groups[0]["lr"] != 0.0004 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert app.trainer.game.nop.optimizer.param_groups[0]["lr"] == 0.0004
    page.get_by_text("LR_NOP = 0.0004 applied").first.wait_for()
