"""``TabViews``: one ``TabView`` per connected browser tab, plus what they share (the Side by side and Front
tabs)."""

from __future__ import annotations

import sys
import threading

import viser

from core.game.events import Snapshot
from dashboard.baseline import CentralBaseline
from dashboard.comparisons import Comparison
from dashboard.panel.results import FloatingPanels
from dashboard.scene_paths import UAV_MODEL
from dashboard.tab_texts import layer_visibility
from dashboard.tab_view.front_view import FrontSweep
from dashboard.tab_view.side_by_side import SideBySide
from dashboard.tab_view.tab import SharedTabs, TabView
from dashboard.view_options import ViewOptions


class TabViews:
    """One ``TabView`` per connected browser tab, plus what they share (breakdown, side-by-side figure).

    Args:
        server: the viser server.
        app: the dashboard (``latest``, ``trainer.timeline``, ``scene``: the shared ``SceneView``).
        view_tab: the panel's View tab (each tab's own toggles go in it).
        comparison_tab: the "Limbic vs central" tab (each tab's scene choice and downloads go in it).
        panels: the floating panels: each tab's legend goes under the headline; Replay, Pick a sink, Per
            cluster, Side by side and Front are added to the results panel; each tab places them for its page.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        app,
        view_tab: viser.GuiTabHandle,
        comparison_tab: viser.GuiTabHandle,
        panels: FloatingPanels,
    ) -> None:
        self.server, self.app, self.panels = server, app, panels
        results_panel = panels.results
        replay_tab = results_panel.add_tab("Replay", viser.Icon.PLAYER_TRACK_PREV)
        pick_tab = results_panel.add_tab("Pick a sink", viser.Icon.HAND_CLICK)
        clusters_tab = results_panel.add_tab("Per cluster", viser.Icon.TABLE)
        with results_panel.add_tab("Side by side", viser.Icon.COLUMNS):
            self.side_by_side = SideBySide(server.gui)
        front_tab = results_panel.add_tab("Front", viser.Icon.CHART_DOTS)
        with front_tab:
            self.front = FrontSweep(server.gui, app)
        self.shared_tabs = SharedTabs(
            view_tab, comparison_tab, replay_tab, pick_tab, clusters_tab, front_tab, panels.top_tab, panels
        )
        self._lock = threading.Lock()
        self._tabs: dict[int, TabView] = {}
        self._preferences_asked = False
        """Whether the trainer was last told that some tab colours the candidates by the CHP's Q-values."""
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    @property
    def tabs(self) -> list[TabView]:
        with self._lock:
            return list(self._tabs.values())

    def default_options(self) -> ViewOptions:
        """A new tab's view settings (and what "Restore view defaults" goes back to): ``ViewOptions``' with
        the UAV model shown and flying or not as the dashboard was started (``DashboardConfig.show_uav``,
        ``fly_uav``)."""
        return ViewOptions(show_uav=self.app.config.show_uav, fly_uav=self.app.config.fly_uav)

    def shared_uav_shown(self) -> bool:
        """Whether any connected tab shows the shared UAV model flying (live, not replaying, not its own copy;
        the others show the parked model, or none).

        The drawing loop moves the shared model only then: each pose update makes every open browser
        redraw its scene, which costs a browser without a GPU about a core."""
        connected = self.server.get_clients()
        return any(
            view.client.client_id in connected
            and layer_visibility(view.options, not view.replay.live, 0)[UAV_MODEL]
            for view in self.tabs
        )

    def aim_cameras(self) -> None:
        """Frame the ground in every open page's scene band (a new area)."""
        for view in self.tabs:
            view.layout.aim(view.options.show_legend)

    def close(self) -> None:
        """Stop a sweep of the front under way (after its point in progress)."""
        self.front.close()

    def tab(self, client_id: int) -> TabView | None:
        with self._lock:
            return self._tabs.get(client_id)

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            view = TabView(
                client, self.app, self.shared_tabs, self.default_options, self.side_by_side, self.front
            )
        except Exception as e:  # a tab that closes while it is being built
            print(f"dashboard: building a tab's own view failed: {e}", file=sys.stderr)
            return
        with self._lock:
            self._tabs[client.client_id] = view

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._tabs.pop(client.client_id, None)

    # ------------------------------------------------------------------ drawing loop

    def refresh(
        self,
        snap: Snapshot | None,
        baseline: CentralBaseline | None,
        dt: float,
        now: float,
        comparison: Comparison | None = None,
    ) -> None:
        """Show the newest comparison (``dashboard.comparisons``) in the shared Side by side tab, then draw
        every tab's own view."""
        if snap is None:
            return
        self.side_by_side.refresh(comparison)
        self.front.refresh(snap, comparison, now)
        connected = self.server.get_clients()
        wanted = any(v.options.chp_preference for v in self.tabs if v.client.client_id in connected)
        if wanted != self._preferences_asked:  # the training thread reads the Q-values only while asked
            self._preferences_asked = wanted
            self.app.trainer.report_preferences(wanted)
        for view in self.tabs:
            if view.client.client_id not in connected:
                continue  # closing: its handles are being removed
            try:
                view.refresh(snap, baseline, dt, now)
            except Exception as e:  # one tab's trouble must not stop the others
                print(f"dashboard: tab {view.client.client_id}: {type(e).__name__}: {e}", file=sys.stderr)
