"""One browser tab's "Colour candidate sinks by the CHP's preference": a point cloud over the sensors that
are sink candidates, each coloured by its chooser's Q-value for choosing it (scaled within its cluster,
``dashboard.preference``), and the View tab's line under the toggle.

The node is this tab's own (``client.scene``, built the first time the tab ticks the box): other tabs
never receive it. The Q-values come in the snapshot (``Snapshot.chp_preferences``), read by the training
thread only while some tab asks for them (``TabViews`` tells the trainer); drawing them is one array
assignment when they change. The shared sinks' diamonds stay drawn above the cloud, as they are.
"""

from __future__ import annotations

import numpy as np
import viser

from core.game.events import Snapshot
from dashboard import scene as sb
from dashboard.preference import preference_colors, preference_note
from dashboard.scene_paths import CHP_PREFERENCE
from dashboard.tab_view.overlays import marker_size, set_visible

POINT_SCALE = 1.05
"""The coloured points' size in scene markers: a little larger than a sensor's (0.85), so they cover it."""
LIFT_SCALE = 0.55
"""Their height above the ground in markers: just above the sensors' (0.45), under the sinks' (1.0)."""


class PreferenceView:
    """The tab's coloured candidates and the note under its toggle.

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared View tab.
        scene: the tab's own scene (``client.scene``).
        order: where the note goes in the View tab (under the toggle).
    """

    def __init__(self, gui: viser.GuiApi, scene: viser.SceneApi, order: float) -> None:
        self.scene = scene
        self.note: viser.GuiMarkdownHandle = gui.add_markdown("", order=order, visible=False)
        self.cloud: viser.PointCloudHandle | None = None
        """The coloured candidates (None until the tab first ticks the box)."""
        self._drawn: tuple | None = None
        self.nodes = np.zeros(0, dtype=np.int64)
        """The node index of each drawn point."""
        self.colors = np.zeros((0, 3), dtype=np.uint8)
        """The colour of each drawn point."""

    @property
    def shown(self) -> bool:
        """Whether the tab shows the coloured candidates now (the legend then lists their scale)."""
        return self.cloud is not None and self.cloud.visible

    def draw(self, snap: Snapshot, frame: sb.SceneFrame, on: bool) -> None:
        """Show the candidates' colours from ``snap`` in ``frame`` while ``on``; else hide them."""
        scores = snap.chp_preferences if on else None
        note = preference_note(snap.algo, scores is not None) if on else ""
        if self.note.content != note:
            self.note.content = note
        if self.note.visible != on:
            self.note.visible = on
        if scores is None:
            if self.cloud is not None:
                set_visible(self.cloud, False)
            return
        key = (id(frame), scores.tobytes())
        if key != self._drawn:
            self._drawn = key
            nodes, colors = preference_colors(snap.scenario, scores)
            points = frame.lift(sb.layout_positions(snap.scenario)[nodes], 0.0) + np.float32(
                [0, 0, marker_size(frame) * LIFT_SCALE]
            )
            if self.cloud is None or len(nodes) != len(self.nodes):  # a new node for another count
                if self.cloud is not None:
                    self.cloud.remove()
                self.cloud = self.scene.add_point_cloud(
                    CHP_PREFERENCE,
                    points.astype(np.float32),
                    colors,
                    point_size=marker_size(frame) * POINT_SCALE,
                    point_shape="circle",
                    precision="float32",
                    point_shading="flat",
                )
            else:
                self.cloud.points = points.astype(np.float32)
                self.cloud.colors = colors
                self.cloud.point_size = marker_size(frame) * POINT_SCALE
            self.nodes, self.colors = nodes, colors
        set_visible(self.cloud, True)
