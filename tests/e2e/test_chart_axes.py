"""A new game starts the open pages' charts afresh: a person zooms the energy chart, Reset
starts a new game, and the page's chart autoranges the new game's epochs (x data and axis range)."""

from __future__ import annotations

import time

import pytest

from core.model.params import GameParams
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import small_scenario

pytestmark = pytest.mark.browser

ENERGY = """() => [...document.querySelectorAll('.js-plotly-plot')].find(
  (gd) => gd.layout && gd.layout.title && gd.layout.title.text.startsWith('Energy per epoch'))"""
AXES = f"""() => {{
  const gd = ({ENERGY})();
  if (!gd || !gd._fullLayout || !gd._fullLayout.xaxis) return null;
  const x = gd.data.length ? gd.data[0].x : [];
  return {{autorange: gd._fullLayout.xaxis.autorange === true, range: gd._fullLayout.xaxis.range,
          last: x.length ? x[x.length - 1] : null, n: x.length}};
}}"""


@pytest.fixture(scope="module")
def app():
    a = DashboardApp(
        DashboardConfig(
            port=0,
            show_uav=False,  # no UAV moves, no redraws: the browser's software WebGL costs a core
            scenario=small_scenario(),
            game=GameParams(nop_epochs=100_000, rounds=20),
            autostart=True,
            baseline_time_limit_s=0.2,
            chart_hz=2.0,
        )
    )
    assert a.trainer.wait_ready(30)
    yield a
    a.close()


def wait_page(page, predicate_js: str, timeout_s: float = 90.0):
    page.wait_for_function(predicate_js, timeout=timeout_s * 1000)
    return page.evaluate(AXES)


def test_reset_drops_a_zoomed_charts_old_axes(app, browser):
    context = browser.new_context(viewport={"width": 1440, "height": 900})
    page = context.new_page()
    try:
        page.goto(app.url)
        wait_page(page, f"() => {{ const a = ({AXES})(); return a && a.last >= 120; }}")
        # The person drags a box across the middle of the energy chart: plotly zooms in (autorange off).
        box = page.evaluate(
            f"() => {{ const r = ({ENERGY})().querySelector('.nsewdrag').getBoundingClientRect();"
            " return [r.x, r.y, r.width, r.height]; }"
        )
        x, y, w, h = box
        page.mouse.move(x + 0.3 * w, y + 0.3 * h)
        page.mouse.down()
        page.mouse.move(x + 0.6 * w, y + 0.7 * h, steps=10)
        page.mouse.up()
        zoomed = wait_page(page, f"() => {{ const a = ({AXES})(); return a && !a.autorange; }}", 20)
        time.sleep(2.0)  # chart updates keep the zoom within a game
        assert page.evaluate(AXES)["range"] == pytest.approx(zoomed["range"])
        old_last = page.evaluate(AXES)["last"]
        app.reset(autostart=False)  # the Reset button: a new game, waiting for Start, no data yet
        empty = wait_page(page, f"() => {{ const a = ({AXES})(); return a && a.n === 0; }}")
        time.sleep(1.0)
        empty = page.evaluate(AXES)
        assert empty["range"] == pytest.approx([0, 1]), "the empty chart keeps no old axes"
        app.start()
        after = wait_page(
            page,
            f"() => {{ const a = ({AXES})(); return a && a.n > 0 && a.last < {old_last} && a.last >= 10; }}",
        )
        assert after["autorange"], "the new game's chart autoranges"
        assert after["range"][1] < zoomed["range"][1] or after["range"][0] < zoomed["range"][0]
        assert after["range"][0] <= 1.0 and after["range"][1] >= after["last"] - 1e-9
    finally:
        context.close()


COVERS = f"""() => {{
  const gd = ({ENERGY})();
  if (!gd || !gd._fullLayout || !gd._fullLayout.xaxis || !gd.data.length) return null;
  const xs = gd.data.flatMap((t) => t.x).filter((v) => v !== null);
  const ys = gd.data.flatMap((t) => t.y).filter((v) => v !== null);
  const [x0, x1] = gd._fullLayout.xaxis.range, [y0, y1] = gd._fullLayout.yaxis.range;
  return {{n: gd.data[0].x.length, x: [x0, x1], y: [y0, y1],
          xData: [Math.min(...xs), Math.max(...xs)], yData: [Math.min(...ys), Math.max(...ys)],
          autorange: gd._fullLayout.xaxis.autorange === true && gd._fullLayout.yaxis.autorange === true}};
}}"""


def test_a_new_scenario_on_an_open_page_draws_the_new_games_curve(browser, monkeypatch):
    """A person who watches a game types 50 into Clusters K, presses New scenario and Start: the open
    page's energy chart shows the new game's curve, its axes around the new data (not the empty chart's).

    Building the 50-cluster game is slowed to 2 s, as a loaded machine does: the chart then redraws the old
    game's last epochs while the new game is being built, the case where the axes stayed at plotly's empty
    ranges (x -1..6, y -1..4) under the new game's axis revision."""
    from dashboard.training import GameSettings
    from tests.helpers import type_into

    build = GameSettings.build

    def slow_build(settings):
        if settings.scenario.num_clusters == 50:
            time.sleep(2.0)
        return build(settings)

    monkeypatch.setattr(GameSettings, "build", slow_build)
    a = DashboardApp(
        DashboardConfig(
            port=0,
            show_uav=False,
            scenario=small_scenario(),
            game=GameParams(nop_epochs=100_000, rounds=20),
            autostart=True,
            baseline_time_limit_s=0.2,
            chart_hz=2.0,
            training_nice=10,
        )
    )
    try:
        assert a.trainer.wait_ready(30)
        context = browser.new_context(viewport={"width": 1440, "height": 900})
        page = context.new_page()
        page.set_default_timeout(120_000)
        try:
            page.goto(a.url)
            wait_page(page, f"() => {{ const a = ({AXES})(); return a && a.n >= 20; }}")
            page.get_by_role("tab", name="Scenario", exact=True).click()
            type_into(page, "Clusters K", "50")
            page.get_by_role("button", name="New scenario").click()
            wait_page(page, f"() => {{ const a = ({AXES})(); return a && a.n === 0; }}")
            page.get_by_role("tab", name="Run", exact=True).click()
            page.get_by_role("button", name="Start").click()
            wait_page(page, f"() => {{ const c = ({COVERS})(); return c && c.n >= 5; }}", 120)
            time.sleep(2.0)  # a few more redraws of the growing curve
            c = page.evaluate(COVERS)
            page.screenshot(path="/tmp/chart-after-new-scenario.png")
            assert a.latest.scenario.num_clusters == 50
            assert c["autorange"], c
            assert c["x"][0] <= c["xData"][0] and c["x"][1] >= c["xData"][1], c
            assert c["y"][0] <= c["yData"][0] and c["y"][1] >= c["yData"][1], c
        finally:
            context.close()
    finally:
        a.close()
