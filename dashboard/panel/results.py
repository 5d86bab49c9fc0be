"""The panels beside the scene: "Limbic vs central" under the controls, two charts floating over the scene."""

from __future__ import annotations

import dataclasses

import viser
import viser._messages as viser_messages

from core.game.events import SetSensorWeight, Snapshot
from core.game.ledger import Ledger, ledger
from dashboard.baseline import CentralBaseline
from dashboard.charts import PLOTLY_SAFE_PURGE_JS, energy_figure, utility_figure
from dashboard.ledger_texts import ledger_markdown
from dashboard.panel.controller import Controller
from dashboard.panel.fields import FieldGroup, TypedField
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
            self.ledger: viser.GuiMarkdownHandle = gui.add_markdown(ledger_markdown(None))
            self.trade_off = FieldGroup(feedback)
            game = app.settings.game
            self.radio_range: TypedField[float] = self.trade_off.add(
                gui,
                "radio_range_m",
                "Radio range (m, 0 = none)",
                float(game.radio_range_m or 0.0),
                self._apply_radio_range,
                hint="Only a node that reaches every member of its cluster may be its sink. "
                "A new range starts a new game (it changes the CHP's choices).",
            )
            self.sensor_weight: TypedField[float] = self.trade_off.add(
                gui,
                "sensor_weight",
                "Sensor weight W",
                float(game.sensor_weight),
                self._apply_sensor_weight,
                hint="W x the sensors' energy per round is added to a route's cost (0: the paper). "
                "Applies to the running game.",
            )
            self.trade_off.add_lines(gui)
            self.comparison: viser.GuiMarkdownHandle = gui.add_markdown("computing…")
        self._ledger_key: tuple | None = None
        self.book: Ledger | None = None
        """The ledger shown (``core.game.ledger``), recomputed when the route, UAV or parameters change."""
        self.results_panel.dock_below(gui.main_panel)
        # Before the first chart (which sends plotly.js; both are replayed to every new page, in order).
        gui._websock_interface.queue_message(  # noqa: SLF001 (viser has no public "run this script")
            viser_messages.RunJavascriptMessage(source=PLOTLY_SAFE_PURGE_JS)
        )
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
        text = ledger_markdown(self._ledger(snapshot, baseline), baseline_error or "computing…")
        if text != self.ledger.content:
            self.ledger.content = text

    def _ledger(self, snap: Snapshot | None, baseline: CentralBaseline | None) -> Ledger | None:
        if snap is None or baseline is None:
            return None
        key = (
            snap.best_heads.tobytes(),
            snap.best_order.tobytes(),
            snap.uav,
            snap.params,
            snap.scenario.flight_height_m,
            id(baseline),
        )
        if key != self._ledger_key:
            self._ledger_key = key
            self.book = ledger(
                snap.scenario,
                snap.uav,
                snap.params,
                (snap.best_heads, snap.best_order),
                (baseline.heads, baseline.order),
            )
        return self.book

    def _apply_radio_range(self, value: float) -> str:
        return self.app.set_radio_range(None if value == 0 else float(value))

    def _apply_sensor_weight(self, value: float) -> str:
        game = dataclasses.replace(self.app.settings.game, sensor_weight=float(value))  # validates; names it
        self.app.update_settings(game=game)
        self.app.post(SetSensorWeight(float(value)))
        return f"Sensor weight W = {value:g} applied to the running game: its routes are re-priced."

    def show_game_params(self, radio_range_m: float | None, sensor_weight: float) -> None:
        """Show the settings in force (a resumed run brings its own)."""
        self.radio_range.show(float(radio_range_m or 0.0))
        self.sensor_weight.show(float(sensor_weight))

    def refresh_charts(
        self, snapshot: Snapshot | None, baseline_energy_j: float | None, game: int = 0
    ) -> None:
        self.energy_chart.figure = energy_figure(snapshot, baseline_energy_j, game=game)
        self.utility_chart.figure = utility_figure(snapshot, game=game)
