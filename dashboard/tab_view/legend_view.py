"""One browser tab's legend over the scene, under the shared headline: what each glyph and line is.

The entries name the colours the scene draws in (``scene_view``, ``scene``, and the tab's own overlays:
the current, replayed and picked routes), so the legend follows them. The View tab's "Legend over the
scene" hides it in this tab only.
"""

from __future__ import annotations

import viser

from dashboard.legend import LegendEntry, legend_html
from dashboard.preference import LEGEND_ENTRY as PREFERENCE_ENTRY
from dashboard.scene import DRIVE_COLOR, OVER_BATTERY_COLORS, SORTIE_COLORS, cluster_palette
from dashboard.scene_view import (
    BASE_COLOR,
    BASELINE_COLOR,
    CENTRAL_COLOR,
    CENTRE_SINK_COLOR,
    DROP_COLOR,
    MOVED_SINK_COLOR,
    NO_FLY_COLOR,
    OFFSET_COLOR,
    SITE_COLOR,
    WIND_COLOR,
)
from dashboard.tab_view.own_live_layer import CURRENT_COLOR
from dashboard.tab_view.pick_a_sink import PICK_COLOR
from dashboard.tab_view.replay import REPLAY_COLOR

ENTRIES: tuple[LegendEntry, ...] = (
    LegendEntry("◆", (MOVED_SINK_COLOR,), "limbic sink (moved)"),
    LegendEntry("◆", (CENTRE_SINK_COLOR,), "sink at its central node"),
    LegendEntry("◯", (CENTRAL_COLOR,), "central node (grey ring)"),
    LegendEntry("━", (OFFSET_COLOR,), "how far a sink moved"),
    LegendEntry("━", tuple(c for _, c in SORTIE_COLORS[:2]), "best route, a colour per sortie"),
    LegendEntry("┃", (DROP_COLOR,), "drop line down to a sink"),
    LegendEntry("━", (BASELINE_COLOR,), "central-sink route (grey)"),
    LegendEntry("━", (CURRENT_COLOR,), "current route (light blue)"),
    LegendEntry("━", (REPLAY_COLOR,), "replayed route (Replay)"),
    LegendEntry("━", (PICK_COLOR,), "route via picked sinks"),
    LegendEntry("■", (BASE_COLOR,), "base station"),
    LegendEntry("■", (SITE_COLOR,), "launch site (brown box)"),
    LegendEntry("┅", (DRIVE_COLOR,), "UAV driven between sites"),
    LegendEntry("●", tuple(tuple(int(v) for v in c) for c in cluster_palette(3)), "sensors, by cluster"),
)
"""The scene's glyphs, in the order the legend lists them."""
OVER_BATTERY_ENTRY = LegendEntry("┅", OVER_BATTERY_COLORS, "sortie over the usable battery")
"""Listed after the route's line only while the drawn route has such a sortie."""


WIND_ENTRY = LegendEntry("→", (WIND_COLOR,), "wind: where the air goes")
"""Listed while the scenario has a wind (the arrow's label says how strong and from where)."""
NO_FLY_ENTRY = LegendEntry("■", (NO_FLY_COLOR,), "no-fly zone, up to flight height")
"""Listed while the scenario has no-fly zones (the route bends around them)."""
WHILE_SITES = ("launch site (brown box)", "UAV driven between sites")
"""Listed only while the scenario has launch sites."""
WHILE_REPLAY = ("replayed route (Replay)",)
"""Listed only while this tab replays an earlier epoch."""
WHILE_PICK = ("route via picked sinks",)
"""Listed only while this tab shows a route through picked sinks."""


def entries(
    over_battery: bool,
    wind: bool = False,
    no_fly: bool = False,
    preference: bool = False,
    sites: bool = True,
    replay: bool = True,
    pick: bool = True,
) -> tuple[LegendEntry, ...]:
    """The legend's entries: those the scene draws now. With ``over_battery`` the warning line follows the
    route's; the launch sites' lines with ``sites``, the replayed and picked routes' while this tab shows
    them; ``wind``, ``no_fly`` and ``preference`` (the sink candidates coloured by the CHP's Q-values) add
    their lines at the end."""
    hidden = (() if sites else WHILE_SITES) + (() if replay else WHILE_REPLAY) + (() if pick else WHILE_PICK)
    out = tuple(e for e in ENTRIES if e.text not in hidden)
    if over_battery:
        at = next(i for i, e in enumerate(out) if e.text.startswith("best route")) + 1
        out = (*out[:at], OVER_BATTERY_ENTRY, *out[at:])
    return (
        *out,
        *((WIND_ENTRY,) if wind else ()),
        *((NO_FLY_ENTRY,) if no_fly else ()),
        *((PREFERENCE_ENTRY,) if preference else ()),
    )


class TabLegend:
    """The legend in this tab's part of the top panel.

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared top panel's tab.
        shown: whether it starts shown (the tab's ``ViewOptions.show_legend``).
    """

    def __init__(self, gui: viser.GuiApi, shown: bool = True) -> None:
        self.html: viser.GuiHtmlHandle = gui.add_html(legend_html(ENTRIES), order=-290.0, visible=shown)
        self.over_battery = False
        """Whether the legend lists the over-battery sorties' line."""
        self.listed: tuple[bool, ...] | None = None
        """The flags of ``entries`` listed now (None: all lines, until the first ``show``)."""
        self.preference = False
        """Whether the legend lists the CHP preference's colour scale."""
        self.count = len(ENTRIES)
        """How many entries it lists (the top panel's height follows)."""

    def show(
        self,
        shown: bool,
        over_battery: bool = False,
        wind: bool = False,
        no_fly: bool = False,
        preference: bool = False,
        sites: bool = True,
        replay: bool = True,
        pick: bool = True,
    ) -> None:
        if self.html.visible != shown:
            self.html.visible = shown
        listed = (over_battery, wind, no_fly, preference, sites, replay, pick)
        if listed != self.listed:
            self.listed = listed
            self.over_battery, self.preference = over_battery, preference
            lines = entries(*listed)
            self.count = len(lines)
            self.html.content = legend_html(lines)
