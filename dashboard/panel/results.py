"""The panels beside the scene: "Limbic vs central" under the controls, two charts floating over the scene."""

from __future__ import annotations

import viser

from core.game.events import Snapshot
from dashboard.baseline import CentralBaseline
from dashboard.charts import energy_figure, utility_figure
from dashboard.panel.controller import Controller
from dashboard.panel.view_tab import ViewTab
from dashboard.panel.widgets import Feedback
from dashboard.texts import comparison_markdown

CHART_WIDTH = 480
"""Two charts side by side fit the scene's part of a 1440 px wide page (1440 - 430 px of panel; D7)."""


class ResultsPanels:
    """The comparison docks under the controls; the two charts float over the lower part of the scene,
    which the camera leaves free (a 7 km x 2 km area fills only the top of a landscape view)."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback, view_tab: ViewTab) -> None:
        self.app, self.feedback, self.view_tab = app, feedback, view_tab
        gui.main_panel.dock_right()
        gui.main_panel.set_width(430)
        self.results_panel: viser.PanelHandle = gui.add_panel()
        self.comparison_tab: viser.GuiTabHandle = self.results_panel.add_tab(
            "Limbic vs central", viser.Icon.SCALE
        )
        """Each browser tab adds its own scene choice (game / central / both) and downloads to it."""
        with self.comparison_tab:
            self.comparison: viser.GuiMarkdownHandle = gui.add_markdown("computing…")
        self.results_panel.dock_below(gui.main_panel)
        self.energy_panel: viser.PanelHandle = gui.add_panel()
        with self.energy_panel.add_tab("Energy per epoch", viser.Icon.CHART_LINE):
            self.energy_chart: viser.GuiPlotlyHandle = gui.add_plotly(energy_figure(None), aspect=0.5)
        self.energy_panel.float(x=12, y=-12, width=CHART_WIDTH, height=330)
        self.utility_panel: viser.PanelHandle = gui.add_panel()
        with self.utility_panel.add_tab("Utility & ε", viser.Icon.CHART_DOTS):
            self.utility_chart: viser.GuiPlotlyHandle = gui.add_plotly(utility_figure(None), aspect=0.5)
        self.utility_panel.float(x=-12, y=-12, width=CHART_WIDTH, height=330)

    def refresh_comparison(
        self, snapshot: Snapshot | None, baseline: CentralBaseline | None, baseline_error: str | None
    ) -> None:
        text = comparison_markdown(snapshot, baseline, baseline_error)
        if text != self.comparison.content:
            self.comparison.content = text

    def refresh_charts(self, snapshot: Snapshot | None, baseline_energy_j: float | None) -> None:
        self.energy_chart.figure = energy_figure(snapshot, baseline_energy_j)
        self.utility_chart.figure = utility_figure(snapshot)
