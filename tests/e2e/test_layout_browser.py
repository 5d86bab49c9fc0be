"""The page's layout at 1280 x 720, 1440 x 900 and 1920 x 1080, read from the page's bounding boxes: no
panel covers another or leaves the window, every field of every control tab can be seen (the panel scrolls
where needed), no text of the headline or the ledger is cut off, and the scene's km axis labels sit in the
part of the scene no panel covers."""

from __future__ import annotations

import time

import numpy as np
import pytest

from dashboard import scene as sb
from tests.helpers import (
    LAYOUT_VIEWPORTS,
    PANEL_RECTS,
    close_notifications,
    dashboard_page,
    overlap,
    paper_dashboard,
)

pytestmark = pytest.mark.browser

CONTROL_TABS = ("Run", "Learning", "UAV", "Scenario", "Mission", "Runs", "View")

FIELDS_OUT_OF_SIGHT = """() => {
  // Every field, button and checkbox of the control panel's open tab, scrolled into view inside the panel
  // as a person scrolls to it: those that still do not lie wholly in the window and in the panel.
  const region = [...document.querySelectorAll('[data-dock-region]')].find((e) => e.innerText.trim());
  const panel = region.getBoundingClientRect();
  const bad = [];
  for (const e of region.querySelectorAll('input, textarea, select, button, [role=checkbox]')) {
    if (!e.getClientRects().length || e.closest('[hidden], [aria-hidden=true]')) continue;
    const tabPanel = e.closest('[role=tabpanel]');
    if (tabPanel && getComputedStyle(tabPanel).display === 'none') continue;
    e.scrollIntoView({ block: 'nearest', inline: 'nearest' });
    const r = e.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    const inWindow = r.top >= -0.5 && r.bottom <= innerHeight + 0.5 &&
                     r.left >= -0.5 && r.right <= innerWidth + 0.5;
    const inPanel = r.top >= panel.top - 0.5 && r.bottom <= panel.bottom + 0.5;
    if (!inWindow || !inPanel) {
      const label = e.getAttribute('aria-label') || e.innerText || e.value || e.tagName;
      bad.push(`${label.trim().slice(0, 40)} at y ${Math.round(r.top)}-${Math.round(r.bottom)}`);
    }
  }
  return bad;
}"""

CUT_OFF = """(patterns) => {
  // For each text (a pattern a paragraph or table of the headline or the ledger matches): why it is cut
  // off (wider than its box, or a line outside its panel or the window), or nothing.
  const found = [];
  for (const start of patterns) {
    const re = new RegExp(start);
    const el = [...document.querySelectorAll('p, table')].find(
      (e) => re.test(e.innerText.trim()) && e.getClientRects().length);
    if (!el) { found.push(`${start}: not on the page`); continue; }
    const win = el.closest('[data-floating-window]');
    const box = (win || document.body).getBoundingClientRect();
    for (let e = el; e && e !== win; e = e.parentElement) {
      if (e.scrollWidth > e.clientWidth + 1 && getComputedStyle(e).overflowX !== 'visible') {
        found.push(`${start}: ${e.tagName} ${e.scrollWidth} px of text in ${e.clientWidth} px`);
        break;
      }
    }
    const range = document.createRange();
    range.selectNodeContents(el);
    for (const r of range.getClientRects()) {
      if (r.width === 0) continue;
      if (r.left < box.left - 1 || r.right > box.right + 1 || r.top < box.top - 1 || r.bottom > box.bottom + 1
          || r.right > innerWidth + 1 || r.bottom > innerHeight + 1) {
        const at = (a, b, c, d) => [a, b, c, d].map(Math.round).join(', ');
        found.push(`${start}: a line at ${at(r.left, r.top, r.right, r.bottom)} outside its panel ` +
                   `(${at(box.left, box.top, box.right, box.bottom)})`);
        break;
      }
    }
  }
  return found;
}"""


HEADERS_CUT_OFF = """() => {
  // The floating panels' tab labels (their headers: the headline's "At a glance" among them) that are
  // cut off (an ellipsis: their text wider than its box).
  const cut = [];
  for (const tab of document.querySelectorAll('[data-floating-window] [data-dock-tab]')) {
    for (const e of [tab, ...tab.querySelectorAll('*')]) {
      if (e.scrollWidth > e.clientWidth + 1 && e.innerText.trim()) { cut.push(tab.innerText.trim()); break; }
    }
  }
  return cut;
}"""


