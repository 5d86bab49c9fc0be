"""The Replay tab of one browser tab: scrub or play the game back while training goes on.

The replay keeps the best and the current route of every epoch the game published
(``core.game.timeline``); the replayed route is drawn in this tab alone (purple), and the tab hides its live
route meanwhile (``TabView`` asks ``live``).
"""

from __future__ import annotations

import time

import numpy as np
import viser

from core.game.events import Snapshot
from core.game.timeline import Route, Timeline, TimelinePoint
from dashboard import scene as sb
from dashboard.charts import REPLAY_MARK_JS, replay_mark_js
from dashboard.scene_paths import REPLAY_ROUTE, REPLAY_SINKS
from dashboard.tab_texts import replay_markdown
from dashboard.tab_view.overlays import RouteOverlay
from dashboard.viser_internals import run_javascript

REPLAY_COLOR = (130, 50, 200)
LIVE_SLIDER_S = 2.0
"""Most seconds between two moves of a live slider while the game trains (``Replay._show_live``)."""


class Replay:
    """The Replay tab's widgets (in ``client.gui``), its state and its two overlay nodes.

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared Replay tab.
        scene: the tab's own scene (``client.scene``).
        app: the dashboard (``trainer.timeline``: the epochs recorded so far).
    """

    def __init__(self, gui: viser.GuiApi, scene: viser.SceneApi, app) -> None:
        self.app = app
        self.gui = gui
        self.live = True
        """The scene follows the game (False: it shows ``epoch``)."""
        self.playing = False
        self.epoch = 0.0
        """The epoch replayed (a float: playing back adds a fraction of an epoch at each tick)."""
        self.text: viser.GuiMarkdownHandle = gui.add_markdown("**Live**: the scene follows the game.")
        self.epoch_slider: viser.GuiSliderHandle[int] = gui.add_slider(
            "Epoch", min=0, max=1, step=1, initial_value=0
        )
        self.play: viser.GuiButtonHandle = gui.add_button("Play back from here", icon=viser.Icon.PLAYER_PLAY)
        self.pause: viser.GuiButtonHandle = gui.add_button("Pause playback", icon=viser.Icon.PLAYER_PAUSE)
        self.live_button: viser.GuiButtonHandle = gui.add_button(
            "Live", icon=viser.Icon.PLAYER_TRACK_NEXT, color="green"
        )
        self.speed: viser.GuiSliderHandle[int] = gui.add_slider(
            "Playback speed (epochs/s)", min=10, max=2000, step=10, initial_value=100
        )
        self.route_choice: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Replay draws", ("best route", "current route")
        )
        gui.add_markdown(
            "Scrubbing or playing back changes only this tab; training goes on. The replay keeps the "
            "best and the current route of every epoch the game published."
        )
        self.epoch_slider.on_update(self._on_scrub)
        self.play.on_click(lambda e: self._play())
        self.pause.on_click(lambda e: setattr(self, "playing", False))
        self.live_button.on_click(lambda e: self.go_live())
        self.overlay = RouteOverlay(scene, REPLAY_ROUTE, REPLAY_SINKS, REPLAY_COLOR, 3.5, 2.3)
        self._marked: int | None = None
        """The epoch marked on this tab's energy chart (None: live, no mark)."""
        self._live_shown = (-1, 0.0)
        """(live epoch, time) the slider was last moved to while live."""
        run_javascript(gui, REPLAY_MARK_JS)  # this page only (``gui`` is the tab's own)

    # ------------------------------------------------------------------ callbacks (viser's thread pool)

    def _on_scrub(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # the drawing loop moved the slider (playing back)
            return
        self.live = False
        self.playing = False
        self.epoch = float(min(max(0, self.epoch_slider.value), self.app.trainer.timeline.last_epoch))

    def _play(self) -> None:
        if self.live:
            self.live, self.epoch = False, 0.0  # from live: play the game back from the start
        self.playing = True

    def go_live(self) -> None:
        """Follow the game again."""
        self.live, self.playing = True, False
        self._live_shown = (-1, 0.0)  # the slider jumps to the live epoch at the next refresh

    # ------------------------------------------------------------------ drawing loop

    def restart(self) -> None:
        """A new game: back to live, from the first epoch."""
        self.live, self.playing, self.epoch = True, False, 0.0
        self._live_shown = (-1, 0.0)

    def advance(self, dt: float, last_epoch: int) -> None:
        """Play ``dt`` seconds further at the playback speed; reaching the newest epoch goes live."""
        if self.playing and not self.live:
            self.epoch += dt * float(self.speed.value)
            if self.epoch >= last_epoch:
                self.go_live()

    def point(self, timeline: Timeline) -> TimelinePoint | None:
        """The epoch replayed (None: live)."""
        return None if self.live else timeline.at(int(self.epoch))

    def _show_live(self, last_epoch: int) -> None:
        """Live, the slider shows the live epoch: at once after going live and whenever the game stands
        still, else at most every ``LIVE_SLIDER_S`` seconds. A value pushed just as the person starts typing
        into the slider's number box replaces what they typed (their first key sends its value and ends
        live mode, but a push already on its way lands after it), so pushes while training stay rare."""
        shown, at = self._live_shown
        now = time.monotonic()
        still = last_epoch == shown
        if self.epoch_slider.value != last_epoch and (still or shown < 0 or now - at >= LIVE_SLIDER_S):
            self.epoch_slider.value = last_epoch
            at = now
        self._live_shown = (last_epoch, at)

    def draw(self, snap: Snapshot, frame: sb.SceneFrame, point: TimelinePoint | None) -> None:
        """The replayed route (best or current, as the tab chose) in ``frame``; hidden while live."""
        route: Route | None = None
        if point is not None:
            route = point.best if self.route_choice.value == "best route" else point.current
        key = (
            None
            if route is None
            else (route.epoch, self.route_choice.value, id(frame), snap.scenario.flight_height_m)
        )
        if not self.overlay.changed(key):
            return
        if route is None:
            self.overlay.hide()
            return
        heads, order = np.asarray(route.heads, np.int64), np.asarray(route.order, np.int64)
        self.overlay.show(snap.scenario, frame, heads, order)

    def refresh_texts(
        self, snap: Snapshot, timeline: Timeline, point: TimelinePoint | None, last_epoch: int
    ) -> None:
        """The slider's range and value, the text (the epoch, round, partner, equilibria and energies) and the
        mark of the replayed epoch on this tab's energy chart."""
        if self.epoch_slider.max != max(1, last_epoch):
            self.epoch_slider.max = max(1, last_epoch)
        if self.live:
            self._show_live(last_epoch)
        elif self.epoch_slider.value != int(self.epoch):  # playing back, it follows the replay
            self.epoch_slider.value = int(self.epoch)
        marked = None if self.live else int(self.epoch)
        if marked != self._marked:
            self._marked = marked
            run_javascript(self.gui, replay_mark_js(marked))
        text = replay_markdown(
            point if point is not None else timeline.at(last_epoch), self.live, last_epoch, snap.energy
        )
        if text != self.text.content:
            self.text.content = text
