"""The headline over the scene, in a real browser: "computing…" until the central-sink route is known, then
what the game's sinks save the UAV, what they cost the sensors and the lifetime, from the ledger; in view
whatever tab is open, and updated when a person changes the UAV."""

from __future__ import annotations

import threading
import time

import pytest

from core.routing.ledger import ledger
from dashboard.headline import sensors_ratio_text
from dashboard.texts import format_energy
from tests.helpers import close_notifications, dashboard_page, small_dashboard, type_into

pytestmark = pytest.mark.browser

HEADLINE = """() => {
  // The headline's text, where the page shows it: in view (not hidden in a closed tab), or null.
  const top = (e) => (e.closest('[data-floating-window]') || { innerText: '' }).innerText;
  const p = [...document.querySelectorAll('p')].find((e) => e.innerText.startsWith("The game's sinks") &&
    top(e).trim().startsWith('At a glance'));
  if (!p || !p.getClientRects().length) return null;
  const r = p.getBoundingClientRect();
  const over = document.elementFromPoint(r.left + 4, r.top + r.height / 2);
  return over && p.contains(over) ? p.innerText : null;
}"""


def headline(page) -> str | None:
    return page.evaluate(HEADLINE)


def wait_headline(page, *parts: str, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while True:
        text = headline(page) or ""
        if all(p in text for p in parts):
            return text
        assert time.monotonic() < deadline, f"the headline never said {parts}; it reads {text!r}"
        time.sleep(0.2)


def expected_parts(app) -> tuple[str, ...]:
    """What the headline must say for the game's best route now, from ``core.routing.ledger``."""
    snap = app.latest
    base = app.baseline.result(snap.scenario, snap.params.radio_range_m)
    game, central = (snap.best_heads, snap.best_order), (base.heads, base.order)
    book = ledger(snap.scenario, snap.uav, snap.params, game, central)
    saved = book.uav_saved_j
    money = format_energy(abs(saved))
    pct = f"{abs(book.uav_saved_percent):.1f} %"
    verb = "save" if saved >= 0 else "cost"
    return (
        f"The game's sinks {verb} {money} ({pct})",
        "against the central nodes",
        f"the sensors {sensors_ratio_text(book)} radio energy per collection round",
        f"lifetime {book.central.lifetime_rounds:,} → {book.game.lifetime_rounds:,} collection rounds",
    )


def test_the_headline_waits_for_the_central_route_then_says_what_the_sinks_save(browser):
    with small_dashboard() as app:
        # The central-sink route is held back until the page has shown that it waits for it.
        release = threading.Event()
        result = app.baseline.result
        app.baseline.result = lambda *a, **k: result(*a, **k) if release.is_set() else None
        with dashboard_page(browser, app.url) as page:
            close_notifications(page)
            wait_headline(page, "The game's sinks against the central nodes: computing…")
            release.set()
            app.baseline.wait(60)
            text = wait_headline(page, *expected_parts(app))
            # In view whatever tab is open: every control tab and every results tab.
            for tab in ("Learning", "UAV", "Scenario", "Mission", "Runs", "View", "Run"):
                page.get_by_role("tab", name=tab, exact=True).first.click()
                assert headline(page) == text, f"the headline is out of view with the {tab} tab open"
            for tab in ("Replay", "Pick a sink", "Per cluster", "Side by side", "Limbic vs central"):
                page.get_by_role("tab", name=tab, exact=True).first.click()
                assert headline(page) == text, f"the headline is out of view with the {tab} tab open"
            # A heavier UAV costs more energy on both routes: the headline says the new figures.
            page.get_by_role("tab", name="UAV", exact=True).first.click()
            type_into(page, "Mass m (kg)", "4.5")
            deadline = time.monotonic() + 60
            while app.latest.uav.mass_kg != 4.5 and time.monotonic() < deadline:
                time.sleep(0.1)
            assert app.latest.uav.mass_kg == 4.5
            new = wait_headline(page, *expected_parts(app))
            assert new != text
