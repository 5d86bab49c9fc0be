"""Pure scene builders: a scenario and a route in, numpy arrays for viser's scene nodes out.

Nothing here touches viser. Scene coordinates are scenario coordinates divided by
``SceneFrame.units_per_scene`` (kilometres for a metric scenario) so that every value stays small and keeps
its precision in float32 (and even in viser's default float16 point clouds); +z is up, the ground is z = 0.

Shapes are written out: ``(N, 3)`` points, ``(S, 2, 3)`` line segments (start and end of each segment),
``(S, 2, 3)`` uint8 colours for per-vertex segment colours.
"""

from __future__ import annotations

import colorsys
import functools
import math
from dataclasses import dataclass

import numpy as np

from core.model.scenario import Scenario
from core.model.sorties import SortiePlan

# Tableau-20 without its greys: clear on a light ground, distinct for neighbouring cluster indices.
_BASE_PALETTE = np.array(
    [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (188, 189, 34),
        (23, 190, 207),
        (174, 199, 232),
        (255, 187, 120),
        (152, 223, 138),
        (255, 152, 150),
        (197, 176, 213),
        (196, 156, 148),
        (247, 182, 210),
        (219, 219, 141),
        (158, 218, 229),
    ],
    dtype=np.uint8,
)


@dataclass(frozen=True)
class SceneFrame:
    """How scenario coordinates map to the scene.

    Attributes:
        origin: (2,) the scenario point drawn at scene (0, 0).
        units_per_scene: scenario units (metres for a metric scenario) per scene unit.
        unit_label: the scene unit in words ("km", or "1000 units" for a GTSPLIB instance).
        extent: (xmin, ymin, xmax, ymax) of the ground in scenario units, rounded out to whole grid cells.
        cell: grid cell size in scenario units (a round number: 100, 250, 500, 1000 ...).
        vertical_exaggeration: heights are drawn this many times taller than the plan's scale.
    """

    origin: np.ndarray
    units_per_scene: float
    unit_label: str
    extent: tuple[float, float, float, float]
    cell: float
    vertical_exaggeration: float = 1.0

    def xy(self, points: np.ndarray) -> np.ndarray:
        """(M, 2) scenario points -> (M, 2) scene points."""
        return (np.asarray(points, dtype=float).reshape(-1, 2) - self.origin) / self.units_per_scene

    def z(self, height_m: float) -> float:
        """Scene height of ``height_m`` metres above the ground (with the vertical exaggeration)."""
        return float(height_m) / self.units_per_scene * self.vertical_exaggeration

    def lift(self, points: np.ndarray, height_m: float = 0.0) -> np.ndarray:
        """(M, 2) scenario points -> (M, 3) float32 scene points at ``height_m``."""
        xy = self.xy(points)
        return np.column_stack([xy, np.full(len(xy), self.z(height_m))]).astype(np.float32)

    @property
    def size(self) -> tuple[float, float]:
        """(width, depth) of the ground in scene units."""
        x0, y0, x1, y1 = self.extent
        return (x1 - x0) / self.units_per_scene, (y1 - y0) / self.units_per_scene

    @property
    def centre(self) -> np.ndarray:
        """(3,) the middle of the ground in scene coordinates."""
        x0, y0, x1, y1 = self.extent
        c = self.xy(np.array([[(x0 + x1) / 2, (y0 + y1) / 2]]))[0]
        return np.array([c[0], c[1], 0.0])


def _nice_cell(span: float) -> float:
    """A round grid cell (1, 2.5 or 5 times a power of ten) giving about 8 to 20 cells over ``span``."""
    raw = max(span, 1e-9) / 14.0
    power = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.5, 5.0, 10.0):
        if raw <= m * power:
            return m * power
    return 10.0 * power


def layout_positions(scenario: Scenario) -> np.ndarray:
    """(N, 2) positions to draw: the scenario's own, or a classical-MDS layout of its distances.

    An explicit-distance instance read without display data has all-zero positions; classical
    multidimensional scaling of its distance matrix gives a faithful plane drawing instead.
    """
    pos = scenario.positions
    if scenario.distance != "explicit" or (len(pos) and np.ptp(pos, axis=0).max() > 0):
        return pos
    d = scenario.distance_matrix[: scenario.num_sensors, : scenario.num_sensors]
    d = (d + d.T) / 2.0
    n = len(d)
    centring = np.eye(n) - np.full((n, n), 1.0 / n)
    gram = -0.5 * centring @ (d**2) @ centring
    values, vectors = np.linalg.eigh(gram)
    top = np.argsort(values)[::-1][:2]
    return vectors[:, top] * np.sqrt(np.clip(values[top], 0.0, None))


