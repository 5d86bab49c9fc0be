"""Presenter and audience in two browser contexts: only the page that typed the control token drives the run;
the other sees the run go on, its clicks and values are refused (logged) and its widgets spring back."""

from __future__ import annotations

import re
import time

import pytest

from core.model.params import GameParams
from core.model.scenario import paper_scenario
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import VIEWPORT

pytestmark = pytest.mark.browser
TOKEN = "presenter-42"


@pytest.fixture(scope="module")
def app():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(max(1, threads - 1))
    a = DashboardApp(
        DashboardConfig(
            port=0,
            show_uav=False,  # no UAV moves, no redraws: the browser's software WebGL costs a core
            scenario=paper_scenario(0),
            game=GameParams(nop_epochs=4000, rounds=5),
            autostart=False,
            baseline_time_limit_s=1.0,
            control_token=TOKEN,
        )
    )
    assert a.trainer.wait_ready(60)
    yield a
    a.close()
    torch.set_num_threads(threads)


def open_in_new_context(browser, url):
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(60_000)
    page.goto(url)
    page.wait_for_function(
        "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']"
    )
    return context, page


def epoch_in_page(page) -> int:
    text = page.locator("p", has_text="Epoch:").first.inner_text()
    return int(re.search(r"Epoch:\s*(\d+)", text).group(1))


def wait_until(condition, timeout=30.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def test_only_the_page_with_the_token_controls_the_run(app, browser):
    presenter_ctx, presenter = open_in_new_context(browser, app.url)
    audience_ctx, audience = open_in_new_context(browser, app.url)
    try:
        for page in (presenter, audience):
            page.get_by_text("This page watches").first.wait_for()
        # The audience presses Start: refused, logged, the game stays paused.
        audience.get_by_role("tab", name="Run", exact=True).click()
        audience.get_by_role("button", name="Start").click()
        assert wait_until(lambda: any(r.what == "'Start'" for r in app.access.refused), 10)
        audience.get_by_text("This page only watches").first.wait_for()
        time.sleep(1.0)
        assert app.latest.epoch == 0 and app.latest.paused

        # A wrong token does not unlock; the right one does, for the presenter's page only.
        # viser's text inputs are not tied to their label (for= names another id): find it next to the label
        row = "xpath=//label[text()='Control token']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
        field = presenter.locator(row).locator("textarea")
        field.click()
        presenter.keyboard.type("guess-0000")
        presenter.get_by_role("button", name="Unlock controls").click()
        presenter.get_by_text("Wrong token").first.wait_for()
        field.click()
        presenter.keyboard.type(TOKEN)  # and Enter, at once: the newest message carries the whole token
        presenter.keyboard.press("Enter")
        presenter.get_by_text("This page controls the run").first.wait_for()
        assert len(app.access.controllers) == 1

        presenter.get_by_role("tab", name="Run", exact=True).click()
        presenter.get_by_role("button", name="Start").click()
        assert wait_until(lambda: app.latest.epoch > 0 and not app.latest.paused)
        # The audience watches the run go on (its status follows) but its Pause is refused.
        audience.wait_for_function("() => /Epoch:\\s*[1-9]/.test(document.body.innerText)")
        refused = len(app.access.refused)
        audience.get_by_role("button", name="Pause").click()
        assert wait_until(lambda: len(app.access.refused) > refused, 10)
        seen = epoch_in_page(audience)
        assert wait_until(lambda: epoch_in_page(audience) > seen)
        assert not app.latest.paused

        # A value typed by the audience is refused and its field shows the value in force again.
        audience.get_by_role("tab", name="Learning").click()
        # The typed fields are one-line textareas (dashboard/panel/fields.py), next to their label.
        lr = audience.locator(
            "xpath=//label[normalize-space(.)='LR_NOP']/ancestor::div[.//textarea][1]//textarea"
        )
        before = lr.input_value()
        lr_now = app.trainer.game.nop.optimizer.param_groups[0]["lr"]
        lr.click()
        audience.keyboard.press("Control+A")
        audience.keyboard.type("0.5")
        audience.keyboard.press("Enter")
        audience.keyboard.press("Tab")
        assert wait_until(lambda: any("LR_NOP" in r.what for r in app.access.refused), 10)
        assert wait_until(lambda: lr.input_value() == before, 10), lr.input_value()
        time.sleep(0.5)
        assert app.trainer.game.nop.optimizer.param_groups[0]["lr"] == lr_now

        # The presenter's Pause works, and the audience sees it.
        presenter.get_by_role("button", name="Pause").click()
        audience.get_by_text("paused").first.wait_for()
        assert wait_until(lambda: app.latest.paused)
        refusals = [r for r in app.access.refused if r.what == "a wrong control token"]
        assert len(refusals) == 1
    finally:
        presenter_ctx.close()
        audience_ctx.close()
