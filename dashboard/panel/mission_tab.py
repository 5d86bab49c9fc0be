"""The Mission tab: export the best route as GeoJSON, waypoint CSV or a QGroundControl plan."""

from __future__ import annotations

import viser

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
