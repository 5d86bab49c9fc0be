"""The "Front" tab: the UAV-vs-sensors trade-off over the sensor weight W.

The sweep, its progress line and the figure are shared (``server.gui``: one sweep for every page, started
and cancelled from the shared buttons); which point a page shows in its scene, and the figure's downloads,
belong to each browser tab (``client.gui``, ``client.scene``)."""

from __future__ import annotations

import viser

from core.game.events import Snapshot
from core.routing.front import Front, FrontPoint
from core.routing.ledger import Side
from dashboard import scene as sb
from dashboard.comparisons import Comparison
from dashboard.front import (
    CENTRAL_LABEL,
    FRONT_COLOR,
    FrontWorker,
    front_document,
    front_figure,
    front_status,
    point_label,
    settings_key,
)
from dashboard.scene_paths import FRONT_ROUTE, FRONT_SINKS
from dashboard.tab_view.overlays import RouteOverlay

FIGURE_HZ = 1.0
"""Most redraws of the shared figure per second (plotly figures are sent whole)."""
NO_POINT = "(none)"
FIGURE_ASPECT = 0.6
"""The figure's height over its width (viser's ``aspect``)."""
ORDER = {"intro": 1.0, "sweep": 2.0, "cancel": 3.0, "status": 4.0, "choice": 5.0, "figure": 6.0, "files": 7.0}
"""The tab's rows, shared and per-tab widgets together: the controls, the figure, the files."""
FRONT_RGB = tuple(int(FRONT_COLOR[i : i + 2], 16) for i in (1, 3, 5))


class FrontSweep:
    """The shared part: the buttons, the progress line, the figure, and the worker that sweeps.

    Args:
        gui: the shared GUI (``server.gui``), inside the Front tab.
        app: the dashboard (``latest``, ``config.seed``).
        worker: the sweep's thread (default: a ``FrontWorker`` with the dashboard's seed).
    """

    def __init__(self, gui: viser.GuiApi, app, worker: FrontWorker | None = None) -> None:
        self.app = app
        self.worker = worker or FrontWorker(seed=int(getattr(app.config, "seed", 0)))
        gui.add_markdown(
            "Each point: the route minimising UAV energy + **W** × the sensors' radio energy per "
            "collection round (the classical reference). W = 0 is the paper's objective.",
            order=ORDER["intro"],
        )
        self.sweep: viser.GuiButtonHandle = gui.add_button(
            "Sweep W", icon=viser.Icon.CHART_DOTS, order=ORDER["sweep"]
        )
        self.cancel: viser.GuiButtonHandle = gui.add_button(
            "Cancel the sweep", icon=viser.Icon.X, disabled=True, order=ORDER["cancel"]
        )
        self.status: viser.GuiMarkdownHandle = gui.add_markdown(
            front_status(self.worker.state), order=ORDER["status"]
        )
        self.figure: viser.GuiPlotlyHandle = gui.add_plotly(
            front_figure(None), aspect=FIGURE_ASPECT, order=ORDER["figure"]
        )
        self.sweep.on_click(lambda e: self._on_sweep())
        self.cancel.on_click(lambda e: self._say(self.worker.cancel()))
        self._said: str | None = None
        self._figure_key: tuple | None = None
        self._figure_at = -1e9
        self.game: Side | None = None
        """The running game's best route on both sides (the ledger's, priced in the background)."""

    @property
    def front(self) -> Front | None:
        return self.worker.state.front

    # ------------------------------------------------------------------ callbacks (viser's thread pool)

    def _on_sweep(self) -> None:
        snap = self.app.latest
        if snap is None:
            self._say("Not yet: the game is being built.")
            return
        self._say(self.worker.start(snap.scenario, snap.uav, snap.params))

    def _say(self, text: str) -> None:
        self._said = text
        self.status.content = text

    # ------------------------------------------------------------------ drawing loop

    def refresh(self, snap: Snapshot, comparison: Comparison | None, now: float) -> None:
        """The progress line at once; the figure (with the game's point) at most ``FIGURE_HZ`` a second."""
        state = self.worker.state
        text = front_status(state, settings_key(snap.scenario, snap.uav, snap.params))
        if text != self.status.content:
            self.status.content = text
        if self.cancel.disabled == state.running:
            self.cancel.disabled = not state.running
        game = comparison.book.game if comparison is not None else None
        self.game = game
        key = (
            id(state.front),
            None if game is None else (game.uav_j, game.lifetime_rounds),
        )
        if key != self._figure_key and now - self._figure_at >= 1.0 / FIGURE_HZ:
            self._figure_key, self._figure_at = key, now
            self.figure.figure = front_figure(state.front, game)

    def close(self) -> None:
        self.worker.close()


