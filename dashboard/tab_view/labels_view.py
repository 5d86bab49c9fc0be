"""One browser tab's cluster labels: those that do not overlap as this tab's camera sees them.

Every cluster has a label in the shared scene; at 100-200 clusters on a 7 km x 2 km area most of them would
overlap into an unreadable band. Each tab works out, from its own camera and canvas (the page reports
both), which labels it can show without overlap, nearer ones first (``dashboard.scene.visible_labels``),
and shows only those (``layer_visibility`` then sends them to this tab alone). Zooming in shows more
labels, zooming out fewer; the work is redone when the camera has moved, at most ``REFRESH_S`` apart.
"""

from __future__ import annotations

import numpy as np
import viser

from dashboard import scene as sb
from dashboard.scene_view import CLUSTER_LABEL_SCALE, SceneView

REFRESH_S = 0.3
"""The least time between two recomputations while the camera moves."""


class TabLabels:
    """The clusters whose labels this tab shows (None until its camera is known).

    Args:
        client: the browser tab.
    """

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        self.shown: frozenset[int] | None = None
        self._key: tuple | None = None
        self._at = -1e9

    def refresh(self, scene: SceneView, now: float) -> frozenset[int] | None:
        """The labels to show in this tab now (recomputed when the camera or the scene changed)."""
        camera = self.client.camera
        try:
            if camera.update_timestamp == 0.0:
                return self.shown
            position = np.asarray(camera.position, dtype=float)
            look_at = np.asarray(camera.look_at, dtype=float)
            fov_deg, size = float(np.rad2deg(camera.fov)), (int(camera.image_width), int(camera.image_height))
        except AssertionError:  # a camera viser has not heard of yet
            return self.shown
        key = (id(scene.frame), tuple(np.round(position, 5)), tuple(np.round(look_at, 5)), fov_deg, size)
        if key == self._key or now - self._at < REFRESH_S or min(size) < 50:
            return self.shown
        self._key, self._at = key, now
        self.shown = sb.visible_labels(
            scene.label_places, scene.label_texts, position, look_at, fov_deg, size, CLUSTER_LABEL_SCALE
        )
        return self.shown
