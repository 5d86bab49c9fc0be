"""Page loads raise no JavaScript errors: each load in a fresh browser context, while the
game trains and the charts are re-sent, collecting ``pageerror`` while both charts (two tabs of one panel)
are drawn in turn."""

from __future__ import annotations

import os

import pytest

from core.model.params import GameParams
from core.model.scenario import paper_scenario
from dashboard.app import DashboardApp, DashboardConfig

pytestmark = pytest.mark.browser

LOADS = int(os.environ.get("DASHBOARD_PAGE_LOADS", "3"))
"""Without the fix, 5 of ~14 loads threw in a first trial, 6 of 8 in this test's setting: 3 clean loads
would happen by chance with the bug about once in 64 runs (0.25^3; each load also asserts that the fix is
installed); set DASHBOARD_PAGE_LOADS for more (each load costs ~17 s on this 2-core machine)."""

CHART_DRAWN = """(title) => [...document.querySelectorAll('.js-plotly-plot .gtitle')]
  .some((t) => t.textContent.startsWith(title))"""


@pytest.fixture(scope="module")
def app():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(max(1, threads - 1))  # as run_dashboard.py: a core left to the browser
    a = DashboardApp(
        DashboardConfig(
            port=0,
            show_uav=False,  # no UAV moves, no redraws: the browser's software WebGL costs a core
            scenario=paper_scenario(0),
            game=GameParams(nop_epochs=20_000, rounds=50),
            autostart=True,
            baseline_time_limit_s=1.0,
        )
    )
    assert a.trainer.wait_ready(60)
    yield a
    a.close()
    torch.set_num_threads(threads)


def test_page_loads_raise_no_errors(app, browser):
    failures = []
    for load in range(LOADS):
        context = browser.new_context(viewport={"width": 1440, "height": 900})
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e, errors=errors: errors.append(str(e)))
        page.goto(app.url)
        page.wait_for_function(CHART_DRAWN, arg="Energy per epoch", timeout=90_000)
        # The two charts are tabs of one panel: switching draws one and drops the other, back and forth.
        for tab, title in (("Utility & ε", "Utility"), ("Energy per epoch", "Energy per epoch")):
            page.get_by_role("tab", name=tab).click()
            page.wait_for_function(CHART_DRAWN, arg=title, timeout=90_000)
            page.wait_for_timeout(1500)  # chart updates keep arriving; a late purge would throw in here
        assert page.evaluate("() => window.Plotly.__purgeWaitsForDraw === true")
        context.close()
        if errors:
            failures.append(f"load {load}: {errors}")
    assert not failures, f"{len(failures)} of {LOADS} page loads raised errors: {failures}"
