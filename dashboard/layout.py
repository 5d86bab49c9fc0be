"""Where the panels float over a page's scene, for that page's canvas size (pure: no viser).

The control panel keeps the page's right-hand column; the rest, the *canvas*, holds the scene and three
floating panels that never cover one another:

    +--------------------------------------------------+---------+
    | top: the headline (what the game saves) and the  |         |
    |      tab's legend, the canvas's whole width       | control |
    |--------------------------------------------------|  panel  |
    |                  the scene band                  |         |
    |        (the camera frames the ground in it)       |         |
    |--------------------------------------------------|         |
    | charts (Energy per epoch ...) | results (Limbic ...)|        |
    +--------------------------------------------------+---------+

``panel_layout`` sizes them for one canvas (the page reports its canvas size with its camera), so a
1280 x 720 page and a 1920 x 1080 one each get a layout that fits. The top panel's height follows its
content in the page; ``top_height_px`` estimates it (generously) to place the scene band below it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from dashboard.legend import COLUMN_PX, LIMBIC_LINE

MARGIN_PX = 8.0
"""The gap between two panels, and between a panel and the canvas's edge."""
PANEL_CHROME_PX = 52.0
"""A floating panel's drag handle, tab strip or header and padding."""
TEXT_LINE_PX = 21.0
"""One line of the panels' body text (14 px)."""
SMALL_LINE_PX = 18.5
"""One line of the legend's text (12.5 px)."""
CHAR_PX = 7.4
"""The average width of a character of body text (a little wide, so lines are not undercounted)."""
LEGEND_COLUMN_PX = COLUMN_PX + 12.0
"""The least width of one column of legend entries, with the gap between two."""
HEADLINE_CHARS = 215
"""The longest headline (``dashboard.headline``), in characters."""
LIMBIC_CHARS = len(re.sub("<[^>]+>", "", LIMBIC_LINE))
"""The legend's line that says what "limbic" means, in characters."""
RESULTS_MIN_PX, RESULTS_MAX_PX = 420.0, 580.0
CHARTS_MAX_PX = 520.0
BOTTOM_MIN_PX, BOTTOM_MAX_PX = 270.0, 400.0


@dataclass(frozen=True)
class Rect:
    """A rectangle in a page's canvas, in CSS pixels from its top-left corner."""

    x: float
    y: float
    width: float
    height: float

    @property
    def right(self) -> float:
        return self.x + self.width

    @property
    def bottom(self) -> float:
        return self.y + self.height

    def overlaps(self, other: Rect) -> bool:
        return not (
            self.right <= other.x or other.right <= self.x or self.bottom <= other.y or other.bottom <= self.y
        )


@dataclass(frozen=True)
class PanelLayout:
    """The floating panels of one page and the scene band between them (canvas pixels)."""

    width: float
    height: float
    """The canvas (the page less the control panel's column)."""
    top: Rect
    """The headline and legend panel; its height is ``top_height_px``'s estimate (the page sizes it)."""
    charts: Rect
    results: Rect
    scene: Rect
    """Where the camera frames the ground: below the top panel, above the charts and the results."""

    def view_box(self) -> tuple[float, float, float, float]:
        """The scene band in normalised device coordinates (xmin, xmax, ymin, ymax), as
        ``SceneView.camera_pose`` takes it."""
        s = self.scene
        return (
            2.0 * s.x / self.width - 1.0,
            2.0 * s.right / self.width - 1.0,
            1.0 - 2.0 * s.bottom / self.height,
            1.0 - 2.0 * s.y / self.height,
        )


def _lines(chars: int, width_px: float, char_px: float = CHAR_PX) -> int:
    return max(1, math.ceil(chars * char_px / max(width_px, 1.0)))


def top_height_px(width_px: float, legend_entries: int, legend_shown: bool = True) -> float:
    """The top panel's height in a ``width_px`` wide panel: the headline, and with the legend its line on
    "limbic" and its entries in as many columns as fit."""
    inner = width_px - 28.0
    height = PANEL_CHROME_PX + _lines(HEADLINE_CHARS, inner) * TEXT_LINE_PX
    if legend_shown:
        columns = max(1, int((inner + 12.0) // LEGEND_COLUMN_PX))
        rows = math.ceil(legend_entries / columns)
        height += 10.0 + (_lines(LIMBIC_CHARS, inner, CHAR_PX * 0.9) + rows) * SMALL_LINE_PX
    return height


def panel_layout(
    width_px: float, height_px: float, legend_entries: int = 13, legend_shown: bool = True
) -> PanelLayout:
    """The panels for a ``width_px`` x ``height_px`` canvas.

    The top panel spans the canvas; the charts (left) and the results (right) share the bottom row, the
    results wide enough for the ledger's table; what is left in between is the scene's.
    """
    m = MARGIN_PX
    top = Rect(m, m, width_px - 2 * m, top_height_px(width_px - 2 * m, legend_entries, legend_shown))
    room = width_px - 3 * m
    results_w = min(RESULTS_MAX_PX, max(RESULTS_MIN_PX, 0.54 * room))
    charts_w = min(CHARTS_MAX_PX, room - results_w)
    bottom_h = min(BOTTOM_MAX_PX, max(BOTTOM_MIN_PX, 0.40 * height_px))
    y = height_px - m - bottom_h
    charts = Rect(m, y, charts_w, bottom_h)
    results = Rect(width_px - m - results_w, y, results_w, bottom_h)
    scene_top = top.bottom + m
    scene = Rect(m, scene_top, width_px - 2 * m, max(1.0, y - m - scene_top))
    return PanelLayout(width_px, height_px, top, charts, results, scene)


__all__ = ["MARGIN_PX", "PanelLayout", "Rect", "panel_layout", "top_height_px"]
