"""No-fly zones: polygons the UAV must keep out of, and the shortest flight around them.

A zone is a simple polygon in the scenario frame (metres, x east, y north). The UAV keeps a clearance
``clearance_m`` (default ``DEFAULT_CLEARANCE_M`` = 2 m) from every zone: the *obstacle* of a zone is the
polygon inflated by the clearance, each edge moved outward by it and neighbouring edges joined with a miter
(cut by a bevel where the corner is sharper than ``MITER_LIMIT``), which contains every point within the
clearance of the polygon. A leg is *clear* when its straight segment touches no obstacle.

Lengths (``NoFlyZones.lengths``): a clear leg keeps its straight length, the very float the caller computed
(so a deployment whose legs are all clear gives exactly the same distances as one without zones). A blocked
leg p-q gets the shortest path around the obstacles through a visibility graph: its nodes are the obstacles'
convex corners pushed out by ``VERTEX_MARGIN_M`` (a shortest path around polygons bends only there), edges
join the pairs that see each other, and

    d(p, q) = min over u seen from p, v seen from q of |p - u| + D(u, v) + |v - q|

with D the all-pairs shortest paths of the graph (Floyd-Warshall). ``path`` gives the polyline of one leg
for the exports. A point inside an obstacle (a sensor in a zone, or within the clearance of one) is never
flown to; its legs keep their straight length, and ``contains`` marks it so that it is never a sink.

Everything is vectorised numpy: the segment tests run in chunks against each obstacle's edges after a
bounding-box cull. Interior rings of GeoJSON polygons (holes) are not kept: the whole outer ring is no-fly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

DEFAULT_CLEARANCE_M = 2.0
"""How far (m) every leg keeps from a zone's boundary by default."""
MITER_LIMIT = 4.0
"""A corner whose miter would reach farther than this many clearances is bevelled (two corners)."""
VERTEX_MARGIN_M = 1e-6
"""How far (m) the graph's corners sit outside the obstacles: a leg along an obstacle's edge is clear."""
_CHUNK = 1 << 21  # segment x edge tests per numpy call


class NoFlyError(ValueError):
    """A no-fly zone is malformed; the message names the zone and the problem."""


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _cross(ox, oy, ax, ay, bx, by):
    """z of (a - o) x (b - o), broadcast."""
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


def _segments_cross(a: np.ndarray, b: np.ndarray, e0: np.ndarray, e1: np.ndarray) -> np.ndarray:
    """(S, E) whether segment a-b (S, 2) meets edge e0-e1 (E, 2), touching included (closed segments)."""
    ax, ay = a[:, 0:1], a[:, 1:2]
    bx, by = b[:, 0:1], b[:, 1:2]
    cx, cy = e0[None, :, 0], e0[None, :, 1]
    dx, dy = e1[None, :, 0], e1[None, :, 1]
    o1 = _cross(ax, ay, bx, by, cx, cy)
    o2 = _cross(ax, ay, bx, by, dx, dy)
    o3 = _cross(cx, cy, dx, dy, ax, ay)
    o4 = _cross(cx, cy, dx, dy, bx, by)
    hit = (o1 * o2 <= 0) & (o3 * o4 <= 0)
    collinear = (o1 == 0) & (o2 == 0) & (o3 == 0) & (o4 == 0)
    if collinear.any():  # all four on one line: they meet only if their extents overlap
        overlap = (
            (np.minimum(ax, bx) <= np.maximum(cx, dx))
            & (np.minimum(cx, dx) <= np.maximum(ax, bx))
            & (np.minimum(ay, by) <= np.maximum(cy, dy))
            & (np.minimum(cy, dy) <= np.maximum(ay, by))
        )
        hit = np.where(collinear, overlap, hit)
    return hit


def _inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(M,) even-odd point-in-polygon (a point on the boundary may fall either way)."""
    x, y = points[:, 0:1], points[:, 1:2]
    x0, y0 = poly[None, :, 0], poly[None, :, 1]
    x1, y1 = np.roll(poly, -1, axis=0)[None, :, 0], np.roll(poly, -1, axis=0)[None, :, 1]
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (straddle & (x < xs)).sum(axis=1) % 2 == 1


def _simple(poly: np.ndarray) -> bool:
    """Whether a closed polygon's edges meet only at their shared corners."""
    v = len(poly)
    e0, e1 = poly, np.roll(poly, -1, axis=0)
    hit = _segments_cross(e0, e1, e0, e1)
    i = np.arange(v)
    near = (np.abs(i[:, None] - i[None, :]) <= 1) | (np.abs(i[:, None] - i[None, :]) == v - 1)
    return not bool((hit & ~near).any())


