"""The "Download a figure" folder of one browser tab: the 3D view as this tab draws it (PNG), the route maps
with the per-cluster table (SVG or PDF), and the running game's replay as one self-contained HTML file
(``core.runs.replay_html``), sent to this tab alone."""

from __future__ import annotations

import io

import numpy as np
import viser

from core.game.timeline import Route
from core.runs.replay_html import game_from_timeline, replay_html, sample_epochs
from dashboard.figures import comparison_document
from dashboard.tab_view.side_by_side import SideBySide


class Downloads:
    """The download buttons and their message line (in ``client.gui``).

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared "Limbic vs central" tab.
        client: the browser tab (it renders the PNG and receives the files).
        shared: the shared comparison (the route pair and the breakdown the figures draw).
        app: the dashboard (``latest``, ``trainer.timeline``, ``baseline``), for the replay; None: no replay.
    """

    def __init__(self, gui: viser.GuiApi, client: viser.ClientHandle, shared: SideBySide, app=None) -> None:
        self.client, self.shared, self.app = client, shared, app
        with gui.add_folder("Download a figure", expand_by_default=False, order=-99.0):
            self.png: viser.GuiButtonHandle = gui.add_button(
                "Download the 3D view (PNG)", icon=viser.Icon.PHOTO
            )
            self.svg: viser.GuiButtonHandle = gui.add_button(
                "Download route maps + table (SVG)", icon=viser.Icon.FILE_VECTOR
            )
            self.pdf: viser.GuiButtonHandle = gui.add_button(
                "Download route maps + table (PDF)", icon=viser.Icon.FILE_TEXT
            )
            self.replay: viser.GuiButtonHandle = gui.add_button(
                "Replay as HTML (opens offline)", icon=viser.Icon.PLAYER_PLAY, disabled=app is None
            )
            self.message: viser.GuiMarkdownHandle = gui.add_markdown("")
        self.png.on_click(lambda e: self._download_png())
        self.svg.on_click(lambda e: self._download_figure("svg"))
        self.pdf.on_click(lambda e: self._download_figure("pdf"))
        self.replay.on_click(lambda e: self._download_replay())

    def _download_png(self) -> None:
        try:
            from PIL import Image

            image = self.client.get_render(height=900, width=1440, transport_format="png", timeout=20.0)
            out = io.BytesIO()
            Image.fromarray(np.asarray(image)).save(out, format="PNG")
            self.client.send_file_download("uav-wsn-scene.png", out.getvalue(), save_immediately=True)
            self.message.content = "3D view sent (PNG, 1440 × 900)."
        except Exception as e:
            self.message.content = f"3D view not exported: {type(e).__name__}: {e}"

    def _download_figure(self, fmt: str) -> None:
        pair, breakdown = self.shared.pair, self.shared.breakdown
        if pair is None:
            self.message.content = "Not yet: the central-sink route is still being computed."
            return
        try:
            data = comparison_document(pair, breakdown, fmt)
        except Exception as e:
            self.message.content = f"Figure not exported: {type(e).__name__}: {e}"
            return
        stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in pair.scenario.name)
        self.client.send_file_download(f"{stem}-limbic-vs-central.{fmt}", data, save_immediately=True)
        self.message.content = f"Figure sent ({fmt.upper()}, {len(data) / 1024:,.0f} KiB)."

    def _download_replay(self) -> None:
        snap, timeline = self.app.latest, self.app.trainer.timeline
        if snap is None or not timeline.best_routes():
            self.message.content = "Not yet: the game has no route to replay."
            return
        try:
            scenario = snap.scenario
            baseline = self.app.baseline.result(scenario, snap.params.radio_range_m)
            central = None
            if baseline is not None:
                central = Route(0, baseline.heads, baseline.order, float(baseline.tour_length))
            game = game_from_timeline(
                timeline, scenario, uav=snap.uav, params=snap.params, central=central, name=scenario.name
            )
            data = replay_html(game).encode("utf-8")
        except Exception as e:
            self.message.content = f"Replay not exported: {type(e).__name__}: {e}"
            return
        stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in scenario.name)
        self.client.send_file_download(f"{stem}-replay.html", data, save_immediately=True)
        frames = len(sample_epochs(game.routes[0].epoch, game.last_epoch))
        central_note = "" if central is not None else "; the central-node route was not known yet"
        self.message.content = (
            f"Replay sent (HTML, {frames} frames, epochs {game.routes[0].epoch} to {game.last_epoch}, "
            f"{len(data) / 1e6:,.1f} MB{central_note})."
        )
