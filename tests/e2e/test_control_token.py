"""Presenter and audience in two browser contexts: only the page that typed the control token drives the run;
the other sees the run go on, its clicks and values are refused (logged) and its widgets spring back."""

from __future__ import annotations

import re
import time

import pytest

from core.model.params import GameParams
from core.model.scenario import paper_scenario
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import VIEWPORT, type_into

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


SHARED_FIELDS = {
    "Run": ("Seed", "NOP epoch budget", "Algorithm", "Local search"),
    "Learning": ("LR_NOP", "γ NOP"),
    "UAV": ("Mass m (kg)", "Flight height h (m)"),
    "Scenario": ("Clusters K",),
    "Mission": ("Export format",),
    None: ("Radio range (m, 0 = none)", "Sensor weight W"),  # the Limbic vs central panel
}
"""Shared fields of every tab (typed fields, a dropdown, a checkbox) that a watcher sees read-only."""


def editable(page) -> dict[str, bool]:
    """Whether each of ``SHARED_FIELDS`` takes input on this page (each tab opened in turn)."""
    seen = {}
    for tab, labels in SHARED_FIELDS.items():
        if tab is not None:
            page.get_by_role("tab", name=tab, exact=True).click()
        for label in labels:
            seen[label] = page.get_by_label(label, exact=True).is_enabled()
    page.get_by_role("tab", name="Run", exact=True).click()
    return seen


def choose(page, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown ``label``, as a person does: open it, click the option."""
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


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

        # Every shared field is read-only on both pages before the token: a watcher cannot type into it.
        for page in (presenter, audience):
            assert not any(editable(page).values()), editable(page)
        # A wrong token does not unlock; the right one does, for the presenter's page only.
        field = presenter.get_by_label("Control token", exact=True)
        field.click()
        presenter.keyboard.type("guess-0000")
        presenter.get_by_role("button", name="Unlock controls").click()
        presenter.get_by_text("Wrong token").first.wait_for()
        field.click()
        presenter.keyboard.type(TOKEN)  # and Enter, at once: the newest message carries the whole token
        presenter.keyboard.press("Enter")
        presenter.get_by_text("This page controls the run").first.wait_for()
        assert len(app.access.controllers) == 1
        # the presenter's fields become editable; the audience's stay read-only
        assert wait_until(lambda: all(editable(presenter).values()), 20), editable(presenter)
        assert not any(editable(audience).values()), editable(audience)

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

        # The audience cannot type into a shared field at all: its keys reach nothing, so nothing is sent,
        # refused or logged keystroke by keystroke, and the value stays.
        audience.get_by_role("tab", name="Learning").click()
        lr = audience.get_by_label("LR_NOP", exact=True)
        before = lr.input_value()
        lr_now = app.trainer.game.nop.optimizer.param_groups[0]["lr"]
        refused = len(app.access.refused)
        lr.click(force=True)  # a click on the greyed field
        audience.keyboard.press("Control+A")
        audience.keyboard.type("0.5", delay=80)
        audience.keyboard.press("Enter")
        time.sleep(1.0)
        assert lr.input_value() == before
        assert len(app.access.refused) == refused, app.access.refused[refused:]
        assert app.trainer.game.nop.optimizer.param_groups[0]["lr"] == lr_now
        # the audience's own view settings stay free (they change only its page)
        audience.get_by_role("tab", name="View", exact=True).click()
        assert audience.get_by_label("Fly the UAV along the route", exact=True).is_enabled()

        # The presenter types a value: applied. An algorithm whose NOP has no use for γ disables it for the
        # presenter (the audience's stays read-only either way), and the next one enables it again.
        presenter.get_by_role("tab", name="Learning").click()
        type_into(presenter, "LR_NOP", "0.004")
        assert wait_until(lambda: app.trainer.game.nop.optimizer.param_groups[0]["lr"] == 0.004, 20)
        presenter.get_by_role("tab", name="Run", exact=True).click()
        choose(presenter, "Algorithm", "G-F Attention")
        gamma = presenter.get_by_label("γ NOP", exact=True)
        assert wait_until(gamma.is_disabled, 10) and audience.get_by_label("γ NOP", exact=True).is_disabled()
        choose(presenter, "Algorithm", "G-F Dueling")
        assert wait_until(gamma.is_enabled, 10) and audience.get_by_label("γ NOP", exact=True).is_disabled()
        presenter.get_by_role("tab", name="Run", exact=True).click()

        # The presenter's Pause works, and the audience sees it.
        presenter.get_by_role("button", name="Pause").click()
        audience.get_by_text("paused").first.wait_for()
        assert wait_until(lambda: app.latest.paused)
        refusals = [r for r in app.access.refused if r.what == "a wrong control token"]
        assert len(refusals) == 1
    finally:
        presenter_ctx.close()
        audience_ctx.close()
