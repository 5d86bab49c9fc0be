"""The View tab's shared part: the legend. Every view setting (layers, the route drawn, the UAV animation,
the height exaggeration) belongs to each browser tab (``dashboard.tab_view`` adds those widgets first)."""

from __future__ import annotations

import viser

from dashboard.panel.controller import Controller
from dashboard.texts import legend_markdown


class ViewTab:
    def __init__(self, gui: viser.GuiApi, app: Controller) -> None:
        self.legend: viser.GuiMarkdownHandle = gui.add_markdown(legend_markdown(500.0))

    def show_grid(self, cell: float, metric: bool) -> None:
        """Say the grid's cell and section of the deployment drawn (a new scenario changes them)."""
        text = legend_markdown(cell, metric)
        if self.legend.content != text:
            self.legend.content = text