@pytest.fixture(scope="module")
def app():
    with paper_dashboard() as a:
        yield a


@pytest.fixture(params=LAYOUT_VIEWPORTS, ids=[f"{w}x{h}" for w, h in LAYOUT_VIEWPORTS])
def page(request, app, browser):
    """A fresh page per check and window size: a page another check has clicked through may have moved
    its camera, and the axis labels' check reads where the camera put them."""
    with dashboard_page(browser, app.url, 90_000, request.param) as p:
        p.get_by_text("Both ledgers (").first.wait_for()  # the central-sink route is known
        close_notifications(p)
        yield p


def settled_rects(page, timeout: float = 30.0) -> list:
    """The panels' boxes once no two overlap (the page's own layout arrives a moment after it loads), or
    the last boxes seen."""
    deadline = time.monotonic() + timeout
    while True:
        rects = page.evaluate(PANEL_RECTS)
        clash = [(a[0], b[0]) for i, a in enumerate(rects) for b in rects[i + 1 :] if overlap(a[1:], b[1:])]
        if not clash or time.monotonic() > deadline:
            return rects
        time.sleep(0.5)


def test_no_panel_covers_another_and_every_panel_fits_the_window(page):
    width, height = page.viewport_size["width"], page.viewport_size["height"]
    rects = settled_rects(page)
    for i, a in enumerate(rects):
        for b in rects[i + 1 :]:
            assert overlap(a[1:], b[1:]) <= 1, f"{a[0]!r} {np.round(a[1:])} covers {b[0]!r} {np.round(b[1:])}"
        x, y, w, h = a[1:]
        assert x >= -1 and y >= -1 and x + w <= width + 1 and y + h <= height + 1, (
            f"{a[0]!r} at {np.round(a[1:])} leaves the {width} x {height} window"
        )
    names = [r[0] for r in rects]
    assert len(rects) >= 4, f"the controls, the headline, the charts and the results: {names}"
    assert any(n.startswith("At a glance") for n in names), names


def test_every_field_of_every_control_tab_can_be_seen(page):
    settled_rects(page)
    missing = {}
    for tab in CONTROL_TABS:
        page.get_by_role("tab", name=tab, exact=True).first.click()
        page.wait_for_timeout(400)
        bad = page.evaluate(FIELDS_OUT_OF_SIGHT)
        if bad:
            missing[tab] = bad
    assert not missing, f"fields out of sight at {page.viewport_size}: {missing}"


def test_no_text_of_the_headline_or_the_ledger_is_cut_off(page):
    settled_rects(page)
    page.get_by_role("tab", name="Limbic vs central").first.click()
    deadline = time.monotonic() + 30
    while True:
        # the ledger's last sentence says save or cost, as the game's route stands
        patterns = [
            "^The game's sinks (save|cost) the UAV",  # the ledger's sentence
            "^Both ledgers",
            "^Central",  # the ledger's table
            "^The game's sinks .* against the central nodes",  # the headline
        ]
        cut = page.evaluate(CUT_OFF, patterns) + [
            f"the panel header {label!r} is cut off" for label in page.evaluate(HEADERS_CUT_OFF)
        ]
        if not cut or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    assert not cut, cut


def test_the_km_axis_labels_lie_in_the_scene_no_panel_covers(app, page):
    rects = [r for r in settled_rects(page) if r[0] != "controls"]
    time.sleep(1.0)  # the camera framed for the page's layout
    client = max(app.server.get_clients().values(), key=lambda c: c.client_id)
    camera = client.camera
    w, h = camera.image_width, camera.image_height
    axes = app.scene._tick_handles[-2:]  # the axis names follow the tick labels
    labels = {handle.text: np.asarray(handle.position, dtype=float) for handle in axes}
    assert set(labels) == {"x (km)", "y (km)"}
    em = 12.0 * 0.8 * h / 800.0
    for text, position in labels.items():
        x, y = sb.project_to_screen(
            position[None, :], camera.position, camera.look_at, np.rad2deg(camera.fov), w, h
        )[0]
        lw, lh = sb.label_size_px(text, em)
        box = [x - lw / 2, y - lh / 2, lw, lh]
        assert box[0] >= 0 and box[1] >= 0 and box[0] + lw <= w and box[1] + lh <= h, (
            f"{text!r} at {np.round(box)} is cut off by the {w} x {h} canvas"
        )
        for r in rects:
            assert overlap(box, r[1:]) == 0, f"{text!r} at {np.round(box)} is under {r[0]!r} {r[1:]}"
