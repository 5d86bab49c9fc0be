"""What each browser tab has to itself: its view settings, a replay of the game, sinks picked by hand, the
sort of the per-cluster table, and figure downloads.

The shared scene (``dashboard.scene_view``) is drawn once for every tab. A ``TabView`` adds, for its own tab
only, ``client.gui`` widgets (placed inside the shared panels' tabs, which viser allows) and ``client.scene``
overlay nodes: the replayed route (purple) and the hand-picked route (orange). It also sets the visibility of
the shared nodes in its own tab (``dashboard.tab_texts.layer_visibility``), so a presenter's toggles never
change what the audience sees, and a tab that replays hides the live route. Nothing here changes the game:
a page without the control token (``dashboard.access``) can use all of it.

The computations are the core's: ``core.game.timeline`` (the replay), ``core.game.compare`` (the hand-picked
route, the per-cluster breakdown); the drawing loop calls ``TabViews.refresh``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import sys
import threading

import numpy as np
import viser
import viser._messages as viser_messages

from core.game.compare import Breakdown, PickedRoute, cluster_breakdown, route_for_sinks
from core.game.events import Snapshot
from core.game.timeline import Route
from core.routing.objective import RouteObjective
from dashboard import scene as sb
from dashboard.baseline import CentralBaseline
from dashboard.figures import RoutePair, comparison_document, side_by_side_figure
from dashboard.scene_view import SceneView, ViewOptions
from dashboard.tab_texts import (
    OWN_LIVE_PREFIX,
    ROUTE_CHOICES,
    SHOW_CHOICES,
    SORTS,
    TabOptions,
    breakdown_markdown,
    layer_visibility,
    live_visibility,
    nearest_sensor,
    pick_markdown,
    replay_markdown,
    toggle_pick,
)

REPLAY_COLOR = (130, 50, 200)
PICK_COLOR = (245, 130, 0)
CURRENT_COLOR = (140, 180, 240)
TEXT_HZ = 3.0
# When a tab sends its visibility of the shared nodes again after they were (re)built, in seconds, and then
# how often: see ``TabView.refresh``.
RESEND_AFTER_S = (1.0, 2.0, 4.0, 7.0, 11.0, 16.0, 22.0, 30.0)
RESEND_EVERY_S = 30.0


def _empty_segments() -> np.ndarray:
    return np.zeros((1, 2, 3), np.float32)


def _set_visible(handle, visible: bool) -> None:
    if handle.visible != visible:
        handle.visible = visible


def _send(client: viser.ClientHandle, message: object) -> None:
    """A message to this one tab (viser's handles only broadcast)."""
    with contextlib.suppress(Exception):  # a tab that just closed
        client._websock_connection.queue_message(message)  # noqa: SLF001


class TabViews:
    """One ``TabView`` per connected browser tab, plus what they share (breakdown, side-by-side figure).

    Args:
        server: the viser server.
        app: the dashboard (``latest``, ``trainer.timeline``, ``scene``: the shared ``SceneView``).
        view_tab: the panel's View tab (each tab's own toggles go in it).
        comparison_tab: the "Limbic vs central" tab (each tab's scene choice and downloads go in it).
        results_panel: the panel holding the comparison; Replay, Pick a sink, Per cluster and Side by side
            are added to it.
    """

    def __init__(self, server: viser.ViserServer, app, view_tab, comparison_tab, results_panel) -> None:
        self.server, self.app = server, app
        self.view_tab, self.comparison_tab = view_tab, comparison_tab
        self.replay_tab = results_panel.add_tab("Replay", viser.Icon.PLAYER_TRACK_PREV)
        self.pick_tab = results_panel.add_tab("Pick a sink", viser.Icon.HAND_CLICK)
        self.clusters_tab = results_panel.add_tab("Per cluster", viser.Icon.TABLE)
        with results_panel.add_tab("Side by side", viser.Icon.COLUMNS):
            server.gui.add_markdown(
                "Top: the best tour through every cluster's **central node**; below: the **game's** best "
                "route. The two views are tied: zoom or pan one and the other follows."
            )
            self.side_by_side: viser.GuiPlotlyHandle = server.gui.add_plotly(
                side_by_side_figure(None), aspect=1.1
            )
        self._lock = threading.Lock()
        self._tabs: dict[int, TabView] = {}
        self.breakdown: Breakdown | None = None
        self.pair: RoutePair | None = None
        self._shared_key: tuple | None = None
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    @property
    def tabs(self) -> list[TabView]:
        with self._lock:
            return list(self._tabs.values())

    def default_options(self) -> TabOptions:
        """A new tab's view settings (and what "Restore view defaults" goes back to): ``TabOptions``' with
        the UAV model shown and flying or not as the dashboard was started (``DashboardConfig.show_uav``,
        ``fly_uav``)."""
        return TabOptions(show_uav=self.app.config.show_uav, fly_uav=self.app.config.fly_uav)

    def shared_uav_shown(self) -> bool:
        """Whether any connected tab shows the shared UAV model flying (live, not replaying, not its own copy;
        the others show the parked model, or none).

        The drawing loop moves the shared model only then: each pose update makes every open browser
        redraw its scene, which costs a browser without a GPU about a core."""
        connected = self.server.get_clients()
        return any(
            view.client.client_id in connected
            and layer_visibility(view.options, not view.live, 0)["/uav/model"]
            for view in self.tabs
        )

    def tab(self, client_id: int) -> TabView | None:
        with self._lock:
            return self._tabs.get(client_id)

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            view = TabView(self, client)
        except Exception as e:  # a tab that closes while it is being built
            print(f"dashboard: building a tab's own view failed: {e}", file=sys.stderr)
            return
        with self._lock:
            self._tabs[client.client_id] = view

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._tabs.pop(client.client_id, None)

    # ------------------------------------------------------------------ drawing loop

    def refresh(self, snap: Snapshot | None, baseline: CentralBaseline | None, dt: float, now: float) -> None:
        """Update the shared breakdown and figure when the routes change, then every tab's own view."""
        if snap is None:
            return
        key = (
            snap.best_heads.tobytes(),
            snap.best_order.tobytes(),
            id(baseline),
            id(snap.uav),
            snap.scenario.flight_height_m,
            snap.params.uavs,
            snap.params.objective,
        )
        if key != self._shared_key and baseline is not None:
            self._shared_key = key
            s = snap.scenario
            self.breakdown = cluster_breakdown(s, snap.uav, baseline.order, snap.best_heads, snap.best_order)
            self.pair = RoutePair(
                s,
                baseline.order,
                snap.best_heads,
                snap.best_order,
                self.breakdown.central_energy_j,
                self.breakdown.game_energy_j,
                uav=snap.uav,
                uavs=snap.params.uavs,
                objective=snap.params.objective,
            )
            self.side_by_side.figure = side_by_side_figure(self.pair)
        elif baseline is None and self.breakdown is not None:
            self._shared_key, self.breakdown, self.pair = None, None, None
            self.side_by_side.figure = side_by_side_figure(None)
        connected = self.server.get_clients()
        for view in self.tabs:
            if view.client.client_id not in connected:
                continue  # closing: its handles are being removed
            try:
                view.refresh(snap, baseline, dt, now)
            except Exception as e:  # one tab's trouble must not stop the others
                print(f"dashboard: tab {view.client.client_id}: {type(e).__name__}: {e}", file=sys.stderr)


class TabView:
    """One browser tab's own widgets, overlay nodes and state (see the module doc)."""

    def __init__(self, manager: TabViews, client: viser.ClientHandle) -> None:
        self.manager, self.client, self.app = manager, client, manager.app
        self.options = manager.default_options()
        self.live = True
        self.playing = False
        self.replay_epoch = 0.0
        self.picks: dict[int, int] = {}
        self.picked: PickedRoute | None = None
        self.pick_error: str | None = None
        self._sent: dict[str, bool] = {}
        self._resends: list[float] = []
        self._frame = None
        self._timeline = None
        self._drawn_replay: tuple | None = None
        self._drawn_pick: tuple | None = None
        self._text_at = 0.0
        self._table_key: tuple | None = None
        self._drawn_current: tuple | None = None
        self.own: SceneView | None = None
        """This tab's own live layer, built the first time its heights or animation leave the defaults."""
        gui = client.gui
        with manager.view_tab:  # first in the tab (the shared settings follow)
            gui.add_markdown("**This tab's view** (other tabs keep their own):", order=-60.0)
            self.w_game = gui.add_checkbox("Game route", self.options.show_game_route, order=-59.0)
            self.w_central = gui.add_checkbox(
                "Central-sink route (baseline)", self.options.show_central_route, order=-58.0
            )
            self.w_hulls = gui.add_checkbox("Cluster outlines", self.options.show_hulls, order=-57.0)
            self.w_labels = gui.add_checkbox("Cluster labels", self.options.show_labels, order=-56.0)
            self.w_uav = gui.add_checkbox("UAV model", self.options.show_uav, order=-55.0)
            self.w_fly = gui.add_checkbox(
                "Fly the UAV along the route",
                self.options.fly_uav,
                hint="Unticked, the model waits above the base, where the route starts. A flying model makes "
                "this page redraw all the time: free with a GPU, about a CPU core in a browser without one.",
                order=-54.9,
            )
            self.w_route_drawn = gui.add_dropdown(
                "Route drawn (this tab)", tuple(ROUTE_CHOICES), initial_value="best route so far", order=-54.8
            )
            self.w_animation = gui.add_slider(
                "UAV animation (× real speed)",
                min=1.0,
                max=1000.0,
                step=1.0,
                initial_value=self.options.animation_speed,
                order=-54.6,
            )
            self.w_exaggeration = gui.add_slider(
                "Height exaggeration ×",
                min=1.0,
                max=10.0,
                step=0.5,
                initial_value=self.options.vertical_exaggeration,
                order=-54.4,
            )
            self.w_view_defaults = gui.add_button(
                "Restore view defaults", icon=viser.Icon.REFRESH, order=-54.0
            )
        for handle, name in (
            (self.w_game, "show_game_route"),
            (self.w_central, "show_central_route"),
            (self.w_hulls, "show_hulls"),
            (self.w_labels, "show_labels"),
            (self.w_uav, "show_uav"),
            (self.w_fly, "fly_uav"),
        ):
            handle.on_update(lambda e, n=name: self._set_option(e, **{n: bool(e.target.value)}))
        self.w_route_drawn.on_update(
            lambda e: self._set_option(e, show_current=ROUTE_CHOICES[str(e.target.value)])
        )
        self.w_animation.on_update(lambda e: self._set_option(e, animation_speed=float(e.target.value)))
        self.w_exaggeration.on_update(
            lambda e: self._set_option(e, vertical_exaggeration=float(e.target.value))
        )
        self.w_view_defaults.on_click(lambda e: self._restore_view_defaults())
        with manager.comparison_tab:
            self.w_show = gui.add_dropdown(
                "Show in the scene (this tab)", tuple(SHOW_CHOICES), initial_value="Game", order=-100.0
            )
            with gui.add_folder("Download a figure", expand_by_default=False, order=-99.0):
                self.w_png = gui.add_button("Download the 3D view (PNG)", icon=viser.Icon.PHOTO)
                self.w_svg = gui.add_button("Download route maps + table (SVG)", icon=viser.Icon.FILE_VECTOR)
                self.w_pdf = gui.add_button("Download route maps + table (PDF)", icon=viser.Icon.FILE_TEXT)
                self.w_export_msg = gui.add_markdown("")
        self.w_show.on_update(self._on_show)
        self.w_png.on_click(lambda e: self._download_png())
        self.w_svg.on_click(lambda e: self._download_figure("svg"))
        self.w_pdf.on_click(lambda e: self._download_figure("pdf"))
        with manager.replay_tab:
            self.w_replay_text = gui.add_markdown("**Live**: the scene follows the game.")
            self.w_epoch = gui.add_slider("Epoch", min=0, max=1, step=1, initial_value=0)
            self.w_play = gui.add_button("Play back from here", icon=viser.Icon.PLAYER_PLAY)
            self.w_stop = gui.add_button("Pause playback", icon=viser.Icon.PLAYER_PAUSE)
            self.w_live = gui.add_button("Live", icon=viser.Icon.PLAYER_TRACK_NEXT, color="green")
            self.w_speed = gui.add_slider(
                "Playback speed (epochs/s)", min=10, max=2000, step=10, initial_value=100
            )
            self.w_route = gui.add_dropdown("Replay draws", ("best route", "current route"))
            gui.add_markdown(
                "Scrubbing or playing back changes only this tab; training goes on. The replay keeps the "
                "best and the current route of every epoch the game published."
            )
        self.w_epoch.on_update(self._on_scrub)
        self.w_play.on_click(lambda e: self._play())
        self.w_stop.on_click(lambda e: setattr(self, "playing", False))
        self.w_live.on_click(lambda e: self._go_live())
        with manager.pick_tab:
            self.w_pick = gui.add_checkbox("Pick sinks by clicking sensors", False)
            self.w_release = gui.add_button("Release all picks", icon=viser.Icon.X)
            self.w_pick_text = gui.add_markdown(pick_markdown(None, None, None))
        self.w_pick.on_update(lambda e: self._on_pick_mode())
        self.w_release.on_click(lambda e: self._set_picks({}))
        with manager.clusters_tab:
            self.w_sort = gui.add_dropdown("Sort by", tuple(SORTS), initial_value=self.options.sort)
            self.w_table = gui.add_markdown(breakdown_markdown(None, self.options.sort))
        self.w_sort.on_update(lambda e: self._set_option(e, sort=str(e.target.value)))
        scene = client.scene
        self.replay_route = scene.add_line_segments(
            "/tab/replay/route",
            _empty_segments(),
            REPLAY_COLOR,
            thickness=3.5,
            thickness_units="screen",
            visible=False,
        )
        self.replay_sinks = scene.add_point_cloud(
            "/tab/replay/sinks",
            np.zeros((1, 3), np.float32),
            REPLAY_COLOR,
            point_size=0.05,
            point_shape="diamond",
            precision="float32",
            visible=False,
        )
        self.pick_route = scene.add_line_segments(
            "/tab/pick/route",
            _empty_segments(),
            PICK_COLOR,
            thickness=3.0,
            thickness_units="screen",
            visible=False,
        )
        self.current_route = scene.add_line_segments(
            "/tab/current/route",
            _empty_segments(),
            CURRENT_COLOR,
            thickness=1.5,
            thickness_units="screen",
            visible=False,
        )
        self.pick_sinks = scene.add_point_cloud(
            "/tab/pick/sinks",
            np.zeros((1, 3), np.float32),
            PICK_COLOR,
            point_size=0.05,
            point_shape="diamond",
            precision="float32",
            visible=False,
        )

    # ------------------------------------------------------------------ callbacks (viser's thread pool)

    # A value the server sets itself (``handle.value = ...``) runs the callbacks at once with no client:
    # they ignore it, so only what the person changes counts.

    def _set_option(self, event: viser.GuiEvent, **changes: object) -> None:
        if event.client is None:
            return
        self.options = dataclasses.replace(self.options, **changes)
        self._table_key = None

    def _restore_view_defaults(self) -> None:
        self.options = self.manager.default_options()
        for handle, value in (
            (self.w_game, self.options.show_game_route),
            (self.w_central, self.options.show_central_route),
            (self.w_hulls, self.options.show_hulls),
            (self.w_labels, self.options.show_labels),
            (self.w_uav, self.options.show_uav),
            (self.w_fly, self.options.fly_uav),
            (self.w_show, "Game"),
            (self.w_sort, self.options.sort),
            (self.w_route_drawn, "best route so far"),
            (self.w_animation, self.options.animation_speed),
            (self.w_exaggeration, self.options.vertical_exaggeration),
        ):
            handle.value = value
        self._table_key = None

    def _on_show(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        game, central = SHOW_CHOICES[str(self.w_show.value)]
        self.w_game.value, self.w_central.value = game, central
        self.options = dataclasses.replace(self.options, show_game_route=game, show_central_route=central)

    def _on_scrub(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        self.live = False
        self.playing = False
        self.replay_epoch = float(min(max(0, self.w_epoch.value), self.app.trainer.timeline.last_epoch))

    def _play(self) -> None:
        if self.live:
            self.live, self.replay_epoch = False, 0.0  # from live: play the game back from the start
        self.playing = True

    def _go_live(self) -> None:
        self.live, self.playing = True, False

    def _on_pick_mode(self) -> None:
        scene = self.client.scene
        if self.w_pick.value:
            scene.on_click()(self._on_scene_click)
        else:
            with contextlib.suppress(Exception):
                scene.remove_click_callback(self._on_scene_click)

    def _on_scene_click(self, event) -> None:
        snap, frame = self.app.latest, self.app.scene.frame
        if snap is None or frame is None:
            return
        s = snap.scenario
        xy = frame.xy(sb.layout_positions(s))
        width, depth = frame.size
        lift = max(width, depth) / 160.0 * 0.45  # the sensors' sprites float this high
        node = nearest_sensor(xy, event.ray_origin, event.ray_direction, max(width, depth) / 60.0, lift)
        if node is not None:
            self._set_picks(toggle_pick(s, self.picks, node))

    def _set_picks(self, picks: dict[int, int]) -> None:
        snap = self.app.latest
        self.picks = picks
        self.pick_error = None
        if not picks or snap is None:
            self.picked = None
        else:
            s = snap.scenario
            baseline = self.app.baseline.result(s, snap.params.radio_range_m)
            more = (baseline.order,) if baseline is not None else ()
            try:
                self.picked = route_for_sinks(
                    s,
                    snap.uav,
                    picks,
                    snap.best_heads,
                    snap.best_order,
                    more_orders=more,
                    kicks=16 if s.num_clusters <= 30 else (4 if s.num_clusters <= 60 else 0),
                    objective=RouteObjective(s, snap.uav, snap.params),  # the game's range and sorties
                )
            except ValueError as e:
                self.picked, self.pick_error = None, str(e)
        self._drawn_pick = ("redraw",)  # whatever it was, draw again
        self._text_at = 0.0

    def _download_png(self) -> None:
        try:
            from PIL import Image

            image = self.client.get_render(height=900, width=1440, transport_format="png", timeout=20.0)
            out = io.BytesIO()
            Image.fromarray(np.asarray(image)).save(out, format="PNG")
            self.client.send_file_download("uav-wsn-scene.png", out.getvalue(), save_immediately=True)
            self.w_export_msg.content = "3D view sent (PNG, 1440 × 900)."
        except Exception as e:
            self.w_export_msg.content = f"3D view not exported: {type(e).__name__}: {e}"

    def _download_figure(self, fmt: str) -> None:
        pair, breakdown = self.manager.pair, self.manager.breakdown
        if pair is None:
            self.w_export_msg.content = "Not yet: the central-sink route is still being computed."
            return
        try:
            data = comparison_document(pair, breakdown, fmt)
        except Exception as e:
            self.w_export_msg.content = f"Figure not exported: {type(e).__name__}: {e}"
            return
        stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in pair.scenario.name)
        self.client.send_file_download(f"{stem}-limbic-vs-central.{fmt}", data, save_immediately=True)
        self.w_export_msg.content = f"Figure sent ({fmt.upper()}, {len(data) / 1024:,.0f} KiB)."

    # ------------------------------------------------------------------ drawing loop

    def refresh(self, snap: Snapshot, baseline: CentralBaseline | None, dt: float, now: float) -> None:
        frame = self.app.scene.frame
        if frame is None:
            return
        timeline = self.app.trainer.timeline
        if timeline is not self._timeline:  # a new game: back to live, picks released
            self._timeline = timeline
            self.live, self.playing, self.replay_epoch = True, False, 0.0
            if self.picks:
                self._set_picks({})
        if frame is not self._frame:  # a new tab, or the shared scene was rebuilt
            self._frame = frame
            self._sent = {}
            # The shared nodes are broadcast with their shared visibility and this tab's visibility goes to it
            # alone, on two streams whose order viser does not keep: a node's broadcast "visible" may come
            # after this tab's "hidden" (a new tab's page load takes seconds on a slow machine). So the tab
            # sends it again a few times, and then now and then.
            self._resends = [now + s for s in RESEND_AFTER_S]
            self._drawn_replay = self._drawn_pick = ("redraw",)
            marker = max(frame.size) / 160.0
            self.replay_sinks.point_size = marker * 2.3
            self.pick_sinks.point_size = marker * 2.6
        elif self._resends and now >= self._resends[0]:
            self._sent = {}
            self._resends = [t for t in self._resends if t > now] or [now + RESEND_EVERY_S]
        last = timeline.last_epoch
        if self.playing and not self.live:
            self.replay_epoch += dt * float(self.w_speed.value)
            if self.replay_epoch >= last:
                self._go_live()
        self._apply_visibility(snap)
        frame = self._draw_own_live(snap, baseline, dt, frame)  # the frame at this tab's heights
        point = None if self.live else timeline.at(int(self.replay_epoch))
        self._draw_replay(snap, frame, point)
        self._draw_pick(snap, frame)
        self._draw_current(snap, frame)
        if now - self._text_at >= 1.0 / TEXT_HZ:
            self._text_at = now
            self._refresh_texts(snap, timeline, point, last)

    def _apply_visibility(self, snap: Snapshot) -> None:
        want = layer_visibility(self.options, not self.live, snap.scenario.num_clusters)
        for name, visible in want.items():
            if self._sent.get(name) != visible:
                self._sent[name] = visible
                _send(self.client, viser_messages.SetSceneNodeVisibilityMessage(name, visible))

    def _draw_own_live(self, snap: Snapshot, baseline: CentralBaseline | None, dt: float, frame):
        """This tab's own live layer when its heights or animation leave the shared defaults; returns the
        frame the tab draws its overlays in (the shared one, or its own with its height exaggeration)."""
        o = self.options
        if not o.own_live_layer:
            if self.own is not None:
                for handle in self._own_handles():
                    _set_visible(handle, False)
            return frame
        if self.own is None:
            self.own = SceneView(
                self.app.server, scene=self.client.scene, prefix=OWN_LIVE_PREFIX, live_only=True
            )
        want = live_visibility(o, not self.live)
        view = ViewOptions(
            show_game_route=want["/uav/route"],
            show_central_route=want["/baseline/route"],
            show_uav=o.show_uav,
            fly_uav=o.fly_uav,
            route="best",
            animation_speed=o.animation_speed,
            vertical_exaggeration=o.vertical_exaggeration,
        )
        own = self.own
        own.update(snap, baseline, view)
        own.advance_uav(dt, snap.uav.speed_mps, view)
        _set_visible(own.sinks, want["/wsn/sinks"])  # update() sets the others' visibility itself
        _set_visible(own.offsets, want["/wsn/sink_offsets"])
        if own.scale_label is not None:
            _set_visible(own.scale_label, True)
        return own.frame

    def _own_handles(self) -> list:
        own = self.own
        if own is None:
            return []
        return [
            own.route,
            own.drops,
            own.uav,
            own.uav_parked,
            own.baseline_route,
            own.sinks,
            own.offsets,
            own.scale_label,
        ]

    def _draw_current(self, snap: Snapshot, frame) -> None:
        """The partners' current route, thin, when the tab asks for it (over the best route so far)."""
        shown = self.options.show_current and self.live and self.options.show_game_route
        key = (
            None
            if not shown
            else (snap.heads.tobytes(), snap.order.tobytes(), id(frame), snap.scenario.flight_height_m)
        )
        if key == self._drawn_current:
            return
        self._drawn_current = key
        if key is None:
            self.current_route.visible = False
            return
        points = sb.route_points(snap.scenario, snap.heads, snap.order, frame)
        self.current_route.points = sb.polyline_segments(points + np.float32([0, 0, frame.z(1.0)]))
        self.current_route.visible = True

    def _route_nodes(self, s, frame, heads: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        points = sb.route_points(s, heads, order, frame)
        marker = max(frame.size) / 160.0
        sinks = frame.lift(sb.layout_positions(s)[heads], 0.0) + np.float32([0, 0, marker])
        return sb.polyline_segments(points), sinks.astype(np.float32)

    def _draw_replay(self, snap: Snapshot, frame, point) -> None:
        route: Route | None = None
        if point is not None:
            route = point.best if self.w_route.value == "best route" else point.current
        key = (
            None
            if route is None
            else (route.epoch, self.w_route.value, id(frame), snap.scenario.flight_height_m)
        )
        if key == self._drawn_replay:
            return
        self._drawn_replay = key
        if route is None:
            self.replay_route.visible = self.replay_sinks.visible = False
            return
        heads, order = np.asarray(route.heads, np.int64), np.asarray(route.order, np.int64)
        segs, sinks = self._route_nodes(snap.scenario, frame, heads, order)
        self.replay_route.points = segs
        self.replay_sinks.points = sinks
        self.replay_route.visible = self.replay_sinks.visible = True

    def _draw_pick(self, snap: Snapshot, frame) -> None:
        picked = self.picked
        key = None if picked is None else (id(picked), id(frame), snap.scenario.flight_height_m)
        if key == self._drawn_pick:
            return
        self._drawn_pick = key
        if picked is None:
            self.pick_route.visible = self.pick_sinks.visible = False
            return
        segs, sinks = self._route_nodes(snap.scenario, frame, picked.heads, picked.order)
        self.pick_route.points = segs
        self.pick_sinks.points = sinks[list(picked.fixed)] if picked.fixed else sinks[:1]
        self.pick_route.visible = self.pick_sinks.visible = True

    def _refresh_texts(self, snap: Snapshot, timeline, point, last: int) -> None:
        if self.w_epoch.max != max(1, last):
            self.w_epoch.max = max(1, last)
        # Live, the slider is left alone (a value pushed while the person types would clobber the field);
        # playing back, it follows the replay.
        if not self.live and self.w_epoch.value != int(self.replay_epoch):
            self.w_epoch.value = int(self.replay_epoch)
        text = replay_markdown(
            point if point is not None else timeline.at(last), self.live, last, snap.energy
        )
        if text != self.w_replay_text.content:
            self.w_replay_text.content = text
        central_j = self.manager.breakdown.central_energy_j if self.manager.breakdown is not None else None
        picked = self.picked
        game_cost_j = None
        if picked is not None:  # the UAV may have changed since the pick: price it under the current one
            energy = snap.route_energy_j(picked.heads, picked.order, picked.tour_length)
            cost = energy
            if snap.params.sensor_weight > 0:  # the game minimises UAV + W x sensors: compare on that
                objective = RouteObjective(snap.scenario, snap.uav, snap.params)
                cost = objective.cost(picked.heads, picked.order, picked.tour_length)
                game_cost_j = objective.cost(snap.best_heads, snap.best_order, snap.best_tour_length)
            picked = dataclasses.replace(picked, energy_j=float(energy), cost_j=float(cost))
        text = pick_markdown(
            picked, snap.best_energy_j, snap.scenario, central_j, game_cost_j, snap.params.sensor_weight
        )
        if self.pick_error:
            text = f"Not applied: {self.pick_error}\n\n" + text
        if text != self.w_pick_text.content:
            self.w_pick_text.content = text
        b = self.manager.breakdown
        key = (id(b), self.options.sort)
        if key != self._table_key:
            self._table_key = key
            self.w_table.content = breakdown_markdown(
                b, self.options.sort, snap.scenario.distance == "euclidean"
            )


__all__ = ["TabView", "TabViews"]
