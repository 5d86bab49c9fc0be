"""Sorties over the usable battery in a real browser: drawn in red and yellow dashes in the scene, the
others in their own colours, and the legend over the scene gets a line for them."""

from __future__ import annotations

import numpy as np
import pytest

from core.model.params import GameParams, UavParams
from dashboard import scene as sb
from tests.helpers import dashboard_page, eventually, one_torch_thread, small_dashboard

pytestmark = pytest.mark.browser


def test_over_battery_sorties_are_drawn_red_and_yellow_and_the_legend_says_so(browser, tmp_path):
    game = GameParams(nop_epochs=100_000, rounds=5)
    with one_torch_thread(), small_dashboard(game=game, uav=UavParams(battery_wh=30.0)) as app:
        with dashboard_page(browser, app.url) as page:
            legend = page.locator(".scene-legend").first
            legend.wait_for()
            page.get_by_role("button", name="Start", exact=True).click()
            eventually(lambda: app.scene.over_battery > 0, timeout=60)
            page.get_by_text("sortie over the usable battery").first.wait_for(timeout=30_000)
            page.screenshot(path=str(tmp_path / "over-battery-1440.png"))
            # The scene's route node: the over-battery colours are drawn, and the sorties within the battery
            # keep their own colour, one each.
            with app.server.atomic():  # the drawing loop updates the route inside one
                over = sb.sortie_over_battery(app.scene.drawn_plan)
                _, colors = app.scene.route_segments
            drawn = {tuple(int(v) for v in c) for c in colors.reshape(-1, 3)}
            red, yellow = (
                tuple(int(v) for v in sb.vertex_colors(np.array(c))) for c in sb.OVER_BATTERY_COLORS
            )
            assert any(over) and red in drawn and yellow in drawn
            for i, bad in enumerate(over):
                own = tuple(int(v) for v in sb.vertex_colors(np.array(sb.sortie_color(i)[1])))
                assert (own in drawn) != bad
        with dashboard_page(browser, app.url, size=(1280, 720)) as small:
            small.get_by_text("sortie over the usable battery").first.wait_for(timeout=30_000)
            small.screenshot(path=str(tmp_path / "over-battery-1280.png"))