def _offset(poly: np.ndarray, c: float) -> tuple[np.ndarray, np.ndarray]:
    """The CCW polygon inflated by ``c`` (miter joins, bevelled past ``MITER_LIMIT``), and a (V',) mask of
    its convex corners."""
    prev = np.roll(poly, 1, axis=0)
    nxt = np.roll(poly, -1, axis=0)
    t1 = poly - prev
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = nxt - poly
    t2 /= np.linalg.norm(t2, axis=1, keepdims=True)
    n1 = np.column_stack([t1[:, 1], -t1[:, 0]])  # outward normals of a CCW polygon
    n2 = np.column_stack([t2[:, 1], -t2[:, 0]])
    convex = _cross(0.0, 0.0, t1[:, 0], t1[:, 1], t2[:, 0], t2[:, 1]) > 0
    denom = 1.0 + (n1 * n2).sum(axis=1)
    out, corner = [], []
    for i in range(len(poly)):
        if c > 0 and convex[i] and denom[i] < 2.0 / MITER_LIMIT**2:  # miter longer than MITER_LIMIT * c
            out += [poly[i] + c * (n1[i] + t1[i]), poly[i] + c * (n2[i] - t2[i])]
            corner += [True, True]
        else:
            out.append(poly[i] + c * (n1[i] + n2[i]) / denom[i])
            corner.append(bool(convex[i]))
    return np.array(out), np.array(corner)


