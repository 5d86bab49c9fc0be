"""One browser tab's own live drawing: its copy of the live layer when its heights or animation leave the
shared defaults, and the partners' current route (thin) when it asks for it.

The copy is a ``SceneView(live_only=True)`` in ``client.scene`` under ``OWN_LIVE_PREFIX``: the route, its
drops, the sinks and their offsets, the central-sink route, the UAV and the scale bar's label, at this tab's
height exaggeration and animation speed over the shared ground. While it is drawn the tab hides the
shared live layer (``dashboard.tab_texts.layer_visibility``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import viser

from core.game.events import Snapshot
from dashboard import scene as sb
from dashboard.baseline import CentralBaseline
from dashboard.scene_paths import (
    BASELINE_ROUTE,
    CURRENT_ROUTE,
    OWN_LIVE_PREFIX,
    SINK_OFFSETS,
    SINKS,
    UAV_ROUTE,
)
from dashboard.scene_view import SceneView
from dashboard.tab_texts import live_visibility
from dashboard.tab_view.overlays import add_route_line, set_visible
from dashboard.view_options import ViewOptions

CURRENT_COLOR = (140, 180, 240)


class OwnLiveLayer:
    """The tab's own copy of the live layer (built the first time it is needed) and its current route.

    Args:
        server: the viser server.
        scene: the tab's own scene (``client.scene``).
    """

    def __init__(self, server: viser.ViserServer, scene: viser.SceneApi) -> None:
        self.server, self.scene = server, scene
        self.scene_view: SceneView | None = None
        """This tab's own live layer, built the first time its heights or animation leave the defaults."""
        self._drawn_current: tuple | None = None
        self.current_route = add_route_line(scene, CURRENT_ROUTE, CURRENT_COLOR, 1.5)

    def draw(
        self,
        snap: Snapshot,
        baseline: CentralBaseline | None,
        dt: float,
        frame: sb.SceneFrame,
        options: ViewOptions,
        replaying: bool,
    ) -> sb.SceneFrame:
        """This tab's own live layer when its heights or animation leave the shared defaults; returns the
        frame the tab draws its overlays in (the shared ``frame``, or its own with its height
        exaggeration)."""
        if not options.own_live_layer:
            for handle in self._handles():
                set_visible(handle, False)
            return frame
        if self.scene_view is None:
            self.scene_view = SceneView(self.server, scene=self.scene, prefix=OWN_LIVE_PREFIX, live_only=True)
        want = live_visibility(options, replaying)
        # The copy draws the best route (the current one is this tab's thin overlay: ``draw_current``).
        view = dataclasses.replace(
            options,
            show_game_route=want[UAV_ROUTE],
            show_central_route=want[BASELINE_ROUTE],
            route="best",
        )
        own = self.scene_view
        own.update(snap, baseline, view)
        own.advance_uav(dt, snap.uav.speed_mps, view)
        set_visible(own.sinks, want[SINKS])  # update() sets the others' visibility itself
        set_visible(own.offsets, want[SINK_OFFSETS])
        if own.scale_label is not None:
            set_visible(own.scale_label, True)
        return own.frame

    def _handles(self) -> list:
        """The copy's nodes (none before it is built)."""
        own = self.scene_view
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

    def draw_current(self, snap: Snapshot, frame: sb.SceneFrame, options: ViewOptions, live: bool) -> None:
        """The partners' current route, thin, when the tab asks for it (over the best route so far)."""
        shown = options.draws_current and live and options.show_game_route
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
