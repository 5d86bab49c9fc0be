"""The status block in a real browser, as a person meets it: a route over the battery, steps/s while no
epoch runs, and a game that has finished (Pause and Resume say so, Play on trains past the budget).

The tests share one dashboard and one page and run in file order: the last one plays the game to its end.
"""

from __future__ import annotations

import re
import time

import pytest

from core.model.params import GameParams, UavParams
from dashboard.texts import format_length
from tests.helpers import dashboard_page, eventually, one_torch_thread, small_dashboard, type_into

pytestmark = pytest.mark.browser

GAME = GameParams(nop_epochs=64, rounds=2, chp_max_epochs=400, chp_patience=400)
"""A game that ends within a minute on a loaded machine: 2 rounds of 400 CHP and 32 NOP epochs."""

STATUS = """() => {
  const p = [...document.querySelectorAll('p')].find((e) => e.innerText.startsWith('State:'));
  return p ? p.parentElement.innerText : null;
}"""


@pytest.fixture(scope="module")
def app():
    with one_torch_thread(), small_dashboard(game=GAME, training_nice=10) as a:
        yield a


@pytest.fixture(scope="module")
def page(app, browser):
    with dashboard_page(browser, app.url) as p:
        p.set_default_timeout(60_000)
        yield p


def status(page) -> str:
    return page.evaluate(STATUS) or ""


def status_says(page, pattern: str, timeout: float = 60.0) -> re.Match:
    """Wait until the status block matches ``pattern`` (a regular expression); return the match."""
    deadline = time.monotonic() + timeout
    while True:
        text = status(page)
        found = re.search(pattern, text)
        if found:
            return found
        assert time.monotonic() < deadline, f"the status never matched {pattern!r}; it reads:\n{text}"
        time.sleep(0.1)


def click(page, name: str) -> None:
    page.get_by_role("button", name=name, exact=True).click()


def open_tab(page, name: str) -> None:
    page.get_by_role("tab", name=name, exact=True).click()


def test_a_route_over_the_battery_is_flagged_in_the_status(app, page):
    """A 30 Wh battery: the best route needs sorties that exceed the usable battery. The status says how
    far the UAV flies over all sorties, in how many, and how many of them exceed the battery."""
    open_tab(page, "UAV")
    type_into(page, "Battery (Wh)", "30")
    eventually(lambda: app.latest.uav.battery_wh == 30.0, timeout=30)
    plan = app.latest.best_sorties
    n = len(plan.sorties)
    over = sum(s.energy_j > plan.usable_energy_j for s in plan.sorties)
    assert n > 1 and over > 0  # the case: one battery does not suffice, some sinks are out of reach
    flown = format_length(sum(s.length_m for s in plan.sorties))
    status_says(page, rf"\({n} sorties, {re.escape(flown)} flown\)")
    status_says(page, rf"{over} of {n} sorties exceed the usable battery")
    page.screenshot(path="/tmp/status-over-battery.png")
    type_into(page, "Battery (Wh)", f"{UavParams().battery_wh:g}")  # back to note 3's battery
    eventually(lambda: app.latest.uav.battery_wh == UavParams().battery_wh, timeout=30)
    plan = app.latest.best_sorties
    assert all(s.energy_j <= plan.usable_energy_j for s in plan.sorties)
    flown = format_length(sum(s.length_m for s in plan.sorties))
    text = status_says(page, rf"\({len(plan.sorties)} sorties, {re.escape(flown)} flown\)").string
    assert "exceed" not in text, text
    open_tab(page, "Run")


def test_steps_per_second_is_a_dash_while_no_epoch_runs(app, page):
    """Before Start and while paused no epoch runs: steps/s reads "–", not the last rate measured."""
    status_says(page, r"State: ■ ready")
    assert re.search(r"Steps/s: – \(not started\)", status(page)), status(page)
    click(page, "Start")
    status_says(page, r"Steps/s: [1-9][\d,]*")  # training: a rate
    click(page, "Pause")
    status_says(page, r"State: ❚❚ paused\b")
    text = status(page)
    assert re.search(r"Steps/s: – \(paused\)", text), text
    page.screenshot(path="/tmp/status-paused.png")
    click(page, "Resume")
    status_says(page, r"Steps/s: [1-9][\d,]*")


def test_a_finished_game_says_so_and_plays_on_past_its_budget(app, page):
    """The game spends its budget: the status says "finished – Reset or play on"; Pause and Resume each
    answer in one line instead of doing nothing; Play on trains one more game round (the NOP's share of
    epochs per round) and the game ends again at the larger budget, its learners and best route kept."""
    status_says(page, r"State: ✔ finished – Reset or play on", timeout=240)
    text = status(page)
    assert re.search(r"Steps/s: – \(finished\)", text), text
    snap = app.latest
    assert snap.done and snap.nop_epochs == GAME.nop_epochs
    page.screenshot(path="/tmp/status-finished.png")
    click(page, "Pause")
    page.get_by_text("The game has finished: there is nothing to pause.").first.wait_for()
    click(page, "Resume")
    page.get_by_text("The game has finished: there is nothing to resume.").first.wait_for()
    best_before, epochs_before = snap.best_energy_j, snap.epoch
    nop_before = app.trainer.game.nop
    click(page, "Play on one more round")
    share = GAME.nop_epochs // GAME.rounds
    budget = GAME.nop_epochs + share
    status_says(page, rf"NOP \d+ / {budget}\)", timeout=30)
    status_says(page, r"State: ✔ finished – Reset or play on", timeout=240)
    status_says(page, rf"NOP {budget} / {budget}\)")
    snap = app.latest
    assert snap.done and snap.nop_epochs == budget and snap.round == GAME.rounds  # one more round
    assert snap.epoch > epochs_before and snap.best_energy_j <= best_before
    assert app.trainer.game.nop is nop_before  # the same learner trained on
    page.screenshot(path="/tmp/status-played-on.png")