@dataclass(frozen=True, eq=False)
class NoFlyZones:
    """Simple polygons the UAV keeps ``clearance_m`` away from (module docstring).

    Attributes:
        polygons: the zones, each a (V, 2) array of its corners in the scenario frame (m), V >= 3, not closed
            (the first corner is not repeated), in either orientation.
        names: a label per zone (for messages and exports).
        clearance_m: the distance (m) every leg keeps from every zone, >= 0.
    """

    polygons: tuple[np.ndarray, ...]
    names: tuple[str, ...] = ()
    clearance_m: float = DEFAULT_CLEARANCE_M

    def __post_init__(self) -> None:
        c = self.clearance_m
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c) or c < 0:
            raise NoFlyError(f"no-fly clearance must be a finite number >= 0 (m), got {c!r}")
        object.__setattr__(self, "clearance_m", float(c))
        names = tuple(self.names) or tuple(f"zone {i + 1}" for i in range(len(self.polygons)))
        if len(names) != len(self.polygons):
            raise NoFlyError(f"{len(self.polygons)} no-fly zones but {len(names)} names")
        object.__setattr__(self, "names", tuple(str(n) for n in names))
        polys = []
        for name, raw in zip(self.names, self.polygons):
            try:
                p = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                raise NoFlyError(f"no-fly {name}: corners must be (x, y) pairs of numbers") from None
            if p.ndim != 2 or p.shape[1] != 2:
                raise NoFlyError(f"no-fly {name}: corners must be (x, y) pairs, got shape {p.shape}")
            if not np.all(np.isfinite(p)):
                raise NoFlyError(f"no-fly {name}: a corner has a non-finite coordinate")
            if len(p) > 1 and np.array_equal(p[0], p[-1]):
                p = p[:-1]  # a closed ring (GeoJSON's) repeats its first corner
            if len(p):
                p = p[np.any(p != np.roll(p, 1, axis=0), axis=1)] if len(p) > 1 else p
            if len(p) < 3:
                raise NoFlyError(f"no-fly {name}: a polygon needs at least 3 distinct corners, got {len(p)}")
            area = _signed_area(p)
            if not _simple(p):
                raise NoFlyError(f"no-fly {name}: the polygon intersects itself")
            if area == 0:
                raise NoFlyError(f"no-fly {name}: the polygon has no area")
            polys.append(p.copy())
        object.__setattr__(self, "polygons", tuple(polys))
        for name, ob in zip(self.names, self.obstacles):
            if not _simple(ob):
                raise NoFlyError(
                    f"no-fly {name}: inflated by the {self.clearance_m:g} m clearance the polygon "
                    "intersects itself (a notch narrower than twice the clearance)"
                )

    # ----------------------------------------------------------------- geometry

    @cached_property
    def _inflated(self) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        obstacles, corners = [], []
        for p in self.polygons:
            ccw = p if _signed_area(p) > 0 else p[::-1]
            ob, _ = _offset(ccw, self.clearance_m)
            obstacles.append(ob)
            far, convex_far = _offset(ccw, self.clearance_m + VERTEX_MARGIN_M)
            corners.append(far[convex_far])
        pts = np.vstack(corners) if corners else np.zeros((0, 2))
        return tuple(obstacles), pts

    @property
    def obstacles(self) -> tuple[np.ndarray, ...]:
        """The zones inflated by the clearance (CCW (V', 2) arrays): what a leg must not touch."""
        return self._inflated[0]

    @cached_property
    def _edges(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per obstacle: edge starts, edge ends, bounding box (xmin, ymin, xmax, ymax)."""
        out = []
        for ob in self.obstacles:
            out.append((ob, np.roll(ob, -1, axis=0), np.concatenate([ob.min(axis=0), ob.max(axis=0)])))
        return out

    @cached_property
    def graph_vertices(self) -> np.ndarray:
        """(U, 2) the visibility graph's corners: convex corners of the obstacles, just outside them, less any
        that lies inside another obstacle."""
        pts = self._inflated[1]
        return pts[~self.contains(pts)] if len(pts) else pts

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(M,) True where a point lies inside an obstacle: in a zone, or within its clearance."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.zeros(len(pts), dtype=bool)
        for ob, _, box in self._edges:
            near = (
                (pts[:, 0] >= box[0]) & (pts[:, 0] <= box[2]) & (pts[:, 1] >= box[1]) & (pts[:, 1] <= box[3])
            )
            if near.any():
                out[near] |= _inside(pts[near], ob)
        return out

    def zone_of(self, point: np.ndarray) -> int | None:
        """Index of the first obstacle holding ``point``, or None."""
        p = np.asarray(point, dtype=float).reshape(1, 2)
        for i, ob in enumerate(self.obstacles):
            if _inside(p, ob)[0]:
                return i
        return None

    def blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(S,) whether segment a[s]-b[s] touches an obstacle (either end inside one included)."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        out = self.contains(a) | self.contains(b)
        lo = np.minimum(a, b)
        hi = np.maximum(a, b)
        for e0, e1, box in self._edges:
            idx = np.flatnonzero(
                ~out
                & (lo[:, 0] <= box[2])
                & (hi[:, 0] >= box[0])
                & (lo[:, 1] <= box[3])
                & (hi[:, 1] >= box[1])
            )
            step = max(1, _CHUNK // len(e0))
            for s in range(0, len(idx), step):
                part = idx[s : s + step]
                out[part] |= _segments_cross(a[part], b[part], e0, e1).any(axis=1)
        return out

    @cached_property
    def _graph(self) -> tuple[np.ndarray, np.ndarray]:
        """(U, U) shortest lengths between graph corners, and the next corner on each path (-1: none)."""
        v = self.graph_vertices
        u = len(v)
        i, j = np.triu_indices(u, 1)
        d = np.full((u, u), np.inf)
        np.fill_diagonal(d, 0.0)
        if len(i):
            ok = ~self.blocked(v[i], v[j])
            length = np.sqrt(((v[i[ok]] - v[j[ok]]) ** 2).sum(axis=-1))
            d[i[ok], j[ok]] = length
            d[j[ok], i[ok]] = length
        nxt = np.where(np.isfinite(d), np.arange(u)[None, :], -1)
        for k in range(u):  # Floyd-Warshall, one corner at a time over the whole matrix
            via = d[:, k : k + 1] + d[k : k + 1, :]
            better = via < d
            d = np.where(better, via, d)
            nxt = np.where(better, nxt[:, k : k + 1], nxt)
        return d, nxt

    def _sight(self, points: np.ndarray) -> np.ndarray:
        """(M, U) straight length from each point to each graph corner it sees (inf where it does not)."""
        v = self.graph_vertices
        m, u = len(points), len(v)
        out = np.full((m, u), np.inf)
        if m and u:
            pi, vi = np.repeat(np.arange(m), u), np.tile(np.arange(u), m)
            ok = ~self.blocked(points[pi], v[vi])
            out[pi[ok], vi[ok]] = np.sqrt(((points[pi[ok]] - v[vi[ok]]) ** 2).sum(axis=-1))
        return out

    def _via(self, sight: np.ndarray) -> np.ndarray:
        """(M, U) min over u of sight[m, u] + D(u, v): the shortest way from each point to each corner v
        through the graph (a min-plus product, in chunks)."""
        d, _ = self._graph
        out = np.empty_like(sight)
        step = max(1, _CHUNK // max(1, d.size))
        for s in range(0, len(sight), step):
            out[s : s + step] = (sight[s : s + step, :, None] + d[None, :, :]).min(axis=1)
        return out

    # ----------------------------------------------------------------- lengths and paths

    def lengths(
        self, a: np.ndarray, b: np.ndarray, straight: np.ndarray, symmetric: bool = False
    ) -> np.ndarray:
        """(M, N) flight lengths between points a (M, 2) and b (N, 2): ``straight`` where the segment is clear
        (the same floats), the shortest path around the obstacles where it is blocked; the straight length
        again where either end lies inside an obstacle (never flown) or no path exists.

        ``symmetric``: a and b are the same points and ``straight`` is symmetric; only i < j is tested.
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        out = np.array(straight, dtype=float, copy=True)
        if not self.polygons or not len(a) or not len(b):
            return out
        if symmetric:
            i, j = np.triu_indices(len(a), 1)
        else:
            i, j = np.repeat(np.arange(len(a)), len(b)), np.tile(np.arange(len(b)), len(a))
        in_a, in_b = self.contains(a), self.contains(b)
        keep = ~(in_a[i] | in_b[j])
        i, j = i[keep], j[keep]
        hit = self.blocked(a[i], b[j])
        i, j = i[hit], j[hit]
        if not len(i):
            return out
        sa = self._sight(a)
        via = self._via(sa)  # (M, U): p -> ... -> v
        sb = sa if symmetric else self._sight(b)  # (N, U): v -> q
        around = np.empty(len(i))
        step = max(1, _CHUNK // max(1, via.shape[1]))
        for s in range(0, len(i), step):
            around[s : s + step] = (via[i[s : s + step]] + sb[j[s : s + step]]).min(axis=1)
        ok = np.isfinite(around)
        out[i[ok], j[ok]] = around[ok]
        if symmetric:
            out[j[ok], i[ok]] = around[ok]
        return out

    def path(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(L, 2) the polyline the UAV flies from p to q: [p, q] for a clear leg (or one with an end inside an
        obstacle, or no way around), else p, the graph corners it bends at, q."""
        p = np.asarray(p, dtype=float).reshape(2)
        q = np.asarray(q, dtype=float).reshape(2)
        straight = np.array([p, q])
        if not self.polygons or not self.blocked(p[None], q[None])[0] or self.contains(straight).any():
            return straight
        d, nxt = self._graph
        sp, sq = self._sight(straight)
        total = sp[:, None] + d + sq[None, :]
        if not np.isfinite(total).any():
            return straight
        u, v = np.unravel_index(int(np.argmin(total)), total.shape)
        corners = [u]
        while corners[-1] != v:
            corners.append(int(nxt[corners[-1], v]))
        return np.vstack([p, self.graph_vertices[corners], q])

    # ----------------------------------------------------------------- JSON

    def to_dict(self) -> dict[str, Any]:
        """The scenario JSON's ``no_fly`` entry: corners in the scenario frame (m)."""
        return {
            "clearance_m": self.clearance_m,
            "zones": [
                {"name": n, "polygon": [[float(x), float(y)] for x, y in p]}
                for n, p in zip(self.names, self.polygons)
            ],
        }

    @classmethod
    def from_dict(cls, doc: Any, source: str = "no_fly") -> NoFlyZones:
        """Read a ``no_fly`` entry; ``NoFlyError`` naming the first problem."""
        if not isinstance(doc, dict) or not isinstance(doc.get("zones"), list):
            raise NoFlyError(f"{source}: must be an object with a 'zones' list")
        polys, names = [], []
        for i, z in enumerate(doc["zones"]):
            if not isinstance(z, dict) or not isinstance(z.get("polygon"), list):
                raise NoFlyError(f"{source}: zones[{i}] must be an object with a 'polygon' list of [x, y]")
            names.append(str(z.get("name", f"zone {i + 1}")))
            polys.append(z["polygon"])
        try:
            return cls(tuple(polys), tuple(names), doc.get("clearance_m", DEFAULT_CLEARANCE_M))
        except NoFlyError as e:
            raise NoFlyError(f"{source}: {e}") from None
