"""The legend over the scene: what each glyph and line is (pure: no viser).

``legend_html`` lays out ``LegendEntry`` items (a coloured glyph and a few words) in as many columns as
the panel's width holds, under one line that says what a *limbic* sink is. Each browser tab shows its own
copy (``dashboard.tab_view.legend_view``, which also knows the colours the scene draws in) and can hide it
from the View tab.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass

LIMBIC_LINE = (
    "<b>Limbic sink</b> (the paper's word): a sink moved off its cluster's central node toward the route, "
    "so the UAV flies a shorter tour."
)
"""The legend's first line (``layout.LIMBIC_CHARS`` counts its characters)."""
FONT_PX = 12.5
COLUMN_PX = 190
"""The least width of a column of entries (``layout.LEGEND_COLUMN_PX`` for the scene band)."""


@dataclass(frozen=True)
class LegendEntry:
    """One glyph of the scene: its symbols (one per colour) and what it is."""

    glyph: str
    """The symbol drawn: ◆ a diamond, ◯ a ring, ━ a line, ┃ a vertical line, ■ a box, ● a point."""
    colors: tuple[tuple[int, int, int], ...]
    """One symbol per colour (the route's sorties: several)."""
    text: str


def hex_color(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*(int(c) for c in rgb))


def entry_html(entry: LegendEntry) -> str:
    marks = "".join(f'<span style="color:{hex_color(c)}">{entry.glyph}</span>' for c in entry.colors)
    return f"{marks}&nbsp;{html.escape(entry.text)}"


def legend_html(entries: Sequence[LegendEntry]) -> str:
    """The legend as one HTML block: the line on "limbic", then the entries in columns."""
    cells = "".join(f"<div>{entry_html(e)}</div>" for e in entries)
    return (
        f'<div class="scene-legend" style="font-size:{FONT_PX}px;line-height:1.45;padding:0 11px">'
        f'<div style="margin-bottom:2px">{LIMBIC_LINE}</div>'
        f'<div style="display:grid;grid-template-columns:repeat(auto-fill,minmax({COLUMN_PX}px,1fr));'
        f'column-gap:12px">{cells}</div></div>'
    )


__all__ = ["COLUMN_PX", "LIMBIC_LINE", "LegendEntry", "entry_html", "hex_color", "legend_html"]