class FrontPoints:
    """One browser tab's part: "Show point" (that point's route and sinks in this tab's scene, teal) and
    the figure's downloads.

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared Front tab.
        client: the browser tab (its scene draws the route; it receives the files).
        shared: the shared sweep (the front, the game's point).
    """

    def __init__(self, gui: viser.GuiApi, client: viser.ClientHandle, shared: FrontSweep) -> None:
        self.client, self.shared = client, shared
        self.choice: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Show point",
            (NO_POINT,),
            initial_value=NO_POINT,
            disabled=True,
            hint="Draw that point's route and sinks in teal, in this browser tab's scene only.",
            order=ORDER["choice"],
        )
        with gui.add_folder("Download the front", expand_by_default=False, order=ORDER["files"]):
            self.buttons = {
                fmt: gui.add_button(f"Download the front ({fmt.upper()})", icon=viser.Icon.DOWNLOAD)
                for fmt in ("png", "svg", "pdf")
            }
            self.message: viser.GuiMarkdownHandle = gui.add_markdown("")
        for fmt, button in self.buttons.items():
            button.on_click(lambda e, fmt=fmt: self._download(fmt))
        self.choice.on_update(lambda e: self.overlay.redraw())
        self.overlay = RouteOverlay(client.scene, FRONT_ROUTE, FRONT_SINKS, FRONT_RGB, 3.0, 2.6)
        self._front: Front | None = None
        self._options: dict[str, FrontPoint] = {}

    def options(self, front: Front | None) -> dict[str, FrontPoint]:
        """The dropdown's choices for ``front``: every swept point (ascending W), then the central nodes."""
        out: dict[str, FrontPoint] = {}
        if front is not None:
            for p in front.points:
                out.setdefault(point_label(p), p)
            if front.central is not None:
                out[CENTRAL_LABEL] = front.central
        return out

    @property
    def shown(self) -> FrontPoint | None:
        """The point this tab shows (None: none)."""
        return self._options.get(self.choice.value)

    def _download(self, fmt: str) -> None:
        front = self.shared.front
        if front is None:
            self.message.content = "Not yet: press Sweep W first."
            return
        try:
            data = front_document(front, self.shared.game, fmt)
        except Exception as e:
            self.message.content = f"Front not exported: {type(e).__name__}: {e}"
            return
        self.client.send_file_download(f"uav-wsn-front.{fmt}", data, save_immediately=True)
        self.message.content = f"Front sent ({fmt.upper()}, {len(data) / 1024:,.0f} KiB)."

    def draw(self, snap: Snapshot, frame: sb.SceneFrame) -> None:
        """Follow a new front (the dropdown's choices), then draw the chosen point's route; hidden without."""
        front = self.shared.front
        if front is not self._front:
            self._front = front
            self._options = self.options(front)
            keep = self.choice.value if self.choice.value in self._options else NO_POINT
            self.choice.options = (NO_POINT, *self._options)
            self.choice.value = keep
            self.choice.disabled = not self._options
            self.overlay.redraw()
        point, swept_for = self.shown, self.shared.worker.state.key
        fits = point is not None and swept_for is not None and swept_for[0] == id(snap.scenario.positions)
        key = (id(point), id(frame), snap.scenario.flight_height_m) if fits else None
        if not self.overlay.changed(key):
            return
        if point is None or key is None:
            self.overlay.hide()
            return
        self.overlay.show(snap.scenario, frame, point.heads, point.order)
