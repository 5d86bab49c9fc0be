"""The "Side by side" tab at 1440 x 900: the central-sink route's map and the game's route's map next to each
other, both wholly in view in the results panel (they were stacked, the game's below the panel's edge)."""

from __future__ import annotations

import time

import pytest

from tests.helpers import close_notifications, dashboard_page, small_dashboard

pytestmark = pytest.mark.browser

MAPS = """() => {
  // The side-by-side figure's two maps (plotly's plot areas) and the panel that holds them, as shown.
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
    (g) => g.layout?.annotations?.some((a) => /Central sinks/.test(a.text)));
  if (!gd || !gd.getClientRects().length) return null;
  const box = (e) => { const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; };
  const maps = [...gd.querySelectorAll('.nsewdrag')].map(box);
  return { maps, panel: box(gd.closest('[data-floating-window]')), window: [innerWidth, innerHeight],
           titles: gd.layout.annotations.map((a) => a.text) };
}"""


def test_side_by_side_shows_both_route_maps_next_to_each_other(browser):
    with small_dashboard() as app, dashboard_page(browser, app.url) as page:
        close_notifications(page)
        app.baseline.wait(60)
        page.get_by_role("tab", name="Side by side", exact=True).first.click()
        deadline = time.monotonic() + 60
        while (found := page.evaluate(MAPS)) is None or len(found["maps"]) < 2:
            assert time.monotonic() < deadline, "the two route maps never showed"
            time.sleep(0.3)
        time.sleep(1.0)
        found = page.evaluate(MAPS)
        (a, b), panel = sorted(found["maps"])[:2], found["panel"]
        titles = " ".join(found["titles"])
        assert "Central sinks" in titles and "Game" in titles, titles
        for m in (a, b):
            assert m[2] - m[0] > 80 and m[3] - m[1] > 40, f"a map of {m} is too small to read"
            assert panel[0] - 1 <= m[0] and m[2] <= panel[2] + 1, f"map {m} leaves the panel {panel}"
            assert panel[1] - 1 <= m[1] and m[3] <= panel[3] + 1, f"map {m} leaves the panel {panel}"
            assert m[3] <= found["window"][1] and m[2] <= found["window"][0], f"map {m} leaves the window"
        assert b[0] >= a[2] - 1, f"the maps are not side by side: {a} and {b}"
        assert abs(a[1] - b[1]) < 5, f"the maps are not level: {a} and {b}"
