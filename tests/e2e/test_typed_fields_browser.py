"""Typed fields in a real browser, as a person types: key by key, then Enter or Tab.

Each case asserts the value in force on the server (the settings Reset keeps and the running game's
parameters) and what the page shows. Keys are typed with ``PERSON_DELAY_MS`` between them (a fast typist);
``test_fast_typing_then_enter_applies_exactly_what_was_typed`` types with no delay at all.
"""

from __future__ import annotations

import time

import pytest

from core.game.events import SetLearningRate, SetUavParams
from tests.helpers import (
    dashboard_page,
    eventually,
    field,
    says,
    shows,
    small_dashboard,
    type_into,
)

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def app():
    with small_dashboard() as a:
        yield a


@pytest.fixture(scope="module")
def page(app, browser):
    with dashboard_page(browser, app.url) as p:
        yield p


@pytest.fixture
def posted(app):
    """Every command the panel posts during the test."""
    commands = []
    original = app.post
    app.post = lambda command: commands.append(command) or original(command)
    yield commands
    app.post = original


def open_tab(page, name: str) -> None:
    page.get_by_role("tab", name=name, exact=True).click()


def nop_lr(app) -> float:
    return app.trainer.game.nop.optimizer.param_groups[0]["lr"]


def chp_lr(app) -> float:
    return app.trainer.game.chp.optimizer.param_groups[0]["lr"]


def uav_posts(posted) -> list:
    return [c.uav for c in posted if isinstance(c, SetUavParams)]


def test_d1_typing_30_applies_30_once_and_nothing_before_enter(app, page, posted):
    open_tab(page, "UAV")
    type_into(page, "Speed v_UAV (m/s)", "15", then=None)
    time.sleep(0.5)
    assert app.settings.uav.speed_mps == 10.0 and uav_posts(posted) == []
    page.get_by_text("typed, not applied yet").first.wait_for()
    page.keyboard.press("Enter")
    eventually(lambda: app.trainer.game.uav.speed_mps == 15.0)
    assert [u.speed_mps for u in uav_posts(posted)] == [15.0]
    says(page, lambda: app.panel.uav.message.content, "Speed v_UAV (m/s) = 15 applied")
    type_into(page, "Speed v_UAV (m/s)", "10")
    eventually(lambda: app.settings.uav.speed_mps == 10.0)


def test_d1_a_valid_learning_rate_is_applied_without_a_refusal(app, page, posted):
    open_tab(page, "Learning")
    type_into(page, "LR_NOP", "0.004")
    eventually(lambda: nop_lr(app) == 0.004)
    assert [c.value for c in posted if isinstance(c, SetLearningRate)] == [0.004]
    page.get_by_text("LR_NOP = 0.004 applied").first.wait_for()
    assert page.get_by_text("Not applied").count() == 0


def test_d1_a_refused_height_leaves_h_as_it_was(app, page):
    open_tab(page, "UAV")
    h = app.settings.scenario.flight_height_m
    type_into(page, "Flight height h (m)", "20000")
    says(
        page,
        lambda: app.panel.uav.message.content,
        "Flight height h (m) must be a number in [0, 10000], got 20000",
    )
    shows(page, "Flight height h (m)", f"{h:g}")
    time.sleep(0.3)
    assert app.settings.scenario.flight_height_m == h and app.trainer.game.scenario.flight_height_m == h


@pytest.mark.parametrize(
    ("label", "typed"),
    [("LR_NOP", "10"), ("LR_NOP", "0"), ("LR_NOP", "-1"), ("ε decay (growth) NOP", "10"), ("γ NOP", "10")],
)
def test_d2_a_refusal_then_tab_applies_nothing(app, page, posted, label, typed):
    open_tab(page, "Learning")
    before = (nop_lr(app), app.latest.epsilon_growth_nop, app.settings.nop)
    shown = field(page, label).input_value()
    type_into(page, label, typed)
    page.get_by_text(f"{label} must be").first.wait_for()
    shows(page, label, shown)
    page.keyboard.press("Tab")
    time.sleep(0.5)
    assert posted == []
    assert (nop_lr(app), app.latest.epsilon_growth_nop, app.settings.nop) == before
    assert field(page, label).input_value() == shown


