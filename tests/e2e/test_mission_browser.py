"""The Mission tab over the battery, in a real browser: a battery typed too small for the route leaves the
whole reach text readable (every cluster out of reach named, wrapped inside the panel at 1280 x 720 and
1440 x 900) and each over-battery sortie of the list marked as such."""

from __future__ import annotations

import os
import re

import pytest

from core.model.sorties import cluster_reach
from core.results import RouteResult
from tests.helpers import dashboard_page, eventually, small_dashboard, type_into

pytestmark = pytest.mark.browser
SIZES = ((1280, 720), (1440, 900))


def test_the_reach_text_is_whole_and_over_battery_sorties_are_marked(browser):
    with small_dashboard() as app, dashboard_page(browser, app.url, timeout_ms=90_000) as page:
        page.get_by_role("tab", name="UAV", exact=True).click()
        type_into(page, "Battery (Wh)", "10")
        eventually(lambda: app.latest.uav.battery_wh == 10.0, timeout=30)
        snap = app.latest
        far = cluster_reach(snap.scenario, snap.uav).out_of_reach
        result = RouteResult.from_snapshot(snap)
        over = sum(s.energy_j > snap.uav.usable_energy_j for s in result.sorties)
        assert len(far) > 5 and over > 0  # more clusters than a one-line warning names
        page.get_by_role("tab", name="Mission", exact=True).click()
        reach = page.locator("p", has_text="out of reach from the base").first
        reach.wait_for()
        text = reach.inner_text()
        for c in far:
            assert f" {int(snap.scenario.cluster_ids[c])} (" in text, (c, text)
        assert "more" not in text and "at least" in text and "UAV tab: Battery (Wh)" in text
        # each over-battery sortie is marked in its row, and the heading counts them
        page.get_by_text(f"{over} over the battery").first.wait_for()
        usable = f"(over {100 - snap.uav.reserve_percent:g} %)"
        assert page.locator("td", has_text=re.compile(rf"^⚠ \d+ % {re.escape(usable)}$")).count() == over
        assert page.locator("td", has_text=re.compile(r"^\d+ %$")).count() == len(result.sorties) - over
        for width, height in SIZES:
            page.set_viewport_size({"width": width, "height": height})
            reach.scroll_into_view_if_needed()
            page.wait_for_timeout(500)
            box = reach.bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= width, (width, box)
            assert box["y"] >= 0 and box["y"] + box["height"] <= height, (height, box)
            assert reach.evaluate("e => e.scrollWidth <= e.clientWidth"), width  # wrapped, nothing cut
            if os.environ.get("MISSION_SCREENSHOT"):
                page.screenshot(path=os.environ["MISSION_SCREENSHOT"].replace(".png", f"-{width}.png"))
