"""The "Side by side" tab, shared by every browser tab: the central-sink route above the game's best, and
the per-cluster breakdown of the saving that the tabs' tables, texts and figures show."""

from __future__ import annotations

import viser

from core.game.compare import Breakdown, cluster_breakdown
from core.game.events import Snapshot
from dashboard.baseline import CentralBaseline
from dashboard.figures import RoutePair, side_by_side_figure


class SideBySide:
    """The shared figure (in ``server.gui``) and what it is drawn from, recomputed when the routes change.

    Args:
        gui: the shared GUI (``server.gui``), inside the Side by side tab.
    """

    def __init__(self, gui: viser.GuiApi) -> None:
        gui.add_markdown(
            "Top: the best tour through every cluster's **central node**; below: the **game's** best "
            "route. The two views are tied: zoom or pan one and the other follows."
        )
        self.figure: viser.GuiPlotlyHandle = gui.add_plotly(side_by_side_figure(None), aspect=1.1)
        self.breakdown: Breakdown | None = None
        """The game's best route against the central-sink route, cluster by cluster (None: no baseline)."""
        self.pair: RoutePair | None = None
        """The two routes the figures draw (None: no baseline)."""
        self._key: tuple | None = None

    def refresh(self, snap: Snapshot, baseline: CentralBaseline | None) -> None:
        """Recompute the breakdown and the figure when the best route, the baseline or the UAV changed."""
        key = (
            snap.best_heads.tobytes(),
            snap.best_order.tobytes(),
            id(baseline),
            id(snap.uav),
            snap.scenario.flight_height_m,
            snap.params.uavs,
            snap.params.objective,
        )
        if key != self._key and baseline is not None:
            self._key = key
            s = snap.scenario
            self.breakdown = cluster_breakdown(s, snap.uav, baseline.order, snap.best_heads, snap.best_order)
            self.pair = RoutePair(
                s,
                baseline.order,
                snap.best_heads,
                snap.best_order,
                self.breakdown.central_energy_j,
                self.breakdown.game_energy_j,
                uav=snap.uav,
                uavs=snap.params.uavs,
                objective=snap.params.objective,
            )
            self.figure.figure = side_by_side_figure(self.pair)
        elif baseline is None and self.breakdown is not None:
            self._key, self.breakdown, self.pair = None, None, None
            self.figure.figure = side_by_side_figure(None)
