"""The Runs tab's "Compare runs" in a real browser, as a person uses it: three short runs recorded into the
dashboard's runs root, ticked one by one, compared; one run alone is refused in one line."""

from __future__ import annotations

import json
import time

import pytest

from core.runs.recorder import BEST, HISTORY
from tests.helpers import close_notifications, dashboard_page, record_tiny_run, small_dashboard

pytestmark = [pytest.mark.browser, pytest.mark.slow]

SEEDS = (1, 2, 3)

FIGURE = """(title) => {
  // The plotly figure whose title or annotations contain ``title``: its traces and annotations as drawn.
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find((g) =>
    String(g.layout?.title?.text || '').includes(title)
    || (g.layout?.annotations || []).some((a) => String(a.text).includes(title)));
  if (!gd || !gd.getClientRects().length || !gd._fullLayout) return null;
  const r = gd.getBoundingClientRect();
  return { data: gd.data.map((t) => ({ name: t.name, x: t.x, y: t.y, xaxis: t.xaxis || 'x' })),
           annotations: (gd.layout.annotations || []).map((a) => a.text),
           matches: Object.entries(gd.layout).filter(([k, v]) => k.startsWith('xaxis') && v.matches)
             .map(([k, v]) => v.matches),
           rect: [r.left, r.top, r.width, r.height] };
}"""

SETTINGS_TABLE = """() => {
  // The first column of the table under "settings differ", row by row.
  const table = [...document.querySelectorAll('table')].find((t) => t.innerText.startsWith('Setting'));
  return table ? [...table.querySelectorAll('tbody tr')].map((tr) => tr.cells[0].innerText.trim()) : null;
}"""


SCROLL_TO = """(title) => {
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find((g) =>
    String(g.layout?.title?.text || '').includes(title)
    || (g.layout?.annotations || []).some((a) => String(a.text).includes(title)));
  gd.scrollIntoView({block: 'start'});
}"""


def screenshots(page, names: list[str], size: str) -> None:
    """The Compare button with the ticks, the overlay chart, the maps and the table: one screenshot each."""
    page.get_by_role("button", name="Compare", exact=True).scroll_into_view_if_needed()
    page.screenshot(path=f"/tmp/compare-runs-{size}-ticks.png")
    page.evaluate(SCROLL_TO, "Best energy per epoch")
    page.wait_for_timeout(500)
    page.screenshot(path=f"/tmp/compare-runs-{size}-energy.png")
    page.evaluate(SCROLL_TO, names[0])
    page.wait_for_timeout(500)
    page.screenshot(path=f"/tmp/compare-runs-{size}-maps.png")


def wait_for_figure(page, title: str, traces: int, timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while (found := page.evaluate(FIGURE, title)) is None or len(found["data"]) < traces:
        assert time.monotonic() < deadline, f"the figure {title!r} with {traces} traces never showed"
        time.sleep(0.3)
    return found


@pytest.fixture(scope="module")
def runs_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for seed in SEEDS:
        record_tiny_run(root, seed)
    return root


def tick(page, name: str) -> None:
    page.get_by_label(name, exact=True).check()


def test_ticked_runs_overlay_their_curves_draw_their_routes_and_list_what_differs(browser, runs_root):
    names = [f"gf-dueling-seed{s}" for s in SEEDS]
    epochs = {n: len((runs_root / n / HISTORY).read_text().splitlines()) for n in names}
    best = {n: json.loads((runs_root / n / BEST).read_text()) for n in names}
    with small_dashboard(runs_root=runs_root) as app, dashboard_page(browser, app.url) as page:
        close_notifications(page)
        page.get_by_role("tab", name="Runs", exact=True).click()
        page.get_by_label(names[0], exact=True).wait_for()

        tick(page, names[0])  # one run alone: refused in one line
        page.get_by_role("button", name="Compare", exact=True).click()
        page.get_by_text("choose 2 to 4 runs to compare (1 run chosen)").first.wait_for()

        for name in names[1:]:
            tick(page, name)
        page.get_by_role("button", name="Compare", exact=True).click()
        page.get_by_text("Comparing 3 runs").first.wait_for()

        overlay = wait_for_figure(page, "Best energy per epoch", 3)
        assert sorted(t["name"] for t in overlay["data"]) == sorted(names)
        for trace in overlay["data"]:  # every epoch the run recorded, ending at its best route's energy
            assert trace["x"] == list(range(1, epochs[trace["name"]] + 1))
            assert trace["y"][-1] == pytest.approx(best[trace["name"]]["energy_j"] / 1000.0, rel=1e-5)

        maps = wait_for_figure(page, names[0], 3)
        routes = {t["name"].removesuffix(" route"): t for t in maps["data"] if t["name"].endswith(" route")}
        assert sorted(routes) == sorted(names)
        assert len({t["xaxis"] for t in routes.values()}) == 3  # a map each
        assert maps["matches"] == ["x", "x"]  # the other maps' axes follow the first's
        for name, trace in routes.items():  # the base, the best route's sinks in its order, the base
            doc = best[name]
            where = {s["id"]: (s["x"] / 1000.0, s["y"] / 1000.0) for s in doc["scenario"]["sensors"]}
            assert trace["x"][1:-1] == pytest.approx([where[node][0] for node in doc["tour"]])
            assert trace["y"][1:-1] == pytest.approx([where[node][1] for node in doc["tour"]])
        assert all(any(n in a for a in maps["annotations"]) for n in names)

        rows = page.evaluate(SETTINGS_TABLE)
        assert "seed" in rows, rows  # the seeds differ ...
        assert "algo" not in rows and "uav.speed_mps" not in rows and "nop.learning_rate" not in rows, rows
        page.get_by_text("1 setting differs").first.wait_for()  # the seed alone: the rest are the same

        screenshots(page, names, "1440x900")
        maps_box = page.evaluate(FIGURE, names[0])["rect"]
        assert maps_box[2] > 200 and maps_box[3] > 120, maps_box
        with dashboard_page(browser, app.url, size=(1280, 720)) as small:  # a second page watches the same
            close_notifications(small)
            small.get_by_role("tab", name="Runs", exact=True).click()
            wait_for_figure(small, "Best energy per epoch", 3)
            wait_for_figure(small, names[0], 3)
            screenshots(small, names, "1280x720")
