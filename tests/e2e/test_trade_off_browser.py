"""The Limbic vs central tab's radio range and sensor weight, typed in a real browser key by key."""

from __future__ import annotations

import math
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
    # the game had not started: nothing to discard, so no question; the line says what really happened
    says(page, lambda: app.panel.results.trade_off.message.content, "a new game is ready: press Start")
    page.get_by_text("ready: press Start").first.wait_for()
    says(page, lambda: app.panel.results.ledger.content, f"radio range {r:g} m", timeout=30)
    if os.environ.get("TRADE_OFF_SCREENSHOT"):
        page.screenshot(path=os.environ["TRADE_OFF_SCREENSHOT"])


def test_a_range_no_cluster_can_meet_is_refused_in_the_page(app, page):
    game, in_force = app.trainer.game, app.settings.game.radio_range_m
    scenario = app.settings.scenario
    need = sink_candidates(scenario, None).reach_m
    smallest = max(math.ceil(need[m].min()) for m in scenario.members)
    type_into(page, RANGE, "10")
    says(page, lambda: app.panel.results.trade_off.message.content, "Radio range 10 m leaves")
    says(
        page,
        lambda: app.panel.results.trade_off.message.content,
        f"the smallest range that gives every cluster a candidate is {smallest} m",
    )
    time.sleep(0.3)
    assert app.trainer.game is game and app.settings.game.radio_range_m == in_force
    shows(page, RANGE, f"{in_force:g}")


def test_a_typed_sensor_weight_reaches_the_running_game(app, page):
    game = app.trainer.game
    type_into(page, WEIGHT, "2.5e-1")
    eventually(lambda: app.latest.params.sensor_weight == 0.25, timeout=30)
    assert app.trainer.game is game  # the same game, re-priced
    says(page, lambda: app.panel.results.ledger.content, "sensor weight W = 0.25", timeout=30)


def test_a_new_range_asks_before_it_discards_a_played_game(app, page):
    """On a finished game the first Enter only asks (nothing changes); Enter again applies it and the line
    says the new game waits for Start. On a game in progress Confirm applies it and the game trains on."""
    message = lambda: app.panel.results.trade_off.message.content  # noqa: E731
    page.get_by_role("tab", name="Run", exact=True).click()
    page.get_by_role("button", name="Start").click()
    eventually(lambda: app.latest.done, timeout=400)
    page.get_by_text("finished").first.wait_for()
    game, in_force, snap = app.trainer.game, app.settings.game.radio_range_m, app.latest
    type_into(page, RANGE, "0")
    says(page, message, "No radio range starts a new game and discards the finished result")
    page.get_by_text("Confirm first").first.wait_for()  # a notification on top, the line may be scrolled off
    confirm = page.get_by_role("button", name="Confirm: new game with this radio range")
    confirm.wait_for()
    time.sleep(1.0)
    assert app.trainer.game is game and app.latest.done and app.latest.epoch == snap.epoch  # nothing changed
    assert app.settings.game.radio_range_m == in_force
    shows(page, RANGE, "0")  # the draft waits in the field
    page.keyboard.press("Enter")  # again: applied
    eventually(lambda: app.trainer.game is not game and app.latest.params.radio_range_m is None, timeout=60)
    says(
        page, message, "No radio range: 40 of 40 nodes are sink candidates; a new game is ready: press Start"
    )
    page.get_by_text("ready: press Start").first.wait_for()
    confirm.wait_for(state="hidden")
    page.get_by_text("Confirm first").first.wait_for(state="hidden")  # the question is answered
    if os.environ.get("TRADE_OFF_SCREENSHOT"):
        page.screenshot(path=os.environ["TRADE_OFF_SCREENSHOT"].replace(".png", "-applied.png"))

    # a game in progress: the question names it; Confirm applies, and the new game trains as this one did
    page.get_by_role("button", name="Start").click()
    eventually(lambda: app.latest.epoch > 0 and not app.latest.paused, timeout=60)
    game = app.trainer.game
    scenario = app.settings.scenario
    r = float(max(math.ceil(sink_candidates(scenario, None).reach_m[m].min()) for m in scenario.members) + 5)
    type_into(page, RANGE, f"{r:g}")
    says(page, message, f"Radio range {r:g} m starts a new game and discards the game in progress (epoch")
    if os.environ.get("TRADE_OFF_SCREENSHOT"):
        page.screenshot(path=os.environ["TRADE_OFF_SCREENSHOT"].replace(".png", "-asked.png"))
    assert app.trainer.game is game and app.settings.game.radio_range_m is None
    confirm.click()
    eventually(lambda: app.trainer.game is not game and app.latest.params.radio_range_m == r, timeout=60)
    says(page, message, "a new game started and trains")
    eventually(lambda: app.latest.epoch > 0 and not app.latest.paused, timeout=60)
    confirm.wait_for(state="hidden")
    app.pause()
