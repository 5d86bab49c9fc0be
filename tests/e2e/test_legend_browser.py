"""The legend over the scene, in a real browser: it says what every glyph and line of the scene is and what
"limbic" means, it is readable (in the window, nothing over it, a legible size) at 1280 x 720, 1440 x 900
and 1920 x 1080, and a person hides it from the View tab in one browser tab only."""

from __future__ import annotations

import time

import pytest

from tests.helpers import LAYOUT_VIEWPORTS, close_notifications, dashboard_page, small_dashboard

pytestmark = pytest.mark.browser

LEGEND = """() => {
  // The legend's text if a person can read it: shown, wholly in the window, on top of whatever is under
  // it at a grid of points, in letters at least 11 px tall; else why not.
  const el = [...document.querySelectorAll('div')].find(
    (e) => e.innerText && e.innerText.startsWith('Limbic sink') && e.getClientRects().length &&
           e.closest('[data-floating-window]'));
  if (!el) return { why: 'no legend on the page' };
  const r = el.getBoundingClientRect();
  if (r.left < 0 || r.top < 0 || r.right > innerWidth || r.bottom > innerHeight)
    return { why: `the legend at ${[r.left, r.top, r.right, r.bottom].map(Math.round)} leaves the window` };
  for (const fx of [0.02, 0.25, 0.5, 0.75, 0.98]) {
    for (const fy of [0.1, 0.5, 0.9]) {
      const top = document.elementFromPoint(r.left + fx * r.width, r.top + fy * r.height);
      const win = el.closest('[data-floating-window]');
      if (!top || !win.contains(top)) return { why: `something covers the legend at (${fx}, ${fy})` };
    }
  }
  const px = parseFloat(getComputedStyle(el).fontSize);
  if (px < 11) return { why: `the legend's letters are ${px} px` };
  return { text: el.innerText };
}"""

GLYPHS = (
    "Limbic sink",  # the line that says what limbic means
    "moved off its cluster's central node toward the route",
    "limbic sink (moved)",  # the red diamonds
    "sink at its central node",  # the black diamonds
    "central node (grey ring)",
    "how far a sink moved",  # the red ground lines
    "best route, a colour per sortie",  # blue, and the other sorties' colours
    "drop line down to a sink",
    "central-sink route (grey)",
    "current route (light blue)",
    "base station",
)
ONLY_WHILE_DRAWN = ("replayed route (Replay)", "route via picked sinks", "launch site (brown box)")
"""Listed only while this tab replays, shows picked sinks, or the scenario has launch sites."""


@pytest.fixture(scope="module")
def app():
    with small_dashboard() as a:
        yield a


def legend(page) -> dict:
    return page.evaluate(LEGEND)


@pytest.mark.parametrize("size", LAYOUT_VIEWPORTS, ids=[f"{w}x{h}" for w, h in LAYOUT_VIEWPORTS])
def test_the_legend_says_what_each_glyph_is_and_is_readable_over_the_scene(app, browser, size):
    with dashboard_page(browser, app.url, 90_000, size) as page:
        close_notifications(page)
        try:
            page.wait_for_function(f"() => ({LEGEND})().text !== undefined", timeout=60_000)
        except Exception:
            pytest.fail(f"at {size[0]} x {size[1]}: {legend(page).get('why')}")
        text = legend(page)["text"]
        for words in GLYPHS:
            assert words in text, f"the legend does not say {words!r}: {text!r}"
        for words in ONLY_WHILE_DRAWN:  # live, nothing picked, no launch sites
            assert words not in text, f"the legend lists {words!r}, which the scene does not draw"


def test_a_person_hides_the_legend_in_one_browser_tab_only(app, browser):
    contexts = [browser.new_context(viewport={"width": 1440, "height": 900}) for _ in range(2)]
    pages = [c.new_page() for c in contexts]
    try:
        for page in pages:
            page.set_default_timeout(90_000)
            page.goto(app.url)
            page.get_by_role("tab", name="UAV").wait_for()
            close_notifications(page)
            page.wait_for_function(f"() => ({LEGEND})().text !== undefined")
        a, b = pages
        a.get_by_role("tab", name="View", exact=True).first.click()
        a.get_by_text("Legend over the scene").first.click()
        a.wait_for_function(f"() => ({LEGEND})().why === 'no legend on the page'")
        time.sleep(1.5)
        assert "text" in legend(b), "the other tab keeps its legend"
        a.get_by_text("Legend over the scene").first.click()
        a.wait_for_function(f"() => ({LEGEND})().text !== undefined")
    finally:
        for c in contexts:
            c.close()
