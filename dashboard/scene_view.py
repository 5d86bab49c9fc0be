"""Thin code that assigns the scene builders' arrays to long-lived viser scene nodes with stable names
(``dashboard.scene_paths``: shared by every tab; a new tab receives all of them at once).

Only the drawing loop calls ``SceneView`` (inside ``server.atomic()``); nothing here runs in a GUI callback.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import viser

from core.game.events import Snapshot
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan, split_route
from dashboard import scene as sb
from dashboard import scene_paths as paths
from dashboard.baseline import CentralBaseline
from dashboard.view_options import ViewOptions

UAV_GLB = Path(__file__).resolve().parent.parent / "assets" / "uav.glb"
ROUTE_COLOR = (20, 90, 210)
DROP_COLOR = (40, 70, 150)
BASELINE_COLOR = (125, 125, 125)
CENTRAL_COLOR = (110, 110, 110)
MOVED_SINK_COLOR = (225, 20, 60)
CENTRE_SINK_COLOR = (40, 40, 40)
OFFSET_COLOR = (225, 20, 60)
BASE_COLOR = (35, 35, 35)
SITE_COLOR = (107, 79, 42)
"""A launch site's box (brown)."""
WIND_COLOR = (0, 120, 140)
"""The wind arrow (dark teal: no sortie, route or zone is drawn in it)."""
NO_FLY_COLOR = (235, 80, 30)
"""The no-fly zones' prisms (orange-red, translucent) and outlines."""
NO_FLY_OPACITY = 0.28
CLEARANCE_COLOR = (245, 160, 90)
"""The clearance line around a zone (light orange)."""
CLUSTER_LABEL_SCALE = 0.7
LABEL_VIEW_PX = (1040.0, 800.0)
"""The view in which cluster labels are kept apart: the scene's part of a 1440 x 900 page (screen labels
keep their size relative to the view's height, so only the aspect matters)."""
UAV_SIZE_SCENE_FRACTION = 0.055
"""The UAV model is drawn this fraction of the ground's width across (not to scale, or it would vanish)."""


def _empty_segments() -> np.ndarray:
    return np.zeros((1, 2, 3), np.float32)  # viser wants at least one segment; a zero-length one is invisible


def _padded(segments: np.ndarray, colors: np.ndarray, capacity: int) -> tuple[np.ndarray, np.ndarray]:
    """``segments`` and their colours padded to ``capacity`` with zero-length segments at the last point."""
    pad = capacity - len(segments)
    if pad <= 0:
        return segments, colors
    end = np.broadcast_to(segments[-1, 1], (pad, 2, 3))
    return np.concatenate([segments, end]), np.concatenate([colors, np.broadcast_to(colors[-1], (pad, 2, 3))])


