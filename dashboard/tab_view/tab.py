"""``TabView``: one browser tab's own view, one object per sub-tab, and the drawing loop's step for it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import viser

from core.game.events import Snapshot
from dashboard.baseline import CentralBaseline
from dashboard.panel.results import FloatingPanels
from dashboard.scene_paths import cluster_label
from dashboard.tab_texts import layer_visibility
from dashboard.tab_view.downloads import Downloads
from dashboard.tab_view.front_view import FrontPoints, FrontSweep
from dashboard.tab_view.labels_view import TabLabels
from dashboard.tab_view.layout_view import TabLayout
from dashboard.tab_view.legend_view import ENTRIES, TabLegend
from dashboard.tab_view.node_visibility import SharedNodeVisibility
from dashboard.tab_view.own_live_layer import OwnLiveLayer
from dashboard.tab_view.per_cluster import PerCluster
from dashboard.tab_view.pick_a_sink import PickASink
from dashboard.tab_view.preference_view import PreferenceView
from dashboard.tab_view.replay import Replay
from dashboard.tab_view.scene_choice import SceneChoice
from dashboard.tab_view.side_by_side import SideBySide
from dashboard.tab_view.view_settings import ViewSettings
from dashboard.view_options import ViewOptions

TEXT_HZ = 3.0
"""Most refreshes of the tab's texts (replay, picked route, per-cluster table) per second."""


@dataclass(frozen=True)
class SharedTabs:
    """The shared tabs (``server.gui``) that every browser tab puts its own widgets in."""

    view: viser.GuiTabHandle
    """The panel's View tab: the tab's view settings, first."""
    comparison: viser.GuiTabHandle
    """"Limbic vs central": the scene choice and the downloads, first."""
    replay: viser.GuiTabHandle
    pick: viser.GuiTabHandle
    """Pick a sink."""
    clusters: viser.GuiTabHandle
    """Per cluster."""
    front: viser.GuiTabHandle
    """Front: the point the tab shows, and the front's downloads."""
    top: viser.GuiTabHandle
    """The headline's: the tab's legend goes under it."""
    panels: FloatingPanels
    """The floating panels the tab places for its page."""


class TabView:
    """One browser tab's own widgets, overlay nodes and state (see the package doc).

    Args:
        client: the browser tab.
        app: the dashboard (``latest``, ``scene``: the shared ``SceneView``, ``trainer.timeline``,
            ``baseline``, ``server``).
        tabs: where the tab's widgets go.
        defaults: a new tab's view settings (and what "Restore view defaults" goes back to).
        shared: the shared comparison (breakdown and route pair).
        front: the shared sweep of the sensor weight (the Front tab).
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        app,
        tabs: SharedTabs,
        defaults: Callable[[], ViewOptions],
        shared: SideBySide,
        front: FrontSweep,
    ) -> None:
        self.client, self.app, self.shared = client, app, shared
        self._frame = None
        self._timeline = None
        self._text_at = 0.0
        gui = client.gui
        with tabs.view:  # first in the tab (the shared settings follow)
            self.settings = ViewSettings(gui, defaults)
            self.preference = PreferenceView(gui, client.scene, order=-54.85)
        with tabs.comparison:
            self.scene_choice = SceneChoice(gui, self.settings)
            self.downloads = Downloads(gui, client, shared, app)
        with tabs.replay:
            self.replay = Replay(gui, client.scene, app)
        with tabs.pick:
            self.pick = PickASink(gui, client, app, on_change=self._texts_due)
        with tabs.clusters:
            self.per_cluster = PerCluster(gui, self.settings)
        with tabs.front:
            self.front = FrontPoints(gui, client, front)
        with tabs.top:
            self.legend = TabLegend(gui, self.settings.options.show_legend)
        self.layout = TabLayout(client, tabs.panels, app.scene.camera_pose, len(ENTRIES))
        self.labels = TabLabels(client)
        self.own_live = OwnLiveLayer(self.app.server, client.scene)
        self.visibility = SharedNodeVisibility(client)

    @property
    def options(self) -> ViewOptions:
        """This tab's view settings."""
        return self.settings.options

    def _texts_due(self) -> None:
        self._text_at = 0.0

    # ------------------------------------------------------------------ drawing loop

    def refresh(self, snap: Snapshot, baseline: CentralBaseline | None, dt: float, now: float) -> None:
        frame = self.app.scene.frame
        if frame is None:
            return
        timeline = self.app.trainer.timeline
        if timeline is not self._timeline:  # a new game: back to live, picks released
            self._timeline = timeline
            self.replay.restart()
            self.pick.release_all()
        if frame is not self._frame:  # a new tab, or the shared scene was rebuilt
            self._frame = frame
            self.visibility.send_again_from(now)
            self.replay.overlay.new_frame(frame)
            self.pick.overlay.new_frame(frame)
            self.front.overlay.new_frame(frame)
        else:
            self.visibility.send_again_if_due(now)
        last = timeline.last_epoch
        self.replay.advance(dt, last)
        options, replaying = self.settings.options, not self.replay.live
        self.preference.draw(snap, frame, options.chp_preference)
        wind = snap.scenario.wind
        self.legend.show(
            options.show_legend,
            self.app.scene.over_battery > 0,
            wind is not None and not wind.calm,
            snap.scenario.no_fly is not None,
            preference=self.preference.shown,
            sites=snap.scenario.num_sites > 1,
            replay=replaying,
            pick=self.pick.picked is not None,
        )
        self.layout.legend_entries = self.legend.count
        self.layout.refresh(options.show_legend)
        visibility = layer_visibility(options, replaying, snap.scenario.num_clusters)
        labels = self.labels.refresh(self.app.scene, now)  # those that do not overlap from this camera
        if labels is not None:
            for k in range(snap.scenario.num_clusters):
                visibility[cluster_label(k)] = options.show_labels and k in labels
        self.visibility.apply(visibility)
        frame = self.own_live.draw(snap, baseline, dt, frame, options, replaying)  # at this tab's heights
        point = self.replay.point(timeline)
        self.replay.draw(snap, frame, point)
        self.pick.draw(snap, frame)
        self.front.draw(snap, frame)
        self.own_live.draw_current(snap, frame, options, live=self.replay.live)
        if now - self._text_at >= 1.0 / TEXT_HZ:
            self._text_at = now
            self.replay.refresh_texts(snap, timeline, point, last)
            self.pick.refresh_text(snap, self.shared.breakdown)
            self.per_cluster.refresh(snap, self.shared.breakdown)
