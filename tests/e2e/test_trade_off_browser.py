"""The Limbic vs central tab's radio range and sensor weight, typed in a real browser key by key."""

from __future__ import annotations

import os
import time

import pytest

from core.model.radio import sink_candidates
from tests.helpers import dashboard_page, eventually, says, shows, small_dashboard, type_into

pytestmark = pytest.mark.browser
RANGE, WEIGHT = "Radio range (m, 0 = none)", "Sensor weight W"


@pytest.fixture(scope="module")
def app():
    with small_dashboard() as a:
        yield a


@pytest.fixture(scope="module")
def page(app, browser):
    with dashboard_page(browser, app.url) as p:
        yield p


def test_a_typed_radio_range_starts_a_new_game_held_to_it(app, page):
    scenario = app.settings.scenario
    need = sink_candidates(scenario, None).reach_m
    r = float(int(max(need[m].min() for m in scenario.members)) + 5)
    mask = sink_candidates(scenario, r).mask
    assert not mask.all()
    before = app.trainer.game
    type_into(page, RANGE, f"{r:g}")
    eventually(lambda: app.latest.params.radio_range_m == r, timeout=30)
    assert app.trainer.game is not before and mask[app.latest.heads].all()
    says(page, lambda: app.panel.results.trade_off.message.content, "a new game started")
    says(page, lambda: app.panel.results.ledger.content, f"radio range {r:g} m", timeout=30)
    if os.environ.get("TRADE_OFF_SCREENSHOT"):
        page.screenshot(path=os.environ["TRADE_OFF_SCREENSHOT"])


def test_a_range_no_cluster_can_meet_is_refused_in_the_page(app, page):
    game, in_force = app.trainer.game, app.settings.game.radio_range_m
    type_into(page, RANGE, "10")
    says(page, lambda: app.panel.results.trade_off.message.content, "Radio range 10 m leaves")
    time.sleep(0.3)
    assert app.trainer.game is game and app.settings.game.radio_range_m == in_force
    shows(page, RANGE, f"{in_force:g}")


def test_a_typed_sensor_weight_reaches_the_running_game(app, page):
    game = app.trainer.game
    type_into(page, WEIGHT, "2.5e-1")
    eventually(lambda: app.latest.params.sensor_weight == 0.25, timeout=30)
    assert app.trainer.game is game  # the same game, re-priced
    says(page, lambda: app.panel.results.ledger.content, "sensor weight W = 0.25", timeout=30)
