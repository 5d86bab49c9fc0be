"""The panels over the scene: the headline and legend (top), the charts (bottom left) and "Limbic vs
central" (bottom right), placed for each page's canvas by ``dashboard.layout``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import viser

from core.game.events import SetSensorWeight, Snapshot
from core.game.timeline import Route, Timeline
from core.routing.ledger import Ledger
from dashboard.baseline import CentralBaseline
from dashboard.charts import PLOTLY_SAFE_PURGE_JS, best_energy_steps, energy_figure, utility_figure
from dashboard.comparisons import Comparison
from dashboard.headline import WAITING, headline_markdown
from dashboard.layout import PanelLayout, panel_layout
from dashboard.ledger_texts import ledger_markdown, radio_range_named, radio_range_question
from dashboard.panel.controller import Controller
from dashboard.panel.fields import AskFirst, FieldGroup, TypedField
from dashboard.panel.view_tab import ViewTab
from dashboard.panel.widgets import Feedback
from dashboard.texts import comparison_markdown
from dashboard.viser_internals import run_javascript

TOP_LABEL = "At a glance"
"""The top panel's header (short: a panel's header cuts a long label off)."""
CONTROLS_WIDTH = 430
"""The control panel's column (px); the rest of the page is the canvas the floating panels share."""
DEFAULT_LAYOUT = panel_layout(1440 - CONTROLS_WIDTH - 4, 900)
"""The panels' places before a page has reported its canvas (then ``dashboard.tab_view`` places them for
it): a 1440 x 900 page's."""


@dataclass(frozen=True)
class FloatingPanels:
    """The shared panels that float over the scene; each browser tab places them for its own canvas."""

    gui: viser.GuiApi
    """The GUI they belong to (``server.gui``)."""
    top: viser.PanelHandle
    """The headline, and each tab's legend under it."""
    top_tab: viser.GuiTabHandle
    charts: viser.PanelHandle
    results: viser.PanelHandle


def float_shared(panels: FloatingPanels, layout: PanelLayout) -> None:
    """Place the panels for every page (a page then places them for its own canvas)."""
    panels.top.float(x=layout.top.x, y=layout.top.y, width=layout.top.width)
    panels.charts.float(
        x=layout.charts.x,
        y=-(layout.height - layout.charts.bottom),
        width=layout.charts.width,
        height=layout.charts.height,
    )
    panels.results.float(
        x=-(layout.width - layout.results.right),
        y=-(layout.height - layout.results.bottom),
        width=layout.results.width,
        height=layout.results.height,
    )