def scene_frame(scenario: Scenario, vertical_exaggeration: float = 1.0) -> SceneFrame:
    """The frame for ``scenario``: kilometres for metric scenarios, a power of ten of units otherwise.

    The ground spans the sensors and the base station, rounded out to whole grid cells; for the paper's
    setting (7 km x 2 km, base at the left edge) that is exactly the deployment area.
    """
    pts = layout_positions(scenario)
    if scenario.has_base:
        pts = np.vstack([pts, scenario.sites])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = float(max(hi - lo))
    cell = _nice_cell(span)
    extent = (
        math.floor(lo[0] / cell) * cell,
        math.floor(lo[1] / cell) * cell,
        math.ceil(hi[0] / cell) * cell,
        math.ceil(hi[1] / cell) * cell,
    )
    if extent[2] - extent[0] < cell:
        extent = (extent[0], extent[1], extent[0] + cell, extent[3])
    if extent[3] - extent[1] < cell:
        extent = (extent[0], extent[1], extent[2], extent[1] + cell)
    if scenario.distance == "euclidean":
        units, label = 1000.0, "km"
    else:  # GTSPLIB coordinates have no unit: pick a power of ten that keeps the scene around 1-10 units.
        units = 10.0 ** math.floor(math.log10(max(span, 1e-9)))
        label = f"{units:g} units"
    return SceneFrame(
        origin=np.array([0.0, 0.0]) if scenario.distance == "euclidean" else np.array(extent[:2]),
        units_per_scene=units,
        unit_label=label,
        extent=extent,
        cell=cell,
        vertical_exaggeration=float(vertical_exaggeration),
    )


# ---------------------------------------------------------------------------------------------- colours


def cluster_palette(num_clusters: int) -> np.ndarray:
    """(K, 3) uint8 colours, one per cluster; beyond 18 clusters the palette repeats darker."""
    out = np.empty((num_clusters, 3), dtype=np.uint8)
    n = len(_BASE_PALETTE)
    for k in range(num_clusters):
        r, g, b = _BASE_PALETTE[k % n] / 255.0
        cycle = k // n
        if cycle:
            h, light, s = colorsys.rgb_to_hls(r, g, b)
            r, g, b = colorsys.hls_to_rgb(h, max(0.2, light * (0.75**cycle)), s)
        out[k] = np.round(np.array([r, g, b]) * 255)
    return out


def sensor_colors(scenario: Scenario) -> np.ndarray:
    """(N, 3) uint8 colour of each sensor: its cluster's."""
    return cluster_palette(scenario.num_clusters)[scenario.cluster]


# ---------------------------------------------------------------------------------------------- ground


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(H, 2) convex hull of (M, 2) points, counter-clockwise, no repeated first point (Andrew's chain)."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def closed_loop_segments(loop: np.ndarray) -> np.ndarray:
    """(L, 3) points of a closed loop -> (L, 2, 3) segments joining each point to the next (and back)."""
    loop = np.asarray(loop, dtype=np.float32)
    return np.stack([loop, np.roll(loop, -1, axis=0)], axis=1)


def circle_loop(centre: np.ndarray, radius: float, sections: int = 24) -> np.ndarray:
    """(sections, 2) points on a circle."""
    t = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    return np.asarray(centre, dtype=float) + radius * np.column_stack([np.cos(t), np.sin(t)])


def hull_segments(
    scenario: Scenario, frame: SceneFrame, pad_scene: float, z: float = 0.002
) -> tuple[np.ndarray, np.ndarray]:
    """Each cluster's outline on the ground: its convex hull pushed out by ``pad_scene`` scene units.

    Returns (S, 2, 3) float32 segments and their (S, 2, 3) uint8 colours (the cluster's). A cluster of one
    or two sensors (or all on a line) gets a circle around them instead.
    """
    palette = cluster_palette(scenario.num_clusters)
    pts = frame.xy(layout_positions(scenario))
    segments, colors = [], []
    for k, idx in enumerate(scenario.members):
        cluster_pts = pts[idx]
        hull = convex_hull(cluster_pts)
        centre = cluster_pts.mean(axis=0)
        if len(hull) < 3 or _area(hull) < 1e-12:
            radius = float(np.max(np.linalg.norm(cluster_pts - centre, axis=1), initial=0.0)) + pad_scene
            loop = circle_loop(centre, radius)
        else:
            away = hull - centre
            norm = np.linalg.norm(away, axis=1, keepdims=True)
            loop = hull + away / np.maximum(norm, 1e-12) * pad_scene
        seg = closed_loop_segments(np.column_stack([loop, np.full(len(loop), z)]))
        segments.append(seg)
        colors.append(np.broadcast_to(palette[k], seg.shape).astype(np.uint8))
    return np.concatenate(segments).astype(np.float32), np.concatenate(colors)


UNIT_QUAD = (
    np.array([[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]], dtype=np.float32),
    np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32),
)
"""A 1 x 1 square in the xy plane facing +z: (4, 3) vertices and (2, 3) faces."""