def test_d3_scientific_notation_is_taken_as_typed(app, page):
    open_tab(page, "Learning")
    type_into(page, "LR_NOP", "4e-5")
    eventually(lambda: nop_lr(app) == 4e-5)
    type_into(page, "LR_CHP", "4e-5")
    eventually(lambda: chp_lr(app) == 4e-5)
    assert app.settings.chp.learning_rate == 4e-5 and app.settings.nop.learning_rate == 4e-5
    page.get_by_text("LR_CHP = 0.00004 applied").first.wait_for()
    type_into(page, "LR_CHP", "0.001")
    eventually(lambda: chp_lr(app) == 0.001)


def test_d4_uav_fields_are_judged_one_by_one(app, page):
    open_tab(page, "UAV")
    type_into(page, "Mass m (kg)", "-1")
    says(page, lambda: app.panel.uav.message.content, "Mass m (kg) must be a finite number > 0, got -1")
    shows(page, "Mass m (kg)", "2")
    type_into(page, "Speed v_UAV (m/s)", "12")
    eventually(lambda: app.trainer.game.uav.speed_mps == 12.0)
    says(page, lambda: app.panel.uav.message.content, "Speed v_UAV (m/s) = 12 applied")
    assert app.settings.uav.mass_kg == 2.0
    type_into(page, "Mass m (kg)", "abc")
    says(page, lambda: app.panel.uav.message.content, "Mass m (kg) must be a number, got 'abc'")
    shows(page, "Mass m (kg)", "2")
    type_into(page, "Mass m (kg)", "2.5")
    eventually(lambda: app.trainer.game.uav.mass_kg == 2.5)
    assert app.trainer.game.uav.speed_mps == 12.0  # fixing the mass applied only the mass
    type_into(page, "Mass m (kg)", "2")
    type_into(page, "Speed v_UAV (m/s)", "10")
    eventually(lambda: app.trainer.game.uav.speed_mps == 10.0 and app.trainer.game.uav.mass_kg == 2.0)


def test_d5_propellers_are_an_integer_or_refused(app, page, posted):
    open_tab(page, "UAV")
    type_into(page, "Propellers n_p", "2.5")
    says(page, lambda: app.panel.uav.message.content, "Propellers n_p must be an integer, got '2.5'")
    shows(page, "Propellers n_p", "4")
    time.sleep(0.3)
    assert app.trainer.game.uav.num_propellers == 4 and uav_posts(posted) == []


def test_tab_away_keeps_the_draft_visible_as_not_applied_until_apply(app, page):
    open_tab(page, "UAV")
    type_into(page, "Speed v_UAV (m/s)", "16", then="Tab")
    time.sleep(0.5)
    assert app.settings.uav.speed_mps == 10.0
    page.get_by_text("typed, not applied yet: Speed v_UAV (m/s) = 16").first.wait_for()
    page.get_by_role("button", name="Apply typed values").first.click()
    eventually(lambda: app.trainer.game.uav.speed_mps == 16.0)
    type_into(page, "Speed v_UAV (m/s)", "10")
    eventually(lambda: app.trainer.game.uav.speed_mps == 10.0)


def test_d13_the_lr_slider_spans_the_fields_range(app, page):
    agent = app.panel.learning.agents["NOP"]
    assert (agent.lr_slider.min, agent.lr_slider.max) == (-6.0, 0.0)
    open_tab(page, "Learning")
    type_into(page, "LR_NOP", "0.5")
    eventually(lambda: nop_lr(app) == 0.5)
    assert agent.lr_slider.value == pytest.approx(-0.3, abs=0.006)
    type_into(page, "LR_NOP", "0.01")
    eventually(lambda: nop_lr(app) == 0.01)


def test_fast_typing_then_enter_applies_exactly_what_was_typed(app, page):
    """No delay between keys nor before Enter (faster than any person, and what a busy page does with
    queued keys): Enter travels in the same message as the text, so 15 applies, never 1."""
    open_tab(page, "UAV")
    label = "Speed v_UAV (m/s)"
    for text in ("15", "10", "17.5", "10"):
        type_into(page, label, text, delay=0, pause=0)
        eventually(lambda t=text: app.settings.uav.speed_mps == float(t))
        shows(page, label, text)
