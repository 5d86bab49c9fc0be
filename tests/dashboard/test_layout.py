"""The page's layout, the headline and the legend as pure functions (no viser, no browser)."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from core.model.params import GameParams, UavParams
from core.model.scenario import paper_scenario
from core.routing.ledger import Ledger, Side, ledger
from dashboard.headline import WAITING, headline_markdown, sensors_ratio_text
from dashboard.layout import HEADLINE_CHARS, MARGIN_PX, panel_layout, top_height_px
from dashboard.legend import LIMBIC_LINE, LegendEntry, legend_html

CANVASES = [(846, 720), (1006, 900), (1486, 1080), (1146, 768)]
"""1280 x 720, 1440 x 900, 1920 x 1080 and 1580 x 768 pages less the 430 px control panel (and its 4 px
edge)."""


@pytest.mark.parametrize("canvas", CANVASES)
def test_the_panels_fit_the_canvas_and_never_overlap(canvas):
    width, height = canvas
    layout = panel_layout(width, height)
    panels = {"top": layout.top, "charts": layout.charts, "results": layout.results}
    for (a, r), (b, q) in itertools.combinations(panels.items(), 2):
        assert not r.overlaps(q), f"{a} {r} overlaps {b} {q}"
    for name, r in panels.items():
        assert r.x >= MARGIN_PX - 1e-9 and r.y >= MARGIN_PX - 1e-9, name
        assert r.right <= width - MARGIN_PX + 1e-9 and r.bottom <= height - MARGIN_PX + 1e-9, name
    # the scene band lies between them, and is a usable part of the canvas
    s = layout.scene
    assert s.y >= layout.top.bottom and s.bottom <= layout.charts.y and s.bottom <= layout.results.y
    assert s.height >= 0.2 * height, f"the scene gets only {s.height:.0f} of {height} px"
    assert layout.results.width >= 420 and layout.charts.width >= 250


def test_the_view_box_is_the_scene_band_in_device_coordinates():
    layout = panel_layout(1006, 900)
    x0, x1, y0, y1 = layout.view_box()
    s = layout.scene
    assert (x0 + 1) / 2 * 1006 == pytest.approx(s.x) and (x1 + 1) / 2 * 1006 == pytest.approx(s.right)
    assert (1 - y1) / 2 * 900 == pytest.approx(s.y) and (1 - y0) / 2 * 900 == pytest.approx(s.bottom)
    assert -1 <= x0 < x1 <= 1 and -1 <= y0 < y1 <= 1


def test_the_top_panel_is_shorter_without_the_legend_and_on_a_wider_canvas():
    assert top_height_px(830, 14, legend_shown=False) < top_height_px(830, 14)
    assert top_height_px(1470, 14) < top_height_px(830, 14)
    assert panel_layout(1006, 900, legend_shown=False).scene.height > panel_layout(1006, 900).scene.height


def book(game_uav: float, central_uav: float, game_sensors: float, central_sensors: float) -> Ledger:
    return Ledger(
        game=Side(game_uav, 1, game_sensors, 30, 700.0),
        central=Side(central_uav, 1, central_sensors, 124, 500.0),
        radio_range_m=None,
        sensor_weight=0.0,
    )


def test_the_headline_says_what_the_sinks_save_and_what_the_sensors_pay():
    text = headline_markdown(book(275_300.0, 316_800.0, 10_900.0, 2_500.0))
    plain = text.replace("**", "")
    assert plain == (
        "The game's sinks save 41.5 kJ (13.1 %) of UAV energy against the central nodes; the sensors pay "
        "4.4 × more radio energy per collection round; lifetime 124 → 30 collection rounds."
    )
    assert len(plain) <= HEADLINE_CHARS


def test_the_headline_says_cost_less_and_waiting_too():
    costly = headline_markdown(book(400_000.0, 316_800.0, 2_000.0, 4_000.0)).replace("**", "")
    assert costly.startswith("The game's sinks cost 83.2 kJ (26.3 %) more UAV energy against the central")
    assert "the sensors pay 2.0 × less radio energy" in costly
    assert sensors_ratio_text(book(1.0, 1.0, 1.01, 1.0)) == "pay about as much"
    assert headline_markdown(None) == f"**The game's sinks against the central nodes:** {WAITING}"
    assert headline_markdown(None, "error: no route").endswith("error: no route")


def test_the_headline_is_the_ledgers():
    s = paper_scenario(0)
    heads, order = s.central_nodes, np.arange(s.num_clusters)
    moved = heads.copy()
    moved[0] = s.members[0][0] if s.members[0][0] != heads[0] else s.members[0][1]
    b = ledger(s, UavParams(), GameParams(), (moved, order), (heads, order))
    text = headline_markdown(b)
    assert f"lifetime **{b.central.lifetime_rounds:,} → {b.game.lifetime_rounds:,}**" in text
    assert f"{abs(b.uav_saved_percent):.1f} %" in text


def test_the_legend_says_what_limbic_is_and_lists_every_entry_in_columns():
    entries = [
        LegendEntry("◆", ((225, 20, 60),), "limbic sink (moved)"),
        LegendEntry("━", ((20, 90, 210), (235, 120, 0)), "best route <per sortie>"),
    ]
    html = legend_html(entries)
    assert LIMBIC_LINE in html and "toward the route" in html
    assert html.count('<span style="color:#e1143c">◆</span>') == 1
    assert '<span style="color:#145ad2">━</span><span style="color:#eb7800">━</span>' in html
    assert "best route &lt;per sortie&gt;" in html  # text is escaped
    assert re.search(r"grid-template-columns:repeat\(auto-fill,minmax\(\d+px,1fr\)\)", html)