class ResultsPanels:
    """The headline (top), the comparison and the charts (bottom) float over the scene; the controls keep
    the right-hand column to themselves."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback, view_tab: ViewTab) -> None:
        self.app, self.feedback, self.view_tab = app, feedback, view_tab
        gui.main_panel.dock_right()
        gui.main_panel.set_width(CONTROLS_WIDTH)
        # The headline first: it is what the audience reads first (and is no tab's: always in view).
        self.top_panel: viser.PanelHandle = gui.add_panel()
        self.top_tab: viser.GuiTabHandle = self.top_panel.add_tab(TOP_LABEL, viser.Icon.BULB)
        """Each browser tab adds its own legend under the headline."""
        with self.top_tab:
            self.headline: viser.GuiMarkdownHandle = gui.add_markdown(headline_markdown(None), order=-300.0)
        self.results_panel: viser.PanelHandle = gui.add_panel()
        self.comparison_tab: viser.GuiTabHandle = self.results_panel.add_tab(
            "Limbic vs central", viser.Icon.SCALE
        )
        """Each browser tab adds its own scene choice (game / central / both) and downloads to it."""
        with self.comparison_tab:
            # First in the tab, before each browser tab's scene choice and downloads: always in view.
            self.ledger: viser.GuiMarkdownHandle = gui.add_markdown(ledger_markdown(None), order=-200.0)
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
                hint="W x the sensors' energy per collection round is added to a route's cost "
                "(0: the paper). Applies to the running game.",
            )
            self.trade_off.add_lines(gui)
            self.confirm_range: viser.GuiButtonHandle = gui.add_button(
                "Confirm: new game with this radio range",
                color="red",
                icon=viser.Icon.ALERT_TRIANGLE,
                visible=False,
            )
            """Shown while a typed radio range waits for the person to confirm it (it discards the game)."""
            self.confirm_range.on_click(self._on_confirm_range)
            self.radio_range.on_draft = self._on_range_draft
            self._range_asked: tuple[float | None] | None = None
            """The range the person was asked to confirm (a 1-tuple; None: none asked)."""
            self.comparison: viser.GuiMarkdownHandle = gui.add_markdown("computing…")
        self._priced_key: tuple | None = None
        self._comparison_key: tuple | None = None
        """What the comparison's text was last written for (the status rate re-asks it)."""
        self._priced: dict[tuple, float] = {}
        self.book: Ledger | None = None
        """The ledger shown (``core.routing.ledger``, priced by ``dashboard.comparisons``)."""
        # The controls keep the whole right-hand column (a panel docked below them would take half its
        # height: viser splits a column 50/50). The headline floats over the top of the scene, the
        # comparison and the charts over its lower part, which the camera leaves free (a 7 km x 2 km area
        # fills only a band of a landscape view).
        # Before the first chart (which sends plotly.js; both are replayed to every new page, in order).
        run_javascript(gui, PLOTLY_SAFE_PURGE_JS)
        self.charts_panel: viser.PanelHandle = gui.add_panel()
        with self.charts_panel.add_tab("Energy per epoch", viser.Icon.CHART_LINE):
            self.energy_chart: viser.GuiPlotlyHandle = gui.add_plotly(energy_figure(None), aspect=0.5)
        with self.charts_panel.add_tab("Utility & ε", viser.Icon.CHART_DOTS):
            self.utility_chart: viser.GuiPlotlyHandle = gui.add_plotly(utility_figure(None), aspect=0.5)
        self.panels = FloatingPanels(gui, self.top_panel, self.top_tab, self.charts_panel, self.results_panel)
        float_shared(self.panels, DEFAULT_LAYOUT)

    def refresh_comparison(
        self,
        snapshot: Snapshot | None,
        baseline: CentralBaseline | None,
        baseline_error: str | None,
        comparison: Comparison | None = None,
    ) -> None:
        """The comparison's text, and the headline and ledger of ``comparison`` (``dashboard.comparisons``:
        priced in the background; None: "computing…" or the central-sink route's error)."""
        key = None
        if snapshot is not None:  # the text prices the best route over its sorties: only when it changed
            s = snapshot
            route = (s.best_heads.tobytes(), s.best_order.tobytes(), s.best_tour_length)
            key = (
                route,
                s.uav,
                s.params,
                id(s.scenario),
                s.scenario.flight_height_m,
                id(baseline),
                baseline_error,
            )
        if key is None or key != self._comparison_key:
            self._comparison_key = key
            text = comparison_markdown(snapshot, baseline, baseline_error)
            if text != self.comparison.content:
                self.comparison.content = text
        self.book = comparison.book if comparison is not None else None
        text = ledger_markdown(self.book, baseline_error or WAITING)
        if text != self.ledger.content:
            self.ledger.content = text
        text = headline_markdown(self.book, baseline_error or WAITING)
        if text != self.headline.content:
            self.headline.content = text

    def _apply_radio_range(self, value: float) -> str:
        """A new range starts a new game: when that discards a game played (finished or in progress), the
        first Enter only asks (``AskFirst``); Enter again on the same value, or Confirm, applies it."""
        radio_range_m = None if value == 0 else float(value)
        what = radio_range_named(radio_range_m)
        asked, self._range_asked = self._range_asked, None
        self.confirm_range.visible = False
        question = radio_range_question(self.app.latest, what)
        if question is not None and asked != (radio_range_m,):
            self.app.check_radio_range(radio_range_m)  # a range refused is refused at once, not asked
            self._range_asked = (radio_range_m,)
            self.confirm_range.visible = True
            raise AskFirst(question)
        return self.app.set_radio_range(radio_range_m)

    def _on_range_draft(self, draft: str) -> None:
        """Another value typed after the question: the question is dropped."""
        if self._range_asked is not None:
            self._range_asked = None
            self.confirm_range.visible = False

    def _on_confirm_range(self, event: viser.GuiEvent) -> None:
        self.trade_off.commit([self.radio_range], event)

    def _apply_sensor_weight(self, value: float) -> str:
        game = dataclasses.replace(self.app.settings.game, sensor_weight=float(value))  # validates; names it
        self.app.update_settings(game=game)
        self.app.post(SetSensorWeight(float(value)))
        return f"Sensor weight W = {value:g} applied to the running game: its routes are re-priced."

    def _route_energy(self, snapshot: Snapshot, route: Route) -> float:
        """A best route's energy over its sorties under the snapshot's UAV, height and fleet (cached: the
        chart prices every best route of the game at each redraw, and a split is O(K^2))."""
        p = snapshot.params
        key = (snapshot.uav, snapshot.scenario.flight_height_m, p.uavs, p.objective)
        if self._priced_key != key:
            self._priced_key, self._priced = key, {}
        route_key = (route.epoch, route.tour_length, route.heads.tobytes(), route.order.tobytes())
        if route_key not in self._priced:
            self._priced[route_key] = snapshot.route_energy_j(route.heads, route.order, route.tour_length)
        return self._priced[route_key]

    def show_game_params(self, radio_range_m: float | None, sensor_weight: float) -> None:
        """Show the settings in force (a resumed run brings its own)."""
        self.radio_range.show(float(radio_range_m or 0.0))
        self.sensor_weight.show(float(sensor_weight))

    def refresh_charts(
        self,
        snapshot: Snapshot | None,
        baseline_energy_j: float | None,
        game: int = 0,
        timeline: Timeline | None = None,
    ) -> None:
        steps = None
        if snapshot is not None and timeline is not None:
            # The timeline may already hold a newer epoch, or (just after a reset) another game: use it only
            # up to the snapshot's epoch, and only if its best route there is the snapshot's.
            routes = [r for r in timeline.best_routes() if r.epoch <= snapshot.epoch]
            if (
                routes
                and np.array_equal(routes[-1].heads, snapshot.best_heads)
                and np.array_equal(routes[-1].order, snapshot.best_order)
            ):
                steps = best_energy_steps(routes, lambda r: self._route_energy(snapshot, r))
        self.energy_chart.figure = energy_figure(snapshot, baseline_energy_j, game=game, best_steps=steps)
        self.utility_chart.figure = utility_figure(snapshot, game=game)
