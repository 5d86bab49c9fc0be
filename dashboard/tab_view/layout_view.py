"""One browser tab's layout: the shared floating panels placed for its canvas, its camera framed between them.

viser places a panel for every page at once; a 1280 x 720 page and a 1920 x 1080 one need other places
and sizes (``dashboard.layout``), so each tab sends its own placement to its page alone
(``viser_internals.float_panel_in_tab``) once it knows its canvas (the page reports it with its camera),
and again when the window is resized. The camera is framed in the scene band left free between the
panels: when the tab first knows its canvas, on a new area, and on a resize while the person has not moved
the view since.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser

from dashboard import viser_internals
from dashboard.layout import PanelLayout, panel_layout
from dashboard.panel.results import FloatingPanels

CameraPose = Callable[..., tuple[np.ndarray, np.ndarray]]
"""``SceneView.camera_pose``: (aspect, view_box) -> (position, look_at)."""


def aim_camera(camera: viser.CameraHandle, position: np.ndarray, look_at: np.ndarray) -> bool:
    """Point an open page's camera from ``position`` at ``look_at``, +z up, 45° field of view.

    viser moves ``look_at`` along with a new ``position`` (a new position keeps the orientation), so the
    position goes first; set the other way round, the page kept its old viewing direction from the new place
    and a new area landed rotated in a corner. A page that has not reported its camera yet is skipped: it
    opens at the server's initial camera. Returns whether the camera was aimed.
    """
    if camera.update_timestamp == 0.0:
        return False
    try:
        camera.fov = float(np.deg2rad(45.0))
        camera.position = np.asarray(position, dtype=float)
        camera.look_at = np.asarray(look_at, dtype=float)
        camera.up_direction = np.array([0.0, 0.0, 1.0])
    except Exception:  # a page that closes meanwhile
        return False
    return True


class TabLayout:
    """Where this tab's page shows the floating panels, and where its camera frames the ground.

    Args:
        client: the browser tab.
        panels: the shared floating panels.
        camera_pose: the shared scene's ``camera_pose`` (the ground of the area drawn, framed in a box).
        legend_entries: how many entries the tab's legend lists (the top panel's height).
    """

    def __init__(
        self, client: viser.ClientHandle, panels: FloatingPanels, camera_pose: CameraPose, legend_entries: int
    ) -> None:
        self.client, self.panels, self.camera_pose = client, panels, camera_pose
        self.legend_entries = legend_entries
        self.layout: PanelLayout | None = None
        """The layout sent to the page (None until the page reported its canvas)."""
        self._aimed: np.ndarray | None = None
        """Where this tab last put the camera (a view the person has not moved since)."""

    def canvas(self) -> tuple[int, int] | None:
        """The page's canvas (width, height) in CSS pixels, once its camera has been reported."""
        camera = self.client.camera
        try:
            if camera.update_timestamp == 0.0:
                return None
            return int(camera.image_width), int(camera.image_height)
        except AssertionError:  # viser asserts a camera it has not heard of yet
            return None

    def refresh(self, legend_shown: bool) -> bool:
        """Place the panels for the page's canvas when it is new or changed (and frame the camera as the
        module says); True when they were placed."""
        size = self.canvas()
        if size is None or size[0] < 100 or size[1] < 100:
            return False
        if self.layout is not None and (self.layout.width, self.layout.height) == size:
            return False
        first = self.layout is None
        moved = not first and not self._camera_is_ours()
        self.layout = layout = panel_layout(*size, self.legend_entries, legend_shown)
        p = self.panels
        for panel, rect, height in (
            (p.top, layout.top, None),  # as tall as its content (the legend may be hidden)
            (p.charts, layout.charts, layout.charts.height),
            (p.results, layout.results, layout.results.height),
        ):
            viser_internals.float_panel_in_tab(self.client, p.gui, panel, rect.x, rect.y, rect.width, height)
        if first or not moved:
            self.aim()
        return True

    def view_box(self, legend_shown: bool) -> tuple[float, float, float, float] | None:
        """The scene band of the page's layout in normalised device coordinates (None: not known yet)."""
        if self.layout is None:
            return None
        layout = panel_layout(self.layout.width, self.layout.height, self.legend_entries, legend_shown)
        return layout.view_box()

    def aim(self, legend_shown: bool = True) -> bool:
        """Frame the ground in the page's scene band (False: the page's canvas is not known yet)."""
        box = self.view_box(legend_shown)
        if box is None:
            return False
        aspect = float(np.clip(self.layout.width / self.layout.height, 0.5, 4.0))
        position, look_at = self.camera_pose(aspect=aspect, view_box=box)
        if aim_camera(self.client.camera, position, look_at):
            self._aimed = np.asarray(position, dtype=float)
            return True
        return False

    def _camera_is_ours(self) -> bool:
        """Whether the camera is still where this tab put it (the person has not moved it)."""
        if self._aimed is None:
            return False
        try:
            now = np.asarray(self.client.camera.position, dtype=float)
        except AssertionError:
            return False
        return bool(np.allclose(now, self._aimed, atol=1e-3 * max(1.0, float(np.abs(self._aimed).max()))))
