"""What a tab's overlay nodes share: a route line (hidden at first), the ``RouteOverlay`` of a route and
the diamonds on its sinks (the replayed route, the picked one), and setting a visibility only when it
changes."""

from __future__ import annotations

import numpy as np
import viser

from core.model.scenario import Scenario
from dashboard import scene as sb


def empty_segments() -> np.ndarray:
    """(1, 2, 3) one zero-length segment (viser wants at least one; it is invisible)."""
    return np.zeros((1, 2, 3), np.float32)


def set_visible(handle: viser.SceneNodeHandle, visible: bool) -> None:
    """Show or hide ``handle``, sending nothing when it already is so."""
    if handle.visible != visible:
        handle.visible = visible


def add_route_line(
    scene: viser.SceneApi, name: str, color: tuple[int, int, int], thickness: float
) -> viser.LineSegmentsHandle:
    """A hidden route line ``thickness`` pixels wide, drawn in one tab (``scene`` is a ``client.scene``)."""
    return scene.add_line_segments(
        name, empty_segments(), color, thickness=thickness, thickness_units="screen", visible=False
    )


def marker_size(frame: sb.SceneFrame) -> float:
    """The scene's marker size: sizes relative to the ground keep any deployment legible."""
    return max(frame.size) / 160.0


def route_nodes(
    scenario: Scenario, frame: sb.SceneFrame, heads: np.ndarray, order: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A route as an overlay draws it: (S, 2, 3) segments through ``heads[order]`` and (K, 3) float32 points
    one marker above each sink."""
    points = sb.route_points(scenario, heads, order, frame)
    sinks = frame.lift(sb.layout_positions(scenario)[heads], 0.0) + np.float32([0, 0, marker_size(frame)])
    return sb.polyline_segments(points), sinks.astype(np.float32)


class RouteOverlay:
    """A route line and diamonds on its sinks, in one tab, drawn again only when what it shows changes.

    Args:
        scene: the tab's own scene (``client.scene``).
        route_name, sinks_name: the two nodes' names.
        color: both nodes' colour.
        thickness: the line's width in pixels.
        marker_scale: the diamonds' size in scene markers (``marker_size``).
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        route_name: str,
        sinks_name: str,
        color: tuple[int, int, int],
        thickness: float,
        marker_scale: float,
    ) -> None:
        self.route = add_route_line(scene, route_name, color, thickness)
        self.sinks: viser.PointCloudHandle = scene.add_point_cloud(
            sinks_name,
            np.zeros((1, 3), np.float32),
            color,
            point_size=0.05,
            point_shape="diamond",
            precision="float32",
            visible=False,
        )
        self._marker_scale = marker_scale
        self._drawn: tuple | None = None

    def redraw(self) -> None:
        """Draw again at the next ``changed``, whatever it is given."""
        self._drawn = ("redraw",)

    def new_frame(self, frame: sb.SceneFrame) -> None:
        """The shared scene was (re)built: size the diamonds for it and draw again."""
        self.redraw()
        self.sinks.point_size = marker_size(frame) * self._marker_scale

    def changed(self, key: tuple | None) -> bool:
        """Whether ``key`` (what the overlay should show; None: nothing) differs from what it shows; it is
        then taken as shown."""
        if key == self._drawn:
            return False
        self._drawn = key
        return True

    def hide(self) -> None:
        self.route.visible = self.sinks.visible = False

    def show(
        self,
        scenario: Scenario,
        frame: sb.SceneFrame,
        heads: np.ndarray,
        order: np.ndarray,
        marked: list[int] | slice = slice(None),
    ) -> None:
        """Draw the route through ``heads[order]`` in ``frame``, with diamonds on the sinks of the clusters
        ``marked`` (all by default)."""
        segments, sinks = route_nodes(scenario, frame, heads, order)
        self.route.points = segments
        self.sinks.points = sinks[marked]
        self.route.visible = self.sinks.visible = True
