"""The Mission tab: the best route's sorties, and its export as GeoJSON, waypoint CSV or a QGroundControl
plan."""

from __future__ import annotations

import viser

from core.game.events import Snapshot
from core.missions.routes import ExportError, sorties_from_result
from core.model.radio import sink_candidates
from core.model.sorties import cluster_reach
from core.results import RouteResult
from dashboard.ledger_texts import reach_markdown, sorties_markdown, way_home_markdown
from dashboard.panel.controller import Controller
from dashboard.panel.widgets import Feedback


class MissionTab:
    def __init__(
        self, gui: viser.GuiApi, server: viser.ViserServer, app: Controller, feedback: Feedback
    ) -> None:
        self.server, self.app, self.feedback = server, app, feedback
        self.export_format: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Export format", ("geojson", "csv", "plan")
        )
        self.export_plan: viser.GuiButtonHandle = gui.add_button(
            "Export plan (best route)", icon=viser.Icon.DOWNLOAD
        )
        self.export_plan.on_click(self._on_export)
        gui.add_markdown(
            "GeoJSON / waypoint CSV work for every scenario; a QGroundControl .plan needs a "
            "geo-referenced one (sensors loaded with lat/lon)."
        )
        self.message: viser.GuiMarkdownHandle = gui.add_markdown("")
        self.sorties: viser.GuiMarkdownHandle = gui.add_markdown("**Best route:** none yet")
        """The best route's sorties, in the colours the scene draws them (``refresh``)."""
        self.way_home: viser.GuiMarkdownHandle = gui.add_markdown("")
        """Each sortie's way home: the battery left, the energy home and the margin (``refresh``)."""
        self._sorties_key: tuple | None = None

    def refresh(self, snap: Snapshot | None) -> None:
        """List the best route's sorties (as the result and the exports have them) when it changed."""
        if snap is None:
            return
        key = (snap.best_heads.tobytes(), snap.best_order.tobytes(), snap.uav, snap.params, snap.scenario)
        if key == self._sorties_key:
            return
        self._sorties_key = key
        result = RouteResult.from_snapshot(snap)
        reach = ""
        if not result.feasible and snap.scenario.has_base:
            mask = sink_candidates(snap.scenario, snap.params.radio_range_m).mask
            reach = reach_markdown(cluster_reach(snap.scenario, snap.uav, mask), snap.scenario)
        text = sorties_markdown(result, reach)
        if text != self.sorties.content:
            self.sorties.content = text
        home = ""
        if snap.scenario.has_base:  # the sorties as the exports fly them, each with its way home
            try:
                routes = sorties_from_result(result.to_dict(), snap.scenario, snap.uav)
                home = way_home_markdown(routes, snap.scenario)
            except (ExportError, ValueError) as e:
                home = f"The way home: cannot be worked out ({e})."
        if home != self.way_home.content:
            self.way_home.content = home

    def _on_export(self, event: viser.GuiEvent) -> None:
        try:
            filename, data = self.app.export_plan(self.export_format.value)
        except ValueError as e:
            self.feedback.report(self.message, str(e), event)
            return
        if event.client is not None:
            event.client.send_file_download(filename, data, save_immediately=True)
        else:
            self.server.send_file_download(filename, data, save_immediately=True)
        self.message.content = f"Exported **{filename}** ({len(data):,} bytes)."
