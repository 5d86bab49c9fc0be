"""A clustered WSN deployment: sensors, their clusters, the base station and the flight height.

Node indices are 0-based positions in ``Scenario.positions``; ``Scenario.node_ids`` keeps the ids of the
source file (sensor ids of a scenario JSON, 1-based ids of a GTSPLIB file) for every output a person reads.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from core.model.nofly import NoFlyError, NoFlyZones
from core.model.params import ScenarioParams
from core.model.wind import AirLegs, Wind, WindError

SCENARIO_FORMAT = "uav-wsn-scenario"
SCENARIO_VERSION = 1
DISTANCE_KINDS = ("euclidean", "euc_2d", "explicit")


class ScenarioError(ValueError):
    """A scenario (generated, loaded or imported) is malformed; the message names the problem."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """An instance of the problem.

    Attributes:
        positions: (N, 2) sensor coordinates in metres (or the instance's own unit for GTSPLIB files).
        cluster: (N,) cluster index 0..K-1 of each sensor.
        node_ids: (N,) ids of the sensors as the source file names them.
        cluster_ids: (K,) ids of the clusters as the source file names them.
        base_station: (2,) coordinates of the base station, or None (a GTSPLIB tour has no depot).
        flight_height_m: h, the UAV's flight height (m).
        data_volume_bits: (K,) data volume per cluster (bits), or None to use ``UavParams.data_volume_bits``.
        distance: "euclidean" (float), "euc_2d" (TSPLIB: rounded to the nearest integer) or "explicit".
        explicit_distances: (N, N) matrix when ``distance == "explicit"``.
        origin_latlon: (lat, lon) in degrees of the local metric frame's origin, for geographic exports.
        name: a short label.
        launch_sites: (L, 2) further places a sortie may take off from and land at (m), besides the base
            station, or None: the UAV is driven between them (``core.model.sites``, Model note 30). Site 0 of
            ``sites`` is the base station, site i the launch site i - 1.
        no_fly: zones the UAV keeps out of (``core.model.nofly``), or None: legs that would cross one are
            flown around it (``distance_matrix``, ``site_distances``), and a sensor inside one is never a
            sink (``in_no_fly``). Only for an instance with coordinates.
    """

    positions: np.ndarray
    cluster: np.ndarray
    node_ids: np.ndarray
    cluster_ids: np.ndarray
    base_station: np.ndarray | None = None
    flight_height_m: float = 0.0
    data_volume_bits: np.ndarray | None = None
    distance: str = "euclidean"
    explicit_distances: np.ndarray | None = None
    origin_latlon: tuple[float, float] | None = None
    name: str = "scenario"
    launch_sites: np.ndarray | None = None
    wind: Wind | None = None
    air: AirLegs | None = dataclasses.field(default=None, repr=False)
    no_fly: NoFlyZones | None = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=float)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "cluster", np.asarray(self.cluster, dtype=np.int64))
        object.__setattr__(self, "node_ids", np.asarray(self.node_ids, dtype=np.int64))
        object.__setattr__(self, "cluster_ids", np.asarray(self.cluster_ids, dtype=np.int64))
        n = len(pos)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ScenarioError(f"positions must have shape (N, 2), got {pos.shape}")
        if not np.all(np.isfinite(pos)):
            bad = int(np.flatnonzero(~np.isfinite(pos).all(axis=1))[0])
            raise ScenarioError(
                f"sensor {self.node_ids[bad] if len(self.node_ids) == n else bad} has a non-finite coordinate"
            )
        if self.cluster.shape != (n,) or self.node_ids.shape != (n,):
            raise ScenarioError("cluster and node_ids must have one entry per sensor")
        if len(np.unique(self.node_ids)) != n:
            ids, counts = np.unique(self.node_ids, return_counts=True)
            raise ScenarioError(f"sensor id {int(ids[counts > 1][0])} appears more than once")
        k = len(self.cluster_ids)
        if k < 2:
            raise ScenarioError(f"a scenario needs at least 2 clusters, got {k}")
        if n and (self.cluster.min() < 0 or self.cluster.max() >= k):
            raise ScenarioError("cluster indices must lie in 0..K-1")
        sizes = np.bincount(self.cluster, minlength=k)
        if np.any(sizes == 0):
            raise ScenarioError(
                f"cluster {int(self.cluster_ids[np.flatnonzero(sizes == 0)[0]])} has no sensors"
            )
        if self.base_station is not None:
            b = np.asarray(self.base_station, dtype=float).reshape(-1)
            if b.shape != (2,) or not np.all(np.isfinite(b)):
                raise ScenarioError(f"base_station must be two finite numbers, got {self.base_station!r}")
            object.__setattr__(self, "base_station", b)
        h = self.flight_height_m
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 0):
            raise ScenarioError(f"flight_height_m must be a finite number >= 0, got {h!r}")
        if self.data_volume_bits is not None:
            v = np.asarray(self.data_volume_bits, dtype=float)
            if v.shape != (k,) or not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ScenarioError("data_volume_bits must be K finite numbers >= 0")
            object.__setattr__(self, "data_volume_bits", v)
        if self.distance not in DISTANCE_KINDS:
            raise ScenarioError(f"distance must be one of {DISTANCE_KINDS}, got {self.distance!r}")
        if self.distance == "explicit":
            m = np.asarray(self.explicit_distances, dtype=float)
            if m.shape != (n, n) or not np.all(np.isfinite(m)) or np.any(m < 0):
                raise ScenarioError("explicit_distances must be an (N, N) matrix of finite numbers >= 0")
            if self.base_station is not None:
                raise ScenarioError("an explicit-distance scenario cannot have a base station")
            object.__setattr__(self, "explicit_distances", m)
        if self.launch_sites is not None:
            sites = np.asarray(self.launch_sites, dtype=float)
            if sites.size == 0:
                sites = None
            elif sites.ndim != 2 or sites.shape[1] != 2 or not np.all(np.isfinite(sites)):
                raise ScenarioError("launch_sites must be a list of (x, y) pairs of finite numbers")
            elif self.base_station is None:
                raise ScenarioError("launch sites need a base station (site 0) to go with them")
            object.__setattr__(self, "launch_sites", sites)
        if self.wind is not None and not isinstance(self.wind, Wind):
            raise ScenarioError(f"wind must be a core.model.wind.Wind, got {self.wind!r}")
        if self.wind is not None and not self.wind.calm and self.distance == "explicit":
            raise ScenarioError("wind needs coordinates: an explicit-distance instance has no headings")
        if self.air is not None and (
            self.air.wind != self.wind
            or self.air.matrix.shape != (n + 1, n + 1)
            or self.air.out.shape != (self.num_sites, n)
        ):
            raise ScenarioError("the scenario's planning lengths do not match its wind or its sites")
        if self.no_fly is not None:
            self._check_no_fly()

    def _check_no_fly(self) -> None:
        """Zones need coordinates; the base, the launch sites and at least one sensor per cluster outside."""
        if not isinstance(self.no_fly, NoFlyZones):
            raise ScenarioError(f"no_fly must be a NoFlyZones, got {type(self.no_fly).__name__}")
        if self.distance == "explicit":
            raise ScenarioError("no-fly zones need coordinates: an explicit-distance instance has none")
        for i, xy in enumerate(self.sites):
            zone = self.no_fly.zone_of(xy)
            if zone is not None:
                what = "the base station" if i == 0 else f"launch site {i}"
                raise ScenarioError(
                    f"{what} lies inside no-fly zone {self.no_fly.names[zone]!r} "
                    f"(or within its {self.no_fly.clearance_m:g} m clearance)"
                )
        inside = self.in_no_fly
        for c, members in enumerate(self.members):
            if inside[members].all():
                raise ScenarioError(
                    f"cluster {int(self.cluster_ids[c])}: every sensor lies inside a no-fly zone (or within "
                    f"its {self.no_fly.clearance_m:g} m clearance), so it has no sink the UAV may fly to"
                )

    # ----------------------------------------------------------------- structure

    @property
    def num_sensors(self) -> int:
        return len(self.positions)

    @property
    def num_clusters(self) -> int:
        return len(self.cluster_ids)

    @property
    def has_base(self) -> bool:
        return self.base_station is not None

    @property
    def sites(self) -> np.ndarray:
        """(S, 2) the places sorties fly from: the base station (site 0), then the launch sites; (0, 2)
        without a base station."""
        if self.base_station is None:
            return np.zeros((0, 2))
        if self.launch_sites is None:
            return self.base_station[None, :]
        return np.vstack([self.base_station, self.launch_sites])

    @property
    def num_sites(self) -> int:
        """S: 1 + the number of launch sites with a base station, 0 without one."""
        return len(self.sites)

    @cached_property
    def members(self) -> tuple[np.ndarray, ...]:
        """Node indices of each cluster, ascending: a tuple of K arrays."""
        order = np.argsort(self.cluster, kind="stable")
        bounds = np.cumsum(np.bincount(self.cluster, minlength=self.num_clusters))[:-1]
        return tuple(np.split(order, bounds))

    @cached_property
    def in_no_fly(self) -> np.ndarray:
        """(N,) True where a sensor lies inside a no-fly zone or its clearance: it sends, but is never a sink
        (the UAV may not hover over it). All False without zones."""
        if self.no_fly is None:
            return np.zeros(self.num_sensors, dtype=bool)
        return self.no_fly.contains(self.positions)

    @property
    def cluster_sizes(self) -> np.ndarray:
        """(K,) number of sensors in each cluster."""
        return np.bincount(self.cluster, minlength=self.num_clusters)

    @cached_property
    def central_nodes(self) -> np.ndarray:
        """(K,) node index of each cluster's central node: the sensor nearest the cluster centroid.

        For an explicit-distance instance (no coordinates) it is the medoid: the member with the smallest
        summed distance to the other members.
        """
        out = np.empty(self.num_clusters, dtype=np.int64)
        for k, idx in enumerate(self.members):
            if self.distance == "explicit":
                sub = self.distance_matrix[np.ix_(idx, idx)]
                out[k] = idx[int(np.argmin(sub.sum(axis=1)))]
            else:
                pts = self.positions[idx]
                out[k] = idx[int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))]
        return out

    def cluster_data_volume(self, default_bits: float) -> np.ndarray:
        """(K,) data volume per cluster (bits): the scenario's own, or ``default_bits`` everywhere."""
        if self.data_volume_bits is not None:
            return self.data_volume_bits
        return np.full(self.num_clusters, float(default_bits))

    # ----------------------------------------------------------------- distances

    @cached_property
    def distance_matrix(self) -> np.ndarray:
        """(N+1, N+1) horizontal distances; index N is the base station (row of zeros when there is none).

        "euc_2d" follows TSPLIB: floor(sqrt(dx^2 + dy^2) + 0.5). In a wind (``air``) these are the planning
        lengths, from row to column (``core.model.wind``); ``ground.distance_matrix`` has the ground ones.
        With no-fly zones a leg that would cross one
        is the shortest flight around it (``NoFlyZones.lengths``; then rounded for "euc_2d"); the others keep
        the straight length, the same floats as without zones.
        """
        if self.air is not None:
            return self.air.matrix
        n = self.num_sensors
        out = np.zeros((n + 1, n + 1))
        if self.distance == "explicit":
            out[:n, :n] = self.explicit_distances
            return out
        pts = self.positions if self.base_station is None else np.vstack([self.positions, self.base_station])
        diff = pts[:, None, :] - pts[None, :, :]
        d = np.sqrt((diff**2).sum(axis=-1))
        if self.no_fly is not None:
            d = self.no_fly.lengths(pts, pts, d, symmetric=True)
        if self.distance == "euc_2d":
            d = np.floor(d + 0.5)
        out[: len(pts), : len(pts)] = d
        return out

    @cached_property
    def site_distances(self) -> np.ndarray:
        """(S, N) horizontal distances from each site (``sites``: row 0 the base station) to each sensor, in
        the instance's distance convention; (0, N) without a base station. In a wind: the planning lengths out
        from each site (``site_return_distances``: back to it)."""
        if self.air is not None:
            return self.air.out
        if not self.has_base:
            return np.zeros((0, self.num_sensors))
        if self.launch_sites is None:
            return self.distance_matrix[self.base_index, : self.num_sensors][None, :]
        d = np.linalg.norm(self.sites[:, None, :] - self.positions[None, :, :], axis=-1)
        if self.no_fly is not None:
            d = self.no_fly.lengths(self.sites, self.positions, d)
        return np.floor(d + 0.5) if self.distance == "euc_2d" else d

    @property
    def site_return_distances(self) -> np.ndarray:
        """(S, N) lengths from each sensor back to each site: ``site_distances`` but in a wind, where flying
        back costs differently from flying out."""
        return self.air.back if self.air is not None else self.site_distances

    @cached_property
    def ground(self) -> Scenario:
        """The scenario with ground lengths: itself unless it holds planning lengths for a wind."""
        return self if self.air is None else dataclasses.replace(self, air=None)

    def ground_tour_length(self, heads: np.ndarray, order: np.ndarray, site: int = 0) -> float:
        """``tour_length`` over the ground (what is flown and shown), also in a wind."""
        return self.ground.tour_length(heads, order, site)

    def ground_flight_length(self, heads: np.ndarray, order: np.ndarray, site: int = 0) -> float:
        """``flight_length`` over the ground, also in a wind."""
        return self.ground.flight_length(heads, order, site)

    @property
    def base_index(self) -> int:
        """Row of the base station in ``distance_matrix`` (meaningful only when ``has_base``)."""
        return self.num_sensors

    def head_distances(self, heads: np.ndarray) -> np.ndarray:
        """(K+1, K+1) distances between the K chosen heads; index K is the start of the tour.

        With a base station the start is the base. Without one (GTSPLIB) the tour is a cycle; it is rooted at
        cluster 0's head, so row K repeats row 0.
        """
        heads = np.asarray(heads, dtype=np.int64)
        start = self.base_index if self.has_base else int(heads[0])
        idx = np.append(heads, start)
        return self.distance_matrix[np.ix_(idx, idx)]

    def tour_length(self, heads: np.ndarray, order: np.ndarray, site: int = 0) -> float:
        """Closed-tour length through ``heads`` (K node indices, one per cluster) visited in ``order``.

        ``order`` is a permutation of the K cluster indices. With a base station the tour is
        base -> heads[order[0]] -> ... -> heads[order[-1]] -> base (or from and back to launch site
        ``site`` of ``sites``); without one it is the cycle through the heads. Horizontal length only, in
        the instance's distance convention.
        """
        seq = np.asarray(heads, dtype=np.int64)[np.asarray(order, dtype=np.int64)]
        if self.has_base and site:
            legs = self.distance_matrix[seq[:-1], seq[1:]].sum() if len(seq) > 1 else 0.0
            return float(self.site_distances[site][seq[0]] + legs + self.site_return_distances[site][seq[-1]])
        if self.has_base:
            seq = np.concatenate([[self.base_index], seq])
        return float(cycle_lengths(self.distance_matrix, seq))

    def flight_length(self, heads: np.ndarray, order: np.ndarray, site: int = 0) -> float:
        """Length the UAV flies (m): the horizontal tour at height h, plus climb and descent (2h) at its
        base (or launch site ``site``)."""
        climb = 2.0 * self.flight_height_m if self.has_base else 0.0
        return self.tour_length(heads, order, site) + climb

    # ----------------------------------------------------------------- editing

    def with_height(self, flight_height_m: float) -> Scenario:
        """The same deployment at another flight height."""
        return dataclasses.replace(self, flight_height_m=float(flight_height_m))

    # ----------------------------------------------------------------- JSON

    def to_dict(self) -> dict[str, Any]:
        """The scenario JSON document (positions in metres)."""
        if self.distance == "explicit":
            raise ScenarioError("an explicit-distance instance has no coordinates to save as a scenario")
        clusters = [{"id": int(cid)} for cid in self.cluster_ids]
        if self.data_volume_bits is not None:
            for c, v in zip(clusters, self.data_volume_bits):
                c["data_volume_bits"] = float(v)
        return {
            "format": SCENARIO_FORMAT,
            "version": SCENARIO_VERSION,
            "name": self.name,
            "distance": self.distance,
            "flight_height_m": float(self.flight_height_m),
            "base_station": None if self.base_station is None else [float(v) for v in self.base_station],
            "origin": None
            if self.origin_latlon is None
            else {"lat": self.origin_latlon[0], "lon": self.origin_latlon[1]},
            **(
                {}
                if self.launch_sites is None
                else {"launch_sites": [[float(x), float(y)] for x, y in self.launch_sites]}
            ),
            **({} if self.wind is None else {"wind": self.wind.to_dict()}),
            **({} if self.no_fly is None else {"no_fly": self.no_fly.to_dict()}),
            "clusters": clusters,
            "sensors": [
                {"id": int(i), "x": float(x), "y": float(y), "cluster": int(self.cluster_ids[c])}
                for i, (x, y), c in zip(self.node_ids, self.positions, self.cluster)
            ],
        }

    def save(self, path: str | Path) -> None:
        """Write the scenario JSON atomically (temp file + rename)."""
        from core.atomic import write_text_atomic

        write_text_atomic(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_dict(cls, doc: Any, source: str = "scenario") -> Scenario:
        """Build a scenario from its JSON document; raises ``ScenarioError`` naming the first problem."""
        if not isinstance(doc, dict):
            raise ScenarioError(f"{source}: the top level must be a JSON object")
        if doc.get("format", SCENARIO_FORMAT) != SCENARIO_FORMAT:
            raise ScenarioError(f"{source}: format is {doc.get('format')!r}, expected {SCENARIO_FORMAT!r}")
        sensors = doc.get("sensors")
        if not isinstance(sensors, list) or not sensors:
            raise ScenarioError(f"{source}: 'sensors' must be a non-empty list")
        ids, xy, cl = [], [], []
        for i, s in enumerate(sensors):
            if not isinstance(s, dict):
                raise ScenarioError(f"{source}: sensors[{i}] must be an object")
            for key in ("id", "x", "y", "cluster"):
                if key not in s:
                    raise ScenarioError(f"{source}: sensors[{i}] has no '{key}'")
            for key in ("x", "y"):
                v = s[key]
                if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                    raise ScenarioError(f"{source}: sensors[{i}].{key} must be a finite number, got {v!r}")
            for key in ("id", "cluster"):
                if not isinstance(s[key], int) or isinstance(s[key], bool):
                    raise ScenarioError(f"{source}: sensors[{i}].{key} must be an integer, got {s[key]!r}")
            ids.append(s["id"])
            xy.append((s["x"], s["y"]))
            cl.append(s["cluster"])
        declared = doc.get("clusters")
        volumes = None
        if declared is None:
            cluster_ids = sorted(set(cl))
        else:
            if not isinstance(declared, list) or not all(
                isinstance(c, dict) and isinstance(c.get("id"), int) for c in declared
            ):
                raise ScenarioError(f"{source}: 'clusters' must be a list of objects with an integer 'id'")
            cluster_ids = [c["id"] for c in declared]
            if len(set(cluster_ids)) != len(cluster_ids):
                raise ScenarioError(f"{source}: a cluster id is declared twice in 'clusters'")
            unknown = sorted(set(cl) - set(cluster_ids))
            if unknown:
                raise ScenarioError(f"{source}: sensors refer to undeclared cluster {unknown[0]}")
            if any("data_volume_bits" in c for c in declared):
                try:
                    volumes = [float(c.get("data_volume_bits")) for c in declared]
                except (TypeError, ValueError):
                    raise ScenarioError(
                        f"{source}: every cluster needs a numeric 'data_volume_bits' when one has it"
                    ) from None
        index = {cid: k for k, cid in enumerate(cluster_ids)}
        base = doc.get("base_station")
        origin = doc.get("origin")
        if origin is not None:
            try:
                origin = (float(origin["lat"]), float(origin["lon"]))
            except (TypeError, KeyError, ValueError):
                raise ScenarioError(f'{source}: \'origin\' must be {{"lat": ..., "lon": ...}}') from None
        sites = doc.get("launch_sites")
        if sites is not None and not (
            isinstance(sites, list)
            and all(
                isinstance(p, list)
                and len(p) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
                for p in sites
            )
        ):
            raise ScenarioError(f"{source}: 'launch_sites' must be a list of [x, y] pairs of numbers")
        wind = None
        if doc.get("wind") is not None:
            try:
                wind = Wind.from_dict(doc["wind"], source="wind")
            except WindError as e:
                raise ScenarioError(f"{source}: {e}") from None
        no_fly = doc.get("no_fly")
        if no_fly is not None:
            try:
                no_fly = NoFlyZones.from_dict(no_fly, source=f"{source}: no_fly")
            except NoFlyError as e:
                raise ScenarioError(str(e)) from None
        height = doc.get("flight_height_m", 0.0)
        if not isinstance(height, (int, float)) or isinstance(height, bool):
            raise ScenarioError(f"{source}: flight_height_m must be a number, got {height!r}")
        try:
            return cls(
                positions=np.array(xy, dtype=float),
                cluster=np.array([index[c] for c in cl]),
                node_ids=np.array(ids),
                cluster_ids=np.array(cluster_ids),
                base_station=None if base is None else np.asarray(base, dtype=float),
                flight_height_m=float(height),
                data_volume_bits=None if volumes is None else np.array(volumes),
                distance=str(doc.get("distance", "euclidean")),
                origin_latlon=origin,
                name=str(doc.get("name", Path(source).stem)),
                launch_sites=None if not sites else np.asarray(sites, dtype=float),
                wind=wind,
                no_fly=no_fly,
            )
        except ScenarioError as e:
            raise ScenarioError(f"{source}: {e}") from None
        except (TypeError, ValueError) as e:
            raise ScenarioError(f"{source}: {e}") from None

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """Read a scenario JSON file."""
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as e:
            raise ScenarioError(f"{p}: cannot read ({e.strerror or e})") from None
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise ScenarioError(f"{p}: not valid JSON (line {e.lineno}: {e.msg})") from None
        return cls.from_dict(doc, source=str(p))


def cycle_lengths(d: np.ndarray, cycles: np.ndarray) -> np.ndarray:
    """Lengths of closed cycles: (..., L) row indices of ``d`` -> (...) sums of ``d[c[i], c[i+1]]`` over the
    L legs, the leg back from the last to the first included. The one definition of a tour's length."""
    c = np.asarray(cycles, dtype=np.int64)
    return d[c, np.roll(c, -1, axis=-1)].sum(axis=-1)


def generate_scenario(params: ScenarioParams, rng: np.random.Generator, name: str | None = None) -> Scenario:
    """A synthetic deployment: K cluster centres uniform in the area, sensors Gaussian around them.

    Sensors are split as evenly as possible (the paper: 200 sensors, 20 clusters of 10) and clipped to the
    area. Centres keep at least one spread from the border. The base station sits at the middle of the
    area's left edge, (0, depth / 2).
    """
    k, n = params.num_clusters, params.num_sensors
    margin_x = min(params.cluster_spread_m, params.width_m / 4)
    margin_y = min(params.cluster_spread_m, params.depth_m / 4)
    centres = np.column_stack(
        [
            rng.uniform(margin_x, params.width_m - margin_x, k),
            rng.uniform(margin_y, params.depth_m - margin_y, k),
        ]
    )
    sizes = np.full(k, n // k)
    sizes[: n % k] += 1
    cluster = np.repeat(np.arange(k), sizes)
    pos = centres[cluster] + rng.normal(0.0, params.cluster_spread_m, size=(n, 2))
    pos[:, 0] = np.clip(pos[:, 0], 0.0, params.width_m)
    pos[:, 1] = np.clip(pos[:, 1], 0.0, params.depth_m)
    return Scenario(
        positions=pos,
        cluster=cluster,
        node_ids=np.arange(n),
        cluster_ids=np.arange(k),
        base_station=np.array([0.0, params.depth_m / 2]),
        flight_height_m=params.flight_height_m,
        distance="euclidean",
        name=name or f"generated-{k}x{n // k}",
    )


def paper_scenario(seed: int) -> Scenario:
    """The paper's setting (section 5.1) generated from ``seed``: 200 sensors, 20 clusters, 7 km x 2 km."""
    return generate_scenario(ScenarioParams(), np.random.default_rng(seed), name=f"paper-seed{seed}")