class SceneView:
    """The scene nodes of one dashboard and how to refresh them from a snapshot.

    Args:
        server: the viser server.
        uav_glb: the UAV model (None: ``assets/uav.glb``).
        scene: where to draw (None: ``server.scene``, every tab; a ``client.scene`` draws in one tab only).
        prefix: put before every node name (a tab's own copy: ``scene_paths.OWN_LIVE_PREFIX``).
        live_only: draw only the live layer (route, drops, sinks, offsets, central-sink route, UAV) and the
            scale bar's label: a browser tab's own copy at its own height exaggeration and animation speed
            (``dashboard.tab_view``) over the shared ground.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        uav_glb: bytes | None = None,
        scene: viser.SceneApi | None = None,
        prefix: str = "",
        live_only: bool = False,
    ) -> None:
        self.server = server
        self.scene = scene if scene is not None else server.scene
        self.prefix, self.live_only = prefix, live_only
        self.scale_label = None
        self.frame: sb.SceneFrame | None = None
        self._scenario_key: object | None = None
        self._exaggeration: float | None = None
        self._label_handles: list = []
        """One label per cluster, by cluster index."""
        self.label_places: dict[int, tuple[np.ndarray, str]] = {}
        """Each cluster's label: (scene position, viser anchor)."""
        self.label_texts: dict[int, str] = {}
        self.opening_labels: frozenset[int] = frozenset()
        """The clusters whose labels do not overlap from the opening camera."""
        self.hulls = None
        self._sink_lift = 0.0
        self._tick_handles: list = []
        self._route_key: tuple | None = None
        self._plan: tuple[tuple, SortiePlan] | None = None
        """The drawn route's key and sorties (``sorties``)."""
        self.over_battery = 0
        """How many of the drawn route's sorties need more than the usable battery (drawn red and yellow)."""
        self._heads_key: tuple | None = None
        self._baseline_key: tuple | None = None
        self._route_points = np.zeros((1, 3), np.float32)
        self._route_length = 0.0
        self._uav_distance = 0.0
        self._uav_glb = (
            uav_glb if uav_glb is not None else (UAV_GLB.read_bytes() if UAV_GLB.exists() else None)
        )
        if not live_only:
            self.scene.set_up_direction("+z")
            # No image-based lighting and no shadow maps: a flat map needs neither, and in a browser without
            # a GPU (software WebGL) they cost most of a CPU core. Plain lights keep the UAV model shaded.
            self.scene.configure_environment_map(None)
            self.scene.configure_default_lights(enabled=True, cast_shadow=False)
            self.scene.add_light_hemisphere(
                paths.SKY_LIGHT, sky_color=(255, 255, 255), ground_color=(170, 170, 180), intensity=0.9
            )
        self.route = None  # _add_route keeps a replaced node's visibility; there is none yet
        self._add_route(1)
        self.drops = self.scene.add_line_segments(
            prefix + paths.UAV_DROPS, _empty_segments(), DROP_COLOR, thickness=1.5, thickness_units="screen"
        )
        self.baseline_route = self.scene.add_line_segments(
            prefix + paths.BASELINE_ROUTE,
            _empty_segments(),
            BASELINE_COLOR,
            thickness=2.5,
            thickness_units="screen",
            visible=False,
        )
        self.sinks = self.scene.add_point_cloud(
            prefix + paths.SINKS,
            np.zeros((1, 3), np.float32),
            CENTRE_SINK_COLOR,
            point_size=0.1,
            point_shape="diamond",
            precision="float32",
            point_shading="flat",
        )
        self.offsets = self.scene.add_line_segments(
            prefix + paths.SINK_OFFSETS,
            _empty_segments(),
            OFFSET_COLOR,
            thickness=2.5,
            thickness_units="screen",
        )
        self.uav = self._add_uav(1.0)
        self.uav_parked = self._add_uav(1.0, paths.UAV_PARKED)
        self.wind_arrow = self.wind_label = self.no_fly = None
        """The air's nodes (shared scene only): the wind arrow, its label and the no-fly zones' prisms."""
        self._wind_key: tuple | None = None
        self._no_fly_key: tuple | None = None

    # ------------------------------------------------------------------ static layer (one per deployment)

    @property
    def drawn_plan(self) -> SortiePlan | None:
        """The sorties of the route drawn now (None before the first route)."""
        return None if self._plan is None else self._plan[1]

    @property
    def route_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """The route's drawn segments and their (linear) colours, without the node's zero-length padding."""
        n = self._route_drawn
        return np.asarray(self.route.points)[:n], np.asarray(self.route.colors)[:n]

    def _add_route(self, capacity: int) -> None:
        """(Re)create the route's node with room for ``capacity`` segments (kept visible as it was)."""
        self._route_capacity, self._route_drawn = capacity, 0
        segments = np.zeros((capacity, 2, 3), np.float32)
        self.route = self.scene.add_line_segments(
            self.prefix + paths.UAV_ROUTE,
            segments,
            np.broadcast_to(sb.vertex_colors(np.uint8(ROUTE_COLOR)), (capacity, 2, 3)).copy(),
            thickness=3.0,
            thickness_units="screen",
            visible=True if self.route is None else self.route.visible,
        )

    def _add_uav(self, size_scene: float, name: str = paths.UAV_MODEL):
        """The UAV model node ``name``: the flying one (moved by ``advance_uav``) or the parked one."""
        if (
            self._uav_glb is None
        ):  # the asset is missing: a plain box keeps the node (and the tests) meaningful
            return self.scene.add_box(
                self.prefix + name,
                color=(255, 140, 0),
                dimensions=(size_scene,) * 3,
                cast_shadow=False,
                receive_shadow=False,
            )
        # The model is ~0.62 m across; scale it to ``size_scene`` scene units.
        return self.scene.add_glb(
            self.prefix + name,
            self._uav_glb,
            scale=size_scene / 0.62,
            cast_shadow=False,
            receive_shadow=False,
        )

    def set_scenario(self, scenario: Scenario, options: ViewOptions) -> sb.SceneFrame:
        """(Re)build the ground, sensors, outlines, labels, central nodes and base for ``scenario``."""
        frame = sb.scene_frame(scenario, options.vertical_exaggeration)
        self.frame = frame
        self._scenario_key = scenario.positions
        self._exaggeration = options.vertical_exaggeration
        self._route_key = self._baseline_key = self._heads_key = None
        self._add_route(sb.route_segment_bound(scenario))
        width, depth = frame.size
        marker = max(width, depth) / 160.0  # sizes relative to the ground keep any deployment legible
        if self.live_only:
            self._sink_lift = marker * 1.0
            self.sinks.point_size = marker * 1.9
            _, label_pos, label = sb.scale_bar(frame)
            self.scale_label = self.scene.add_label(
                self.prefix + paths.SCALE_BAR_LABEL,
                label,
                position=label_pos,
                anchor="top-center",
                font_screen_scale=0.85,
            )
        else:
            self._draw_static(scenario, frame, marker, options)
        size = max(width, depth) * UAV_SIZE_SCENE_FRACTION
        self.uav.remove()
        self.uav = self._add_uav(size)
        self.uav.visible = options.show_uav and options.fly_uav
        self.uav_parked.remove()
        self.uav_parked = self._add_uav(size, paths.UAV_PARKED)
        self.uav_parked.visible = options.show_uav and not options.fly_uav
        return frame

    def _draw_static(
        self, scenario: Scenario, frame: sb.SceneFrame, marker: float, options: ViewOptions
    ) -> None:
        self._draw_ground(frame)
        self._draw_axes(frame)
        self._draw_sensors(scenario, frame, marker, options)
        self._draw_base(scenario, frame, marker)
        self._draw_sites(scenario, frame, marker)
        self._wind_key = self._no_fly_key = None
        self._draw_air(scenario, frame)

    def _draw_air(self, scenario: Scenario, frame: sb.SceneFrame) -> None:
        """The wind arrow and its label (shown in a wind, ``update`` turns them) and the no-fly zones:
        prisms up to the flight height, their outlines and the clearance kept around them."""
        scene = self.scene
        if self.wind_arrow is None:
            vertices, faces = sb.wind_arrow_mesh()
            self.wind_arrow = scene.add_mesh_simple(
                paths.WIND_ARROW,
                vertices,
                faces,
                color=WIND_COLOR,
                material="standard",
                flat_shading=True,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
                visible=False,
            )
            self.wind_label = scene.add_label(
                paths.WIND_LABEL, "", anchor="bottom-center", font_screen_scale=0.85, visible=False
            )
        zones = scenario.no_fly
        key = None if zones is None else (id(zones), scenario.flight_height_m, id(frame))
        if key == self._no_fly_key:
            return
        self._no_fly_key = key
        if zones is None:
            if self.no_fly is not None:
                self.no_fly.visible = False
                self.no_fly_outline.visible = False
            return
        vertices, faces = sb.prism_mesh(zones.polygons, frame, scenario.flight_height_m)
        self.no_fly = scene.add_mesh_simple(
            paths.NO_FLY,
            vertices,
            faces,
            color=NO_FLY_COLOR,
            opacity=NO_FLY_OPACITY,
            material="standard",
            flat_shading=True,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        zone = sb.outline_segments(zones.polygons, frame)
        kept = sb.outline_segments(zones.obstacles, frame) if zones.clearance_m > 0 else zone[:0]
        colors = np.concatenate(
            [
                np.broadcast_to(sb.vertex_colors(np.uint8(NO_FLY_COLOR)), zone.shape),
                np.broadcast_to(sb.vertex_colors(np.uint8(CLEARANCE_COLOR)), kept.shape),
            ]
        ).astype(np.uint8)
        self.no_fly_outline = scene.add_line_segments(
            paths.NO_FLY_OUTLINE,
            np.concatenate([zone, kept]),
            colors,
            thickness=2.0,
            thickness_units="screen",
        )

    def _turn_wind(self, scenario: Scenario, frame: sb.SceneFrame) -> None:
        """Point the arrow where the scenario's air goes and say so in its label; both hidden in still air
        (and the arrow for a wind "from any direction", which has no direction to point)."""
        wind = scenario.wind
        key = (wind, scenario.flight_height_m, id(frame))
        if self.wind_arrow is None or key == self._wind_key:
            return
        self._wind_key = key
        if wind is None or wind.calm:
            self._set_visible(self.wind_arrow, False)
            self._set_visible(self.wind_label, False)
            return
        centre, wxyz, length = sb.wind_arrow_pose(frame, wind, scenario.flight_height_m)
        self.wind_arrow.position = centre
        self.wind_arrow.wxyz = wxyz
        self.wind_arrow.scale = (length, length, length)
        self.wind_label.position = centre + np.float32([0.0, 0.3 * length, 0.0])
        self.wind_label.text = sb.wind_label(wind)
        self._set_visible(self.wind_arrow, not wind.any_direction)
        self._set_visible(self.wind_label, True)

    def _draw_ground(self, frame: sb.SceneFrame) -> None:
        """The grid (cells and sections in the deployment's unit) under the whole area."""
        width, depth = frame.size
        cell = frame.cell / frame.units_per_scene
        self.scene.add_grid(
            paths.GROUND_GRID,
            width=width,
            height=depth,
            plane="xy",
            cell_size=cell,
            section_size=cell * 2,
            cell_color=(222, 226, 233),
            section_color=(178, 185, 196),
            cell_thickness=1.0,
            section_thickness=1.3,
            plane_color=(246, 248, 251),
            plane_opacity=1.0,
            shadow_opacity=0.0,
            position=(frame.centre[0], frame.centre[1], -0.001),
        )

    def _draw_axes(self, frame: sb.SceneFrame) -> None:
        """Tick labels along two edges, the axis names and a scale bar."""
        scene = self.scene
        cell = frame.cell / frame.units_per_scene
        for h in self._tick_handles:
            h.remove()
        self._tick_handles = [
            scene.add_label(
                paths.ground_tick(i), text, position=pos, anchor="center-center", font_screen_scale=0.75
            )
            for i, (text, pos) in enumerate(sb.ground_ticks(frame))
        ]
        x0, y0 = frame.xy(np.array([frame.extent[:2]]))[0]
        x1, y1 = frame.xy(np.array([frame.extent[2:]]))[0]
        for name, text, position in (
            (paths.AXIS_X, f"x ({frame.unit_label})", ((x0 + x1) / 2, y0 - 0.55 * cell * 2, 0.0)),
            (paths.AXIS_Y, f"y ({frame.unit_label})", (x0 - 0.75 * cell * 2, (y0 + y1) / 2 - cell, 0.0)),
        ):
            self._tick_handles.append(
                scene.add_label(name, text, position=position, anchor="center-center", font_screen_scale=0.8)
            )
        segs, label_pos, label = sb.scale_bar(frame)
        scene.add_line_segments(paths.SCALE_BAR, segs, (30, 30, 30), thickness=3.0, thickness_units="screen")
        scene.add_label(
            paths.SCALE_BAR_LABEL, label, position=label_pos, anchor="top-center", font_screen_scale=0.85
        )

    def _draw_sensors(
        self, scenario: Scenario, frame: sb.SceneFrame, marker: float, options: ViewOptions
    ) -> None:
        """Sensors coloured by cluster, the clusters' outlines and labels, rings on the central nodes."""
        scene = self.scene
        layout = sb.layout_positions(scenario)
        # Point sprites face the camera: lift them by half their size, or the ground hides their lower half.
        self._sink_lift = marker * 1.0
        self.sensors = scene.add_point_cloud(
            paths.SENSORS,
            frame.lift(layout, 0.0) + np.float32([0, 0, marker * 0.45]),
            sb.sensor_colors(scenario),
            point_size=marker * 0.85,
            point_shape="circle",
            precision="float32",
            point_shading="flat",
        )
        hulls, hull_colors = sb.hull_segments(scenario, frame, pad_scene=marker * 1.2)
        centres, wxyzs, scales = sb.segment_quads(hulls, width=marker * 0.3)
        self.hulls = scene.add_batched_meshes_simple(
            paths.HULLS,
            *sb.UNIT_QUAD,
            batched_wxyzs=wxyzs,
            batched_positions=centres,
            batched_scales=scales,
            batched_colors=hull_colors[:, 0],
            lod="off",
            material="standard",
            flat_shading=True,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
            visible=options.show_hulls,
        )
        for h in self._label_handles:
            h.remove()
        # Every cluster has a label; the opening camera's view shows those that do not overlap from it
        # (``opening_labels``), and each browser tab shows those that do not overlap from its own camera
        # (``dashboard.tab_view.labels_view``).
        placed = self.cluster_label_places(scenario, frame, marker)
        self.opening_labels = frozenset(placed)
        self.label_places = sb.label_places(scenario, frame, placed)
        self.label_texts = {k: f"C{int(scenario.cluster_ids[k])}" for k in self.label_places}
        self._label_handles = [
            scene.add_label(
                paths.cluster_label(k),
                self.label_texts[k],
                position=position,
                anchor=anchor,
                font_screen_scale=CLUSTER_LABEL_SCALE,
                visible=options.show_labels and k in self.opening_labels,
            )
            for k, (position, anchor) in self.label_places.items()
        ]
        central_xy = frame.xy(layout[scenario.central_nodes])
        self.central = scene.add_mesh_simple(
            paths.CENTRAL,
            *sb.ring_mesh(central_xy, marker * 1.35, marker * 1.75),
            color=CENTRAL_COLOR,
            material="standard",
            flat_shading=True,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        self.sinks.point_size = marker * 1.9

    def cluster_label_places(
        self, scenario: Scenario, frame: sb.SceneFrame, marker: float
    ) -> dict[int, tuple[np.ndarray, str]]:
        """The clusters that get a label and where (``scene.place_cluster_labels``, opening camera)."""
        position, look_at = self.camera_pose()
        return sb.place_cluster_labels(
            scenario, frame, position, look_at, marker, LABEL_VIEW_PX, CLUSTER_LABEL_SCALE
        )

    def _draw_base(self, scenario: Scenario, frame: sb.SceneFrame, marker: float) -> None:
        """The base station's box and label (an invisible box keeps the node when there is none)."""
        scene = self.scene
        if not scenario.has_base:
            scene.add_box(
                paths.BASE,
                color=BASE_COLOR,
                dimensions=(1e-6,) * 3,
                visible=False,
                cast_shadow=False,
                receive_shadow=False,
            )
            return
        b = frame.lift(scenario.base_station[None, :], 0.0)[0]
        scene.add_box(
            paths.BASE,
            color=BASE_COLOR,
            dimensions=(marker * 3, marker * 3, marker * 3),
            position=(b[0], b[1], marker * 1.5),
            cast_shadow=False,
            receive_shadow=False,
        )
        scene.add_label(
            paths.BASE_LABEL,
            "Base station",
            position=(marker * 2.0, marker * 3.0, marker * 2.0),
            anchor="bottom-left",
            font_screen_scale=0.85,
        )

    def _draw_sites(self, scenario: Scenario, frame: sb.SceneFrame, marker: float) -> None:
        """A brown box and a "Site i" label at every launch site (sorties may fly from there)."""
        for handle in getattr(self, "_site_nodes", []):
            handle.remove()
        self._site_nodes = []
        if scenario.num_sites <= 1:
            return
        for i, b in enumerate(frame.lift(scenario.sites[1:], 0.0), start=1):
            box = self.scene.add_box(
                paths.site(i),
                color=SITE_COLOR,
                dimensions=(marker * 2.4, marker * 2.4, marker * 2.4),
                position=(b[0], b[1], marker * 1.2),
                cast_shadow=False,
                receive_shadow=False,
            )
            label = self.scene.add_label(
                paths.site_label(i),
                f"Site {i}",
                position=(marker * 1.6, marker * 2.4, marker * 1.6),
                anchor="bottom-left",
                font_screen_scale=0.8,
            )
            self._site_nodes += [label, box]

    def camera_pose(
        self,
        aspect: float = 1.3,
        fov_deg: float = 45.0,
        elevation_deg: float = 66.0,
        view_box: tuple[float, float, float, float] = (-0.94, 0.94, -0.2, 0.9),
    ) -> tuple[np.ndarray, np.ndarray]:
        """A camera (position, look_at) from the south that frames the whole ground and its labels.

        Solved numerically: the smallest distance at which every corner of the ground (with a margin for the
        axis labels) projects inside ``view_box`` (xmin, xmax, ymin, ymax in normalised device coordinates of
        an ``aspect``:1 view of vertical field ``fov_deg``), the target shifted to centre the ground in it.
        The default box keeps the lower part of the view free for the floating chart panels.
        """
        assert self.frame is not None
        width, depth = self.frame.size
        centre = self.frame.centre
        margin = 0.1 * max(width, depth)
        corners = np.array(
            [
                [x, y, z]
                for x in (centre[0] - width / 2 - margin, centre[0] + width / 2 + margin / 2)
                for y in (centre[1] - depth / 2 - margin, centre[1] + depth / 2)
                for z in (0.0, self.frame.z(150.0))
            ]
        )
        e = np.deg2rad(elevation_deg)
        back = np.array([0.0, -np.cos(e), np.sin(e)])
        forward, right = -back, np.array([1.0, 0.0, 0.0])
        up = np.cross(right, forward)
        tan_y = np.tan(np.deg2rad(fov_deg) / 2)
        tan_x = tan_y * aspect
        x0, x1, y0, y1 = view_box

        def project(look_at: np.ndarray, distance: float) -> np.ndarray:
            rel = corners - (look_at + distance * back)
            z = rel @ forward
            return np.column_stack([(rel @ right) / z / tan_x, (rel @ up) / z / tan_y])

        def fits(ndc: np.ndarray) -> bool:
            return bool(np.ptp(ndc[:, 0]) <= x1 - x0 and np.ptp(ndc[:, 1]) <= y1 - y0)

        look_at = centre.copy()
        distance = max(width, depth)
        for _ in range(4):
            lo, hi = 1e-3, 20.0 * max(width, depth)
            for _ in range(50):  # the smallest distance that fits
                mid = (lo + hi) / 2
                lo, hi = (lo, mid) if fits(project(look_at, mid)) else (mid, hi)
            distance = hi
            ndc = project(look_at, distance)
            # Slide the target along the ground (y) until the ground's centre sits at the box's centre.
            miss = (ndc[:, 1].max() + ndc[:, 1].min()) / 2 - (y0 + y1) / 2
            look_at = look_at + np.array([0.0, miss * distance * tan_y / np.sin(e), 0.0])
        return look_at + distance * back, look_at

    # ------------------------------------------------------------------ live layer

    def needs_scenario(self, scenario: Scenario, options: ViewOptions) -> bool:
        return (
            self._scenario_key is not scenario.positions
            or self._exaggeration != options.vertical_exaggeration
        )

    def sorties(self, snapshot: Snapshot, options: ViewOptions) -> SortiePlan:
        """The drawn route's sorties (``split_route``; the last one is kept). The drawing loop asks for them
        before ``update``, outside ``server.atomic()``: at 200 clusters a split takes tens of milliseconds,
        and nothing reaches any page while an atomic block is open (a Pause's "pausing" included)."""
        heads, order = self._drawn_route(snapshot, options)
        p = snapshot.params
        key = (heads.tobytes(), order.tobytes(), id(snapshot.scenario), snapshot.uav, p.uavs, p.objective)
        if self._plan is None or self._plan[0] != key:
            plan = split_route(
                snapshot.scenario, heads, order, snapshot.uav, uavs=p.uavs, objective=p.objective
            )
            self._plan = (key, plan)
        return self._plan[1]

    @staticmethod
    def _drawn_route(snapshot: Snapshot, options: ViewOptions) -> tuple[np.ndarray, np.ndarray]:
        """The route drawn: the current one for ``route == "current"``, else the best so far."""
        if options.route == "current":
            return snapshot.heads, snapshot.order
        return snapshot.best_heads, snapshot.best_order  # "best", or a tab's "best + current"

    def update(self, snapshot: Snapshot, baseline: CentralBaseline | None, options: ViewOptions) -> bool:
        """Refresh route, drops, sinks and baseline from ``snapshot``; True if the scenario was rebuilt."""
        scenario = snapshot.scenario
        rebuilt = False
        if self.needs_scenario(scenario, options):
            self.set_scenario(scenario, options)
            rebuilt = True
        frame = self.frame
        if not self.live_only:
            self._draw_air(scenario, frame)  # the zones' prisms follow the flight height
            self._turn_wind(scenario, frame)
        heads, order = self._drawn_route(snapshot, options)
        fleet = (snapshot.uav, snapshot.params.uavs, snapshot.params.objective)
        key = (heads.tobytes(), order.tobytes(), scenario.flight_height_m, options.route, fleet)
        if key != self._route_key:
            self._route_key = key
            # Drawn as its sorties, each in its own colour (one sortie: the usual blue).
            plan = self.sorties(snapshot, options)
            self.over_battery = sum(sb.sortie_over_battery(plan))
            points, colors = sb.sortie_route(scenario, heads, order, plan, frame)
            old_length = self._route_length
            self._route_points = points
            self._route_length = sb.polyline_length(points)
            if old_length > 0:  # keep the UAV at the same fraction of its round
                self._uav_distance = self._uav_distance % old_length / old_length * self._route_length
            # The parked model waits at the route's start at flight height (above the base station, where the
            # route climbs from one), facing its first leg.
            position, yaw = sb.polyline_pose(points, sb.climb_length(points))
            self.uav_parked.position = position
            self.uav_parked.wxyz = sb.yaw_quaternion(yaw)
            segments, vertex_colors = sb.polyline_segments(points), sb.vertex_colors(colors)
            if len(segments) > self._route_capacity:  # never for a route of this scenario; kept safe
                self._add_route(len(segments))
            # Padded to the node's fixed segment count and updated in place: the node is never replaced
            # while the scenario stays, so a tab's own visibility of it (sent to that tab alone) holds.
            # (Replacing it broadcast a new node, visible, which overtook or undid a replaying tab's
            # "hidden"; a changing segment count was once drawn light grey by viser's client.)
            self.route.points, self.route.colors = _padded(segments, vertex_colors, self._route_capacity)
            self._route_drawn = len(segments)
        heads_key = (heads.tobytes(), scenario.flight_height_m, id(frame))
        if heads_key != self._heads_key:  # the sinks' nodes change less often than the order
            self._heads_key = heads_key
            self.drops.points = sb.drop_segments(scenario, heads, frame)
            sinks = frame.lift(sb.layout_positions(scenario)[heads], 0.0) + np.float32(
                [0, 0, self._sink_lift]
            )
            moved = heads != scenario.central_nodes
            colors = np.where(moved[:, None], np.uint8(MOVED_SINK_COLOR), np.uint8(CENTRE_SINK_COLOR))
            self.sinks.points = sinks.astype(np.float32)
            self.sinks.colors = colors.astype(np.uint8)
            offsets = sb.offset_segments(scenario, heads, frame)
            self.offsets.points = offsets if len(offsets) else _empty_segments()
        if baseline is not None:
            bkey = (baseline.order.tobytes(), scenario.flight_height_m, id(frame))
            if bkey != self._baseline_key:
                self._baseline_key = bkey
                points = sb.route_points(scenario, baseline.heads, baseline.order, frame)
                # A hair below the game's route, so the two never flicker where they coincide.
                self.baseline_route.points = sb.polyline_segments(points - np.float32([0, 0, frame.z(2.0)]))
        self._set_visible(self.baseline_route, options.show_central_route and baseline is not None)
        self._set_visible(self.route, options.show_game_route)
        self._set_visible(self.drops, options.show_game_route)
        shown = options.show_uav and options.show_game_route
        self._set_visible(self.uav, shown and options.fly_uav)
        self._set_visible(self.uav_parked, shown and not options.fly_uav)
        return rebuilt

    def set_layer_visibility(self, options: ViewOptions) -> None:
        """Outlines and labels (the static layer): the labels that do not overlap from the opening camera
        (each browser tab then shows those that do not overlap from its own)."""
        if self.hulls is not None:
            self._set_visible(self.hulls, options.show_hulls)
        for k, h in enumerate(self._label_handles):
            self._set_visible(h, options.show_labels and k in self.opening_labels)

    @staticmethod
    def _set_visible(handle, visible: bool) -> None:
        if handle.visible != visible:
            handle.visible = visible

    def advance_uav(self, dt: float, speed_mps: float, options: ViewOptions) -> None:
        """Move the UAV model ``dt`` seconds further along the drawn route at ``animation_speed`` x v_UAV."""
        if (
            self.frame is None
            or self._route_length <= 0
            or not (options.show_uav and options.show_game_route and options.fly_uav)
        ):
            return  # a hidden or parked model needs no pose updates (each one makes every browser redraw)
        self._uav_distance += dt * speed_mps * options.animation_speed / self.frame.units_per_scene
        self._uav_distance %= self._route_length
        position, yaw = sb.polyline_pose(self._route_points, self._uav_distance)
        self.uav.position = position
        self.uav.wxyz = sb.yaw_quaternion(yaw)