def segment_quads(segments: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat ground segments as instances of ``UNIT_QUAD``: a ``width`` wide strip along each segment.

    Returns (S, 3) centres, (S, 4) wxyz rotations about +z and (S, 3) per-axis scales (length, width, 1).
    Drawn as one batched mesh, this costs a browser without a GPU far less than screen-space lines.
    """
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    d = seg[:, 1] - seg[:, 0]
    yaw = np.arctan2(d[:, 1], d[:, 0])
    wxyz = np.column_stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)])
    # Each strip is one width longer than its segment, so neighbouring strips overlap at the corners.
    length = np.linalg.norm(d[:, :2], axis=1) + width
    scales = np.column_stack([length, np.full(len(seg), width), np.ones(len(seg))])
    return (
        seg.mean(axis=1).astype(np.float32),
        wxyz.astype(np.float32),
        scales.astype(np.float32),
    )


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def cluster_label_positions(scenario: Scenario, frame: SceneFrame, below: bool = False) -> np.ndarray:
    """(K, 3) where to put each cluster's label on the ground: centred just above the top of its sensors
    (``below``: just below their bottom)."""
    pts = frame.xy(layout_positions(scenario))
    gap = frame.cell / frame.units_per_scene * 0.25
    out = np.empty((scenario.num_clusters, 3), dtype=np.float32)
    for k, idx in enumerate(scenario.members):
        p = pts[idx]
        y = p[:, 1].min() - gap if below else p[:, 1].max() + gap
        out[k] = (p[:, 0].mean(), y, 0.0)
    return out


def project_to_screen(
    points: np.ndarray,
    camera_position: np.ndarray,
    look_at: np.ndarray,
    fov_deg: float,
    width_px: float,
    height_px: float,
) -> np.ndarray:
    """(N, 3) scene points -> (N, 2) pixel positions (x right, y down) in a ``width_px`` x ``height_px`` view
    of a perspective camera with +z up and vertical field ``fov_deg``; points behind it become NaN."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    forward = np.asarray(look_at, dtype=float) - np.asarray(camera_position, dtype=float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = p - np.asarray(camera_position, dtype=float)
    z = rel @ forward
    tan_y = math.tan(math.radians(fov_deg) / 2)
    tan_x = tan_y * width_px / height_px
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.column_stack([(rel @ right) / z / tan_x, (rel @ up) / z / tan_y])
    ndc[z <= 0] = np.nan
    return np.column_stack([(ndc[:, 0] + 1) / 2 * width_px, (1 - ndc[:, 1]) / 2 * height_px])


def label_size_px(text: str, em_px: float) -> tuple[float, float]:
    """(width, height) in pixels of a scene label of ``text`` drawn ``em_px`` pixels tall per em, with its
    background padding (a slight overestimate, so labels judged apart do not touch)."""
    return (0.62 * len(text) + 0.7) * em_px, 1.45 * em_px


def declutter_labels(
    candidates: list[list[tuple[float, float, str]]],
    sizes: list[tuple[float, float]],
    blocked: list[tuple[float, float, float, float]] = (),
    margin_px: float = 2.0,
) -> list[int | None]:
    """Pick a place for each label, or none, so that no two placed labels (and no ``blocked`` box) overlap.

    Args:
        candidates: for each label, in order of preference, (x, y, anchor) screen positions in pixels
            (y down); anchor "bottom" means the label sits above (x, y), "top" below it.
        sizes: (width, height) of each label in pixels.
        blocked: (x0, y0, x1, y1) boxes no label may cover (another label, the base station).
        margin_px: the least gap kept between two boxes.

    Returns:
        For each label, the index of its chosen candidate, or None where every candidate collides. Labels
        are placed greedily in their order (an earlier label wins a contested place).
    """
    taken = [tuple(b) for b in blocked]
    chosen: list[int | None] = []
    for options, (w, h) in zip(candidates, sizes):
        pick = None
        for i, (x, y, anchor) in enumerate(options):
            if not (math.isfinite(x) and math.isfinite(y)):
                continue
            top = y - h if anchor == "bottom" else y
            box = (x - w / 2 - margin_px, top - margin_px, x + w / 2 + margin_px, top + h + margin_px)
            if all(box[2] <= t[0] or t[2] <= box[0] or box[3] <= t[1] or t[3] <= box[1] for t in taken):
                pick = i
                taken.append(box)
                break
        chosen.append(pick)
    return chosen


def place_cluster_labels(
    scenario: Scenario,
    frame: SceneFrame,
    camera_position: np.ndarray,
    look_at: np.ndarray,
    marker: float,
    view_px: tuple[float, float] = (1040.0, 800.0),
    font_screen_scale: float = 0.7,
    fov_deg: float = 45.0,
) -> dict[int, tuple[np.ndarray, str]]:
    """Which clusters get a label, and where: {cluster index: ((3,) scene position, viser anchor)}.

    Seen from the camera (a ``view_px`` view; viser draws screen labels 12 px tall per 800 px of view
    height, so only the aspect matters), a label goes above its cluster, else below it, else it is left
    out, so that no two labels, and no label and the base station's box and label, overlap. At 100
    clusters on the paper's 7 km x 2 km area about half keep one; the Per cluster table lists them all.
    ``marker``: the scene's marker size (the base station's box and label offsets are multiples of it).
    """
    width, height = view_px

    def project(points: np.ndarray) -> np.ndarray:
        return project_to_screen(points, camera_position, look_at, fov_deg, width, height)

    em = 12.0 * font_screen_scale * height / 800.0
    above = cluster_label_positions(scenario, frame)
    below = cluster_label_positions(scenario, frame, below=True)
    px_above, px_below = project(above), project(below)
    candidates = [[(*px_above[k], "bottom"), (*px_below[k], "top")] for k in range(scenario.num_clusters)]
    sizes = [label_size_px(f"C{int(c)}", em) for c in scenario.cluster_ids]
    blocked: list[tuple[float, float, float, float]] = []
    if scenario.has_base:  # the base station's box, and its label anchored bottom-left beside it
        b = frame.lift(scenario.base_station[None, :], 0.0)[0]
        (bx, by), (lx, ly) = project(np.array([b, b + np.array([marker * 2.0, marker * 3.0, marker * 3.5])]))
        lw, lh = label_size_px("Base station", 12.0 * 0.85 * height / 800.0)
        box_px = max(6.0, float(np.ptp(project(np.array([b, b + [marker * 3.0, 0.0, 0.0]]))[:, 0])))
        blocked += [(lx, ly - lh, lx + lw, ly), (bx - box_px, by - 2 * box_px, bx + box_px, by + box_px)]
    chosen = declutter_labels(candidates, sizes, blocked)
    places, anchors = (above, below), ("bottom-center", "top-center")
    return {k: (places[c][k], anchors[c]) for k, c in enumerate(chosen) if c is not None}


def label_places(
    scenario: Scenario, frame: SceneFrame, placed: dict[int, tuple[np.ndarray, str]]
) -> dict[int, tuple[np.ndarray, str]]:
    """Every cluster's label place: ``placed``'s (``place_cluster_labels``, from the opening camera) where
    it has one, else just above the cluster's sensors."""
    above = cluster_label_positions(scenario, frame)
    return {k: placed.get(k, (above[k], "bottom-center")) for k in range(scenario.num_clusters)}


def visible_labels(
    places: dict[int, tuple[np.ndarray, str]],
    texts: dict[int, str],
    camera_position: np.ndarray,
    look_at: np.ndarray,
    fov_deg: float,
    view_px: tuple[float, float],
    font_screen_scale: float = 0.7,
) -> frozenset[int]:
    """The labels one page can show without overlap, seen from its camera in its ``view_px`` canvas.

    Labels nearer the camera go first (a label hides only behind nearer ones), so zooming in on a part of a
    large area shows more of its labels and zooming out thins them; labels off the canvas are left out.
    ``places``: {cluster: (scene position, viser anchor)}; ``texts``: each label's text.
    """
    if not places:
        return frozenset()
    width, height = view_px
    keys = sorted(places)
    points = np.array([places[k][0] for k in keys], dtype=float)
    px = project_to_screen(points, camera_position, look_at, fov_deg, width, height)
    depth = np.linalg.norm(points - np.asarray(camera_position, dtype=float), axis=1)
    em = 12.0 * font_screen_scale * height / 800.0
    ordered = [keys[i] for i in np.argsort(depth, kind="stable")]
    at = {k: px[i] for i, k in enumerate(keys)}
    candidates, sizes = [], []
    for k in ordered:
        x, y = at[k]
        w, h = label_size_px(texts[k], em)
        inside = x - w / 2 >= 0 and x + w / 2 <= width and y - h >= 0 and y + h <= height
        side = "bottom" if places[k][1].startswith("bottom") else "top"
        candidates.append([(x, y, side)] if inside else [])
        sizes.append((w, h))
    chosen = declutter_labels(candidates, sizes)
    return frozenset(k for k, c in zip(ordered, chosen) if c is not None)


def ring_mesh(
    centres: np.ndarray, inner: float, outer: float, z: float = 0.003, sections: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """Flat annuli (rings of width ``outer - inner``) around (K, 2) scene points at height ``z``, as one
    triangle mesh: (K * 2 * sections, 3) float32 vertices and (K * 2 * sections, 3) uint32 faces, facing +z.

    One mesh draws every ring in a single cheap draw call; a browser without a GPU rasterises thousands of
    screen-space line segments far more slowly than a few thousand plain triangles.
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    t = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    unit = np.column_stack([np.cos(t), np.sin(t)])
    ring = np.concatenate([unit * inner, unit * outer])  # (2 S, 2): inner loop, then outer loop
    vertices = (c[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    vertices = np.column_stack([vertices, np.full(len(vertices), z)]).astype(np.float32)
    i = np.arange(sections)
    j = (i + 1) % sections
    one = np.concatenate(
        [np.column_stack([i, sections + i, sections + j]), np.column_stack([i, sections + j, j])]
    )
    faces = (one[None, :, :] + (2 * sections * np.arange(len(c)))[:, None, None]).reshape(-1, 3)
    return vertices, faces.astype(np.uint32)


def ground_ticks(frame: SceneFrame) -> list[tuple[str, np.ndarray]]:
    """Axis labels along the ground's lower and left edges: (text, (3,) scene position) pairs.

    One label per grid section (every 1 km for the paper's area), in the frame's unit.
    """
    x0, y0, x1, y1 = frame.extent
    step = frame.cell * 2 if (x1 - x0) / frame.cell > 10 else frame.cell
    out = []
    scale = frame.units_per_scene

    def fmt(v: float) -> str:
        return f"{v / scale:g}"

    for x in np.arange(x0, x1 + step / 2, step):
        out.append((fmt(x), frame.lift(np.array([[x, y0]]))[0] + np.array([0.0, -0.12 * step / scale, 0.0])))
    for y in np.arange(y0 + step, y1 + step / 2, step):
        out.append((fmt(y), frame.lift(np.array([[x0, y]]))[0] + np.array([-0.12 * step / scale, 0.0, 0.0])))
    return out


def scale_bar(frame: SceneFrame) -> tuple[np.ndarray, np.ndarray, str]:
    """A scale bar under the ground's lower-right corner: (S, 2, 3) segments, (3,) label position, label.

    The bar is 1 km long for a metric scenario (one scene unit), with end ticks.
    """
    _, y0, x1, _ = frame.extent
    length = frame.units_per_scene if frame.unit_label == "km" else frame.cell * 2
    end = frame.xy(np.array([[x1, y0]]))[0] + np.array([0.0, -0.6 * frame.cell / frame.units_per_scene])
    start = end - np.array([length / frame.units_per_scene, 0.0])
    tick = 0.05 * frame.cell / frame.units_per_scene
    z = 0.004
    segs = np.array(
        [
            [[*start, z], [*end, z]],
            [[start[0], start[1] - tick, z], [start[0], start[1] + tick, z]],
            [[end[0], end[1] - tick, z], [end[0], end[1] + tick, z]],
        ],
        dtype=np.float32,
    )
    label = "1 km" if frame.unit_label == "km" else f"{length:g} units"
    if frame.vertical_exaggeration != 1.0:
        label += f" · heights ×{frame.vertical_exaggeration:g}"
    label_pos = np.array([(start[0] + end[0]) / 2, start[1] - 2.0 * tick, z], dtype=np.float32)
    return segs, label_pos, label


# ---------------------------------------------------------------------------------------------- routes


def route_points(
    scenario: Scenario,
    heads: np.ndarray,
    order: np.ndarray,
    frame: SceneFrame,
    height_m: float | None = None,
    site: int = 0,
) -> np.ndarray:
    """(P, 3) float32 polyline the UAV flies: through ``heads[order]`` at height h, closed.

    With a base station: base (or launch site ``site``) on the ground -> climb to h -> every sink in order
    -> back over it -> descend. Without one (a GTSPLIB cycle): the closed cycle through the sinks at h.
    """
    h = scenario.flight_height_m if height_m is None else height_m
    layout = layout_positions(scenario)
    sinks = layout[np.asarray(heads, dtype=np.int64)[np.asarray(order, dtype=np.int64)]]
    if scenario.has_base:
        base = scenario.sites[site][None, :]
        top = frame.lift(detoured(scenario, np.vstack([base, sinks, base])), h)
        ground = frame.lift(base, 0.0)
        return np.vstack([ground, top, ground]).astype(np.float32)
    return frame.lift(detoured(scenario, np.vstack([sinks, sinks[:1]])), h)


def leg_path(scenario: Scenario, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(L, 2) the polyline flown from p to q (scenario coordinates): [p, q], or around the scenario's no-fly
    zones through the corners it bends at (``NoFlyZones.path``, what the exports fly). Kept per leg on the
    zones: the scene redraws the route at every change of the order, and most legs stay."""
    zones = scenario.no_fly
    if zones is None:
        return np.array([p, q], dtype=float)
    cache = zones.__dict__.setdefault("_scene_paths", {})
    key = (np.asarray(p, float).tobytes(), np.asarray(q, float).tobytes())
    path = cache.get(key)
    if path is None:
        if len(cache) >= 65536:
            cache.clear()
        path = cache[key] = zones.path(p, q)
    return path


def detoured(scenario: Scenario, stops: np.ndarray) -> np.ndarray:
    """(M, 2) the polyline through ``stops`` (scenario coordinates) with each leg bent around the scenario's
    no-fly zones (``leg_path``); ``stops`` itself without zones."""
    stops = np.asarray(stops, dtype=float)
    if scenario.no_fly is None or len(stops) < 2:
        return stops
    out = [stops[:1]]
    for p, q in zip(stops[:-1], stops[1:]):
        out.append(leg_path(scenario, p, q)[1:])
    return np.vstack(out)


def detour_corner_bound(scenario: Scenario) -> int:
    """The most corners one leg can bend at around the scenario's no-fly zones (0 without zones): a
    shortest path visits each corner of the visibility graph at most once."""
    return 0 if scenario.no_fly is None else len(scenario.no_fly.graph_vertices)


SORTIE_COLORS: tuple[tuple[str, tuple[int, int, int]], ...] = (
    ("blue", (20, 90, 210)),
    ("orange", (235, 120, 0)),
    ("green", (0, 150, 60)),
    ("purple", (140, 60, 190)),
    ("teal", (0, 150, 160)),
    ("brown", (140, 80, 30)),
    ("pink", (220, 60, 160)),
    ("olive", (120, 130, 0)),
    ("navy", (20, 30, 110)),
    ("sky blue", (90, 175, 235)),
    ("lime", (120, 200, 40)),
    ("magenta", (170, 0, 170)),
    ("slate", (90, 110, 140)),
    ("tan", (200, 160, 100)),
    ("dark green", (0, 85, 40)),
    ("lavender", (175, 145, 235)),
)
"""The first 16 sorties' colours (one sortie: the first, the route's usual blue); the names are what the
sortie list says. Later sorties get generated colours (``sortie_color``); none is red or yellow, the
colours of a sortie over the usable battery."""
OVER_BATTERY_COLORS = ((230, 0, 0), (255, 200, 0))
"""A sortie that needs more than the usable battery is drawn in red and yellow dashes (its legs at flight
height cut into ``OVER_BATTERY_DASHES`` pieces, alternately red and yellow; its climb and descent red)."""
OVER_BATTERY_DASHES = 4
DRIVE_COLOR = (150, 150, 150)
"""The ground line between two launch sites, where the UAV is driven from one sortie's site to the next."""


@functools.lru_cache(maxsize=4096)
def sortie_color(index: int) -> tuple[str, tuple[int, int, int]]:
    """Sortie ``index``'s name and colour: ``SORTIE_COLORS``, then hues stepped by the golden angle away
    from red and yellow at three lightnesses, each new colour differing from every earlier one (checked up
    to sortie 256)."""
    if index < len(SORTIE_COLORS):
        return SORTIE_COLORS[index]
    taken = {c for _, c in SORTIE_COLORS} | set(OVER_BATTERY_COLORS)
    taken |= {sortie_color(i)[1] for i in range(len(SORTIE_COLORS), index)}
    step = index - len(SORTIE_COLORS)
    while True:
        hue = (70.0 + (step * 137.508) % 260.0) / 360.0  # 70 to 330 degrees: no red, orange or yellow
        lightness = (0.35, 0.55, 0.45)[step % 3]
        rgb = tuple(int(round(v * 255)) for v in colorsys.hls_to_rgb(hue, lightness, 0.75))
        if rgb not in taken:
            return f"colour {index + 1}", rgb
        step += 1


def sortie_over_battery(plan: SortiePlan) -> list[bool]:
    """For each sortie of ``plan``: does it need more than the usable battery?"""
    return [x.energy_j > plan.usable_energy_j for x in plan.sorties]


def _dashed(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An over-battery sortie's polyline with each leg at flight height cut into ``OVER_BATTERY_DASHES``
    pieces, and its segments' colours (the pieces alternately red and yellow, climb and descent red)."""
    red, yellow = (np.uint8(c) for c in OVER_BATTERY_COLORS)
    out, colors = [points[:1]], []
    for a, b in zip(points[:-1], points[1:]):
        if np.isclose(a[2], b[2]) and not np.allclose(a, b):
            t = np.linspace(0.0, 1.0, OVER_BATTERY_DASHES + 1)[1:, None]
            out.append(a + t * (b - a))
            colors += [red if i % 2 == 0 else yellow for i in range(OVER_BATTERY_DASHES)]
        else:
            out.append(b[None, :])
            colors.append(red)
    pts = np.vstack(out).astype(np.float32)
    return pts, np.broadcast_to(np.array(colors, dtype=np.uint8)[:, None, :], (len(colors), 2, 3))


def vertex_colors(colors: np.ndarray) -> np.ndarray:
    """sRGB uint8 colours as viser's client wants them per vertex: linear ((c / 255)^2.2), which it encodes
    to sRGB again for the screen. (A node's single colour is taken as sRGB; per-vertex colours sent as
    sRGB were drawn washed out: (20, 90, 210) showed as (106, 176, 218) in Chromium.)"""
    c = np.asarray(colors, dtype=float) / 255.0
    return np.rint(np.power(c, 2.2) * 255.0).astype(np.uint8)


def sortie_route(
    scenario: Scenario, heads: np.ndarray, order: np.ndarray, plan: SortiePlan, frame: SceneFrame
) -> tuple[np.ndarray, np.ndarray]:
    """The route flown as ``plan``'s sorties, one after the other: (P, 3) float32 polyline points and the
    (P - 1, 2, 3) uint8 colour of each of its segments (sortie i's in ``sortie_color(i)``; a sortie over
    the usable battery in red and yellow dashes, ``OVER_BATTERY_COLORS``).

    Each sortie is ``route_points`` of its stretch of the order from its site (site, climb, its sinks, back,
    descend); between sorties from two launch sites a ground line in ``DRIVE_COLOR`` joins them. A scenario
    without a base has one sortie, the closed cycle.
    """
    order = np.asarray(order, dtype=np.int64)
    over = sortie_over_battery(plan)
    if not scenario.has_base or (len(plan.sorties) <= 1 and plan.sorties[0].site == 0):
        points = route_points(scenario, heads, order, frame)
        if any(over):
            return _dashed(points)
        return points, np.broadcast_to(np.uint8(sortie_color(0)[1]), (len(points) - 1, 2, 3)).copy()
    parts, colors = [], []
    previous = None
    for i, sortie in enumerate(plan.sorties):
        pts = route_points(scenario, heads, order[sortie.start : sortie.stop], frame, site=sortie.site)
        if over[i]:
            pts, own = _dashed(pts)
        else:
            own = np.broadcast_to(np.uint8(sortie_color(i)[1]), (len(pts) - 1, 2, 3))
        if previous is None:
            colors.append(own)
        elif previous == sortie.site:  # the previous sortie ended on the ground here, where this one starts
            pts = pts[1:]
            colors.append(own)
        else:  # driven from the previous sortie's site to this one's
            colors += [np.broadcast_to(np.uint8(DRIVE_COLOR), (1, 2, 3)), own]
        parts.append(pts)
        previous = sortie.site
    return np.vstack(parts).astype(np.float32), np.concatenate(colors).astype(np.uint8)


def route_segment_bound(scenario: Scenario) -> int:
    """The most segments ``sortie_route`` can give for ``scenario``: with a base, K sinks in at most K
    sorties (K + 4 + 3 (S - 1) <= 4 K + 1 points; with launch sites every sortie may start at a new site:
    K + 4 S <= 5 K points), plus the dashes of sorties over the battery (at most 2 K legs at flight height,
    each cut into ``OVER_BATTERY_DASHES``); without one, the closed cycle's K legs, dashed. Around no-fly
    zones every leg at flight height may bend at each corner of the zones' visibility graph
    (``detour_corner_bound``), each piece dashed as well."""
    k = max(1, scenario.num_clusters)
    dashes = OVER_BATTERY_DASHES - 1
    corners = detour_corner_bound(scenario) * OVER_BATTERY_DASHES  # per leg at flight height, dashed
    if not scenario.has_base:
        return k * OVER_BATTERY_DASHES + k * corners
    return (5 * k if scenario.num_sites > 1 else 4 * k) + 2 * k * dashes + 2 * k * corners


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(P, 3) polyline -> (P - 1, 2, 3) segments."""
    p = np.asarray(points, dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def drop_segments(
    scenario: Scenario, heads: np.ndarray, frame: SceneFrame, height_m: float | None = None
) -> np.ndarray:
    """(K, 2, 3) vertical lines from the route at height h down to each sink on the ground."""
    h = scenario.flight_height_m if height_m is None else height_m
    sinks = layout_positions(scenario)[np.asarray(heads, dtype=np.int64)]
    return np.stack([frame.lift(sinks, h), frame.lift(sinks, 0.0)], axis=1)


def sink_offsets_m(scenario: Scenario, heads: np.ndarray, central: np.ndarray | None = None) -> np.ndarray:
    """(K,) distance from each cluster's central node to its chosen sink, in scenario units (m)."""
    central = scenario.central_nodes if central is None else np.asarray(central, dtype=np.int64)
    heads = np.asarray(heads, dtype=np.int64)
    return scenario.distance_matrix[central, heads].astype(float)


def offset_segments(scenario: Scenario, heads: np.ndarray, frame: SceneFrame, z: float = 0.004) -> np.ndarray:
    """(M, 2, 3) ground lines from the central node to the chosen sink, for the M clusters where they
    differ."""
    central = scenario.central_nodes
    heads = np.asarray(heads, dtype=np.int64)
    moved = np.flatnonzero(central != heads)
    layout = layout_positions(scenario)
    if not len(moved):
        return np.zeros((0, 2, 3), np.float32)
    a = frame.xy(layout[central[moved]])
    b = frame.xy(layout[heads[moved]])
    zs = np.full((len(moved), 1), z)
    return np.stack([np.hstack([a, zs]), np.hstack([b, zs])], axis=1).astype(np.float32)


def polyline_length(points: np.ndarray) -> float:
    """Total length of a (P, 3) polyline (scene units)."""
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def climb_length(points: np.ndarray) -> float:
    """The length of a route polyline's first segment if it is the vertical climb from the base (0 if the
    route starts at flight height)."""
    if len(points) < 2:
        return 0.0
    first = np.asarray(points[1], float) - np.asarray(points[0], float)
    return float(abs(first[2])) if np.allclose(first[:2], 0.0) else 0.0


def polyline_pose(points: np.ndarray, distance: float) -> tuple[np.ndarray, float]:
    """Where a craft is after flying ``distance`` (scene units, wrapping around) along a (P, 3) polyline.

    Returns its (3,) position and its heading ``yaw`` (radians, counter-clockwise from +x) along the
    horizontal direction of the current leg (the last horizontal leg's heading while climbing/descending).
    """
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return (p[0] if len(p) else np.zeros(3)), 0.0
    legs = np.diff(p, axis=0)
    lengths = np.linalg.norm(legs, axis=1)
    total = lengths.sum()
    if total <= 0:
        return p[0].copy(), 0.0
    s = float(distance) % total
    ends = np.cumsum(lengths)
    i = int(np.searchsorted(ends, s, side="right"))
    i = min(i, len(legs) - 1)
    start = ends[i] - lengths[i]
    t = 0.0 if lengths[i] == 0 else (s - start) / lengths[i]
    pos = p[i] + t * legs[i]
    horizontal = np.linalg.norm(legs[:, :2], axis=1) > 1e-9
    j = i
    while j >= 0 and not horizontal[j]:
        j -= 1
    if j < 0:  # climbing at the start: face the first horizontal leg
        later = np.flatnonzero(horizontal)
        j = int(later[0]) if len(later) else i
    yaw = math.atan2(legs[j, 1], legs[j, 0])
    return pos, yaw


def yaw_quaternion(yaw: float) -> np.ndarray:
    """(4,) wxyz quaternion of a rotation by ``yaw`` radians about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


# ---------------------------------------------------------------------------------------------- the air


def triangulate(poly: np.ndarray) -> np.ndarray:
    """(V - 2, 3) triangles (indices into ``poly``) covering a simple (V, 2) polygon, by ear clipping (either
    orientation)."""
    p = np.asarray(poly, dtype=float)
    n = len(p)
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    idx = list(range(n)) if area >= 0 else list(range(n))[::-1]

    def cross(a, b, c) -> float:
        return (p[b, 0] - p[a, 0]) * (p[c, 1] - p[a, 1]) - (p[b, 1] - p[a, 1]) * (p[c, 0] - p[a, 0])

    out = []
    guard = 0
    while len(idx) > 3 and guard < 10 * n * n:
        guard += 1
        m = len(idx)
        for i in range(m):
            a, b, c = idx[i - 1], idx[i], idx[(i + 1) % m]
            if cross(a, b, c) <= 0:
                continue  # a reflex (or flat) corner is no ear
            inside = any(
                cross(a, b, v) >= 0 and cross(b, c, v) >= 0 and cross(c, a, v) >= 0
                for v in idx
                if v not in (a, b, c)
            )
            if not inside:
                out.append((a, b, c))
                del idx[i]
                break
        else:
            break  # numerically degenerate: fan the rest
    for i in range(1, len(idx) - 1):
        out.append((idx[0], idx[i], idx[i + 1]))
    return np.array(out, dtype=np.uint32).reshape(-1, 3)


def prism_mesh(polygons, frame: SceneFrame, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The no-fly zones as prisms from the ground up to ``height_m`` (the flight height, drawn in the frame's
    exaggeration): (V, 3) float32 vertices and (F, 3) uint32 faces of their walls and tops, one mesh."""
    verts, faces = [], []
    base = 0
    top_z = max(frame.z(height_m), 1e-4)
    for poly in polygons:
        xy = frame.xy(np.asarray(poly, dtype=float))
        n = len(xy)
        bottom = np.column_stack([xy, np.zeros(n)])
        top = np.column_stack([xy, np.full(n, top_z)])
        verts += [bottom, top]
        i = np.arange(n)
        j = (i + 1) % n
        walls = np.concatenate([np.column_stack([i, j, n + j]), np.column_stack([i, n + j, n + i])])
        faces += [walls + base, triangulate(xy).astype(np.int64) + base + n]
        base += 2 * n
    if not verts:
        return np.zeros((3, 3), np.float32), np.zeros((1, 3), np.uint32)
    return np.vstack(verts).astype(np.float32), np.vstack(faces).astype(np.uint32)


def outline_segments(polygons, frame: SceneFrame, z: float = 0.004) -> np.ndarray:
    """(S, 2, 3) float32 segments of closed polygon outlines at scene height ``z``."""
    segs = [
        closed_loop_segments(np.column_stack([frame.xy(p), np.full(len(p), z)])) for p in polygons if len(p)
    ]
    return np.concatenate(segs).astype(np.float32) if segs else np.zeros((1, 2, 3), np.float32)


WIND_ARROW_XY = np.array(
    [(-0.5, -0.07), (0.18, -0.07), (0.18, -0.2), (0.5, 0.0), (0.18, 0.2), (0.18, 0.07), (-0.5, 0.07)]
)
"""A flat arrow one unit long pointing along +x, centred on the origin."""


def wind_arrow_mesh() -> tuple[np.ndarray, np.ndarray]:
    """The arrow ``WIND_ARROW_XY`` as a flat mesh (z = 0), to be scaled, turned and placed by its node."""
    vertices = np.column_stack([WIND_ARROW_XY, np.zeros(len(WIND_ARROW_XY))]).astype(np.float32)
    return vertices, triangulate(WIND_ARROW_XY)


def wind_label(wind) -> str:
    """'wind 8 m/s from 270°' ('wind up to 8 m/s from any direction')."""
    return f"wind {wind.describe()}"


def wind_arrow_pose(frame: SceneFrame, wind, height_m: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Where the wind arrow goes: its (3,) centre, near the ground's north-east corner at flight height;
    its (4,) wxyz turn about +z, pointing where the air goes (``Wind.velocity``: east is +x, north +y); its
    length in scene units (a tenth of the ground's larger side)."""
    width, depth = frame.size
    length = 0.1 * max(width, depth)
    _, _, x1, y1 = frame.extent
    corner = frame.xy(np.array([[x1, y1]]))[0]
    centre = np.array([corner[0] - 0.75 * length, corner[1] - 0.6 * length, frame.z(height_m)])
    vx, vy = wind.velocity
    yaw = math.atan2(vy, vx) if (vx or vy) else 0.0
    return centre.astype(np.float32), yaw_quaternion(yaw), float(length)
