"""The View tab's "Colour candidate sinks by the CHP's preference" in a real browser: the page that ticks it
gets its own point cloud, one colour per sink candidate (the CHP's Q-values scaled within each cluster),
the colours move as the CHP trains, the legend explains the scale, and another page sees none of it."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

from core.model.params import GameParams
from dashboard.preference import preference_colors
from dashboard.scene_paths import CHP_PREFERENCE
from tests.helpers import dashboard_page, eventually, one_torch_thread, small_dashboard

pytestmark = [pytest.mark.browser, pytest.mark.slow]

LABEL = "Colour candidate sinks by the CHP's preference"
CLOUD = """(name) => {
  const node = window.__viserSceneTree.getState()[name];
  if (!node) return null;
  const props = node.message && node.message.props;
  return {
    visible: node.visibility === undefined ? true : node.visibility,
    points: props && props.points ? props.points.length / 3 : 0,
    colors: props && props.colors ? Array.from(props.colors) : [],
  };
}"""


def cloud(page):
    return page.evaluate(CLOUD, CHP_PREFERENCE)


def keep(path, tmp_path) -> None:
    """A copy of a screenshot under $PREFERENCE_SHOTS, when set, to look at."""
    where = os.environ.get("PREFERENCE_SHOTS")
    if where:
        os.makedirs(where, exist_ok=True)
        shutil.copy(tmp_path / path, where)


def test_the_ticking_tab_colours_every_candidate_and_the_colours_follow_training(browser, tmp_path):
    game = GameParams(nop_epochs=100_000, rounds=20)
    with one_torch_thread(), small_dashboard(game=game) as app:
        n = app.trainer.latest.scenario.num_sensors
        with dashboard_page(browser, app.url) as a, dashboard_page(browser, app.url) as b:
            a.get_by_role("tab", name="View").click()
            a.get_by_text(LABEL).first.click()
            eventually(lambda: (c := cloud(a)) is not None and c["visible"] and len(c["colors"]) == 3 * n, 30)
            first = cloud(a)
            assert first["points"] == n  # no radio range: every sensor is a candidate, one point each
            colours = np.array(first["colors"]).reshape(-1, 3)
            assert len({tuple(c) for c in colours}) > n // 2  # a colour of its own for (nearly) each
            # ... the colours of the game's own Q-values, scaled within each cluster
            snap = app.trainer.latest
            _, expected = preference_colors(snap.scenario, snap.chp_preferences)
            np.testing.assert_array_equal(colours, expected)
            a.get_by_text("G-F Dueling's CHP (Dueling Q-network)").first.wait_for(timeout=20_000)
            a.get_by_text("CHP's preference in its cluster, low → high").first.wait_for(timeout=20_000)
            a.screenshot(path=str(tmp_path / "preference-before-1440.png"))
            keep("preference-before-1440.png", tmp_path)
            # Training moves them
            a.get_by_role("tab", name="Run", exact=True).click()
            a.get_by_role("button", name="Start", exact=True).click()
            eventually(lambda: app.trainer.game.chp.learn_steps > 5, 90)
            eventually(lambda: cloud(a)["colors"] != first["colors"], 30)
            a.screenshot(path=str(tmp_path / "preference-training-1440.png"))
            keep("preference-training-1440.png", tmp_path)
            # The other page has no such node, no legend line and no note
            assert cloud(b) is None
            assert b.get_by_text("CHP's preference in its cluster").count() == 0
            assert app.trainer.game.report_preferences
            # Unticked: hidden again, and the trainer is no longer asked for the Q-values
            a.get_by_role("tab", name="View").click()
            a.get_by_text(LABEL).first.click()
            eventually(lambda: cloud(a)["visible"] is False, 20)
            eventually(lambda: not app.trainer.game.report_preferences, 20)
            eventually(lambda: app.trainer.latest.chp_preferences is None, 20)
        with dashboard_page(browser, app.url, size=(1280, 720)) as small:
            small.get_by_role("tab", name="View").click()
            small.get_by_text(LABEL).first.click()
            eventually(lambda: (c := cloud(small)) is not None and c["visible"], 30)
            small.get_by_text("CHP's preference in its cluster, low → high").first.wait_for(timeout=20_000)
            small.screenshot(path=str(tmp_path / "preference-1280.png"))
            keep("preference-1280.png", tmp_path)
