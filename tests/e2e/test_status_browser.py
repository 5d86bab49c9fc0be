"""The status block in a real browser, as a person meets it: a route over the battery and steps/s while
no epoch runs.

The tests share one dashboard and one page and run in file order.
"""

from __future__ import annotations

import re
import time

import pytest

from core.model.params import GameParams, UavParams
from dashboard.app import DashboardApp, DashboardConfig
from dashboard.texts import format_length
from tests.helpers import dashboard_page, eventually, small_scenario, type_into

pytestmark = pytest.mark.browser

GAME = GameParams(nop_epochs=64, rounds=2, chp_max_epochs=400, chp_patience=400)
"""A game that ends within a minute on a loaded machine: 2 rounds of 400 CHP and 32 NOP epochs."""

STATUS = """() => {
  const p = [...document.querySelectorAll('p')].find((e) => e.innerText.startsWith('State:'));
  return p ? p.parentElement.innerText : null;
}"""


@pytest.fixture(scope="module")
def app():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the browser's software WebGL needs the other core
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=small_scenario(),
            game=GAME,
            autostart=False,
            baseline_time_limit_s=0.5,
            uav_hz=4.0,
            show_uav=False,
            training_nice=10,
        )
    )
    try:
        assert a.trainer.wait_ready(60)
        yield a
    finally:
        a.close()
        torch.set_num_threads(threads)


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

