"""The control panel: one class per tab (its widgets, typed, with their callbacks beside them).

Every element is created on ``server.gui``, so all browser tabs share (and can change) the same state. A
callback never touches the game: it validates the value by building the core's parameter dataclass (whose
``ValueError`` names the field), then asks the ``Controller`` (``controller.py``, which the app implements)
to post a command. A refused value is shown in the tab's message line and as a notification to the browser
that sent it, and nothing is posted, so the current run is untouched. The texts are pure functions in
``dashboard.texts``.
"""

from __future__ import annotations

import viser

from core.game.events import Snapshot
from core.runs.catalogue import RunInfo
from dashboard.baseline import CentralBaseline
from dashboard.comparisons import Comparison
from dashboard.panel.controller import Controller, PanelConfig
from dashboard.panel.fields import LABELS_FOR_FIELDS_JS, ONE_LINE_CSS
from dashboard.panel.learning_tab import LearningTab
from dashboard.panel.mission_tab import MissionTab
from dashboard.panel.results import ResultsPanels
from dashboard.panel.run_tab import RunTab
from dashboard.panel.runs_tab import RunsTab
from dashboard.panel.scenario_tab import ScenarioTab
from dashboard.panel.uav_tab import UavTab
from dashboard.panel.view_tab import ViewTab
from dashboard.panel.widgets import Feedback
from dashboard.texts import status_markdown
from dashboard.training import GameSettings
from dashboard.viser_internals import run_javascript


class ControlPanel:
    """The status block and the tabs on ``server.gui``; the drawing loop calls the ``refresh_*`` methods."""

    def __init__(self, server: viser.ViserServer, app: Controller, config: PanelConfig) -> None:
        gui = server.gui
        self.feedback = feedback = Feedback()
        gui.configure_theme(
            show_share_button=False,
            control_width="large",
            dark_mode=False,
            brand_color=(20, 90, 210),
            show_logo=False,
        )
        gui.set_panel_label("UAV-WSN game: CHP × NOP")
        gui.add_html(ONE_LINE_CSS)
        run_javascript(gui, LABELS_FOR_FIELDS_JS)
        self.status: viser.GuiMarkdownHandle = gui.add_markdown(status_markdown(None))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY):
            self.run = RunTab(gui, app, feedback)
        with tabs.add_tab("Learning", viser.Icon.BRAIN):
            self.learning = LearningTab(gui, app, feedback)
        self.run.on_lr_defaults.append(self.learning.agents["NOP"].show_lr)
        self.run.on_algo.append(self.learning.show_agents)
        with tabs.add_tab("UAV", viser.Icon.DRONE):
            self.uav = UavTab(gui, app, feedback)
        with tabs.add_tab("Scenario", viser.Icon.MAP_2):
            self.scenario = ScenarioTab(gui, app, feedback, config)
        with tabs.add_tab("Mission", viser.Icon.FILE_EXPORT):
            self.mission = MissionTab(gui, server, app, feedback)
        with tabs.add_tab("Runs", viser.Icon.HISTORY):
            self.runs = RunsTab(gui, app, feedback, config)
        self.view_tab: viser.GuiTabHandle = tabs.add_tab("View", viser.Icon.EYE)
        """Each browser tab adds its own toggles to it (``dashboard.tab_view``)."""
        with self.view_tab:
            self.view = ViewTab(gui, app)
        self.results = ResultsPanels(gui, app, feedback, self.view)

    # ------------------------------------------------------------------ drawing-loop side

    def refresh_status(
        self, snapshot: Snapshot | None, build_error: str | None, pending: str | None = None
    ) -> None:
        text = status_markdown(snapshot, build_error, pending)
        if text != self.status.content:
            self.status.content = text

    def refresh_comparison(
        self,
        snapshot: Snapshot | None,
        baseline: CentralBaseline | None,
        baseline_error: str | None,
        comparison: Comparison | None = None,
    ) -> None:
        self.results.refresh_comparison(snapshot, baseline, baseline_error, comparison)

    def refresh_charts(
        self, snapshot: Snapshot | None, baseline_energy_j: float | None, game: int = 0, timeline=None
    ) -> None:
        self.results.refresh_charts(snapshot, baseline_energy_j, game, timeline)

    def refresh_runs(self, runs: list[RunInfo]) -> None:
        self.runs.refresh(runs)

    def sync_height(self, height_m: float) -> None:
        self.uav.sync_height(height_m)

    def sync_wind(self, wind) -> None:
        """Show the game's wind in the UAV tab (a loaded scenario brings its own)."""
        self.uav.show_wind(wind)

    def show_settings(self, settings: GameSettings) -> None:
        """Show a game's run settings (a resumed run brings its own) in the Run and Learning tabs and the
        trade-off fields of the Limbic vs central tab."""
        self.run.show_settings(settings)
        self.learning.show_agents()
        self.uav.show_wind(settings.scenario.wind)
        self.results.show_game_params(settings.game.radio_range_m, settings.game.sensor_weight)

    def refresh_sorties(self, snapshot: Snapshot | None) -> None:
        self.mission.refresh(snapshot)


__all__ = ["ControlPanel", "Controller", "PanelConfig"]
