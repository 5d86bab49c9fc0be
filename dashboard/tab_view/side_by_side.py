"""The "Side by side" tab, shared by every browser tab: the central-sink route beside the game's best, and
the per-cluster breakdown of the saving that the tabs' tables, texts and figures show."""

from __future__ import annotations

import viser

from core.game.compare import Breakdown
from dashboard.comparisons import Comparison
from dashboard.figures import RoutePair, side_by_side_aspect, side_by_side_figure


class SideBySide:
    """The shared figure (in ``server.gui``) and what it is drawn from, recomputed when the routes change.

    Args:
        gui: the shared GUI (``server.gui``), inside the Side by side tab.
    """

    def __init__(self, gui: viser.GuiApi) -> None:
        gui.add_markdown(
            "Left: the best tour through every cluster's **central node**; right: the **game's** best "
            "route. The two views are tied: zoom or pan one and the other follows."
        )
        self.figure: viser.GuiPlotlyHandle = gui.add_plotly(
            side_by_side_figure(None), aspect=side_by_side_aspect(None)
        )
        self.breakdown: Breakdown | None = None
        """The game's best route against the central-sink route, cluster by cluster (None: no baseline)."""
        self.pair: RoutePair | None = None
        """The two routes the figures draw (None: no baseline)."""
        self._shown: Comparison | None = None

    def refresh(self, comparison: Comparison | None) -> None:
        """Show ``comparison`` (``dashboard.comparisons``: the best route priced against the central-sink
        route in the background; None: none for this area and central-sink route yet)."""
        if comparison is self._shown:
            return
        self._shown = comparison
        if comparison is None:
            self.breakdown, self.pair = None, None
            self.figure.figure = side_by_side_figure(None)
            return
        self.breakdown, self.pair = comparison.breakdown, comparison.pair
        aspect = side_by_side_aspect(comparison.pair.scenario)
        if self.figure.aspect != aspect:
            self.figure.aspect = aspect
        self.figure.figure = side_by_side_figure(self.pair)
