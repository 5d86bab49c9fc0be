"""Export a solved route for flight software and GIS: a QGroundControl .plan, GeoJSON, a waypoint CSV.

A *result* is the JSON document of a ``core.results.RouteResult`` (what ``python -m core solve ... --out
result.json`` writes; ``RouteResult.from_dict`` checks its fields):

    instance, algo, seed        what was solved, and how
    heads                       K node ids (``Scenario.node_ids``), one per cluster in the scenario's order
    cluster_ids                 the K cluster ids, in that order
    tour                        the heads' node ids in visiting order; closed implicitly. With a base station
                                the UAV starts and ends at the base, which is not listed
    tour_length, flight_length_m, energy_j, wall_s, epochs, equilibrium
    sorties                     optional: the battery-feasible flights, each {"tour": node ids, "site": 0
                                (the base) or a launch site of the scenario, ...}; their
                                tours concatenated are ``tour``. Without it the exporter splits the tour
                                itself (``core.model.sorties.split_route``, ``uavs`` and ``objective`` of
                                the result if given)
    uav                         the ``UavParams`` fields
    scenario                    the Scenario's ``to_dict()`` document (null for an explicit-distance instance)

``load_result`` checks it; ``route_from_result`` turns it into the whole ``MissionRoute`` and
``sorties_from_result`` into one ``MissionRoute`` per sortie (a flight from the base and back on one
battery); ``to_qgc_plan`` (one sortie), ``to_geojson`` (all sorties), ``to_waypoints_csv`` (all sorties) and
``to_wpl`` (QGC WPL 110, one sortie) build the exports and ``write_export`` writes them atomically: one
file per sortie for the flight formats (``mission.plan``, or ``mission-1.plan``, ``mission-2.plan``, ...).
A sortie over the usable battery (a sink the UAV cannot reach and come back from) is refused unless the
caller allows it explicitly. Lengths, energy and hold times in the exports are recomputed from the scenario
with the energy model (eqs 1-7), so they always describe the geometry written beside them.

The start of the route is the base station, or the sortie's launch site (its take-off and landing point:
the .plan's planned home, the .waypoints' home item); a scenario without one (a GTSPLIB cycle) starts at
the first sink of the tour. The hold time at sink i is its cluster's data-collection time c_i^data /
r_trans (eq 6).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.atomic import write_text_atomic
from core.missions import geo
from core.missions.importers import METRIC_CRS
from core.model.energy import total_energy
from core.model.params import UavParams
from core.model.scenario import Scenario, ScenarioError
from core.model.sorties import sites_phrase, split_route
from core.results import RouteResult

EXPORT_FORMATS = ("plan", "geojson", "csv", "waypoints")
FORMAT_SUFFIXES = {
    ".plan": "plan",
    ".geojson": "geojson",
    ".json": "geojson",
    ".csv": "csv",
    ".waypoints": "waypoints",
}
PER_SORTIE_FORMATS = ("plan", "waypoints")
"""Formats a flight controller loads: one file per sortie."""
MAV_FRAME_GLOBAL = 0

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2
QGC_ALTITUDE_RELATIVE = 1
"""QGC's AltitudeMode 1: altitude relative to the launch (home) position."""


class ExportError(ValueError):
    """A result cannot be exported (malformed, or the format needs what the scenario lacks)."""


@dataclass(frozen=True)
class MissionRoute:
    """The route the UAV flies, in visiting order.

    Attributes:
        start_xy: (2,) take-off and landing point (m): the base station, or the first sink without one.
        has_base: whether ``start_xy`` is a base station (else the route is a cycle through the sinks).
        clusters: (K,) cluster index of each visited sink, in visiting order.
        nodes: (K,) node index (into ``Scenario.positions``) of each sink, in visiting order.
        sink_xy: (K, 2) sink positions in visiting order (m).
        hold_s: (K,) hover time at each sink: the cluster's c_i^data / r_trans (s).
        data_volume_bits: (K,) data collected at each sink (bits).
        height_m: h, the flight height (m).
        tour_length_m: horizontal length of the closed route (m).
        flight_length_m: tour length plus climb and descent 2h at the base (m).
        energy_j: E_total of eq (1) for this route (J).
        sortie: index of the sortie (0-based; 0 for a whole route).
        uav: the UAV flying it (0-based).
        battery_used: ``energy_j`` over the full battery (a fraction).
        over_battery: the route needs more than the usable battery (``UavParams.usable_energy_j``).
        site: where it takes off and lands (``Scenario.sites``: 0 the base station, i launch site i).
    """

    start_xy: np.ndarray
    has_base: bool
    clusters: np.ndarray
    nodes: np.ndarray
    sink_xy: np.ndarray
    hold_s: np.ndarray
    data_volume_bits: np.ndarray
    height_m: float
    tour_length_m: float
    flight_length_m: float
    energy_j: float
    sortie: int = 0
    uav: int = 0
    battery_used: float = 0.0
    over_battery: bool = False
    site: int = 0


# --------------------------------------------------------------------------------------------- loading


def _fail(source: str, message: str) -> ExportError:
    return ExportError(f"{source}: {message}")


def _node_id_list(result: dict, key: str, k: int, source: str) -> list[int]:
    value = result.get(key)
    if (
        not isinstance(value, list)
        or len(value) != k
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise _fail(source, f"'{key}' must be a list of K={k} integer node ids, got {json.dumps(value)[:60]}")
    return value


def check_result(result: Any, scenario: Scenario, source: str = "result") -> tuple[np.ndarray, np.ndarray]:
    """(heads, order) of a result against its scenario: node indices (K,) and the visiting order (K,).

    Raises ``ExportError`` naming the first inconsistency (a head outside its cluster, a tour that is not a
    permutation of the heads, cluster ids that differ from the scenario's).
    """
    if not isinstance(result, dict):
        raise _fail(source, "a result must be a JSON object")
    k = scenario.num_clusters
    if result.get("cluster_ids") is not None and result["cluster_ids"] != [
        int(c) for c in scenario.cluster_ids
    ]:
        raise _fail(source, "'cluster_ids' differ from the clusters of its scenario")
    index = {int(node_id): i for i, node_id in enumerate(scenario.node_ids)}
    heads_ids = _node_id_list(result, "heads", k, source)
    heads = np.empty(k, dtype=np.int64)
    for c, node_id in enumerate(heads_ids):
        if node_id not in index:
            raise _fail(
                source,
                f"head {node_id} of cluster {int(scenario.cluster_ids[c])} is not a sensor of the scenario",
            )
        if scenario.cluster[index[node_id]] != c:
            raise _fail(
                source,
                f"head {node_id} is not in cluster {int(scenario.cluster_ids[c])} "
                "(heads follow the scenario's cluster order)",
            )
        heads[c] = index[node_id]
    tour = _node_id_list(result, "tour", k, source)
    position = {node_id: c for c, node_id in enumerate(heads_ids)}
    seen: set[int] = set()
    order = np.empty(k, dtype=np.int64)
    for i, node_id in enumerate(tour):
        if node_id not in position:
            raise _fail(source, f"tour visits node {node_id}, which is not one of the heads")
        if node_id in seen:
            raise _fail(source, f"tour visits node {node_id} twice")
        seen.add(node_id)
        order[i] = position[node_id]
    return heads, order


def load_result(path: str | Path) -> tuple[dict, Scenario, UavParams]:
    """Read and check a solver result: (the document, its Scenario, its UavParams).

    Raises ``ExportError`` in one line: unreadable, not JSON, missing keys, no scenario (an explicit-distance
    instance has no coordinates to export), bad UAV parameters, heads, tour or sorties (their tours, their
    sites) inconsistent with the scenario.
    """
    p = Path(path)
    source = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise _fail(source, f"cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise _fail(source, "not UTF-8 text") from None
    try:
        result = json.loads(text)
    except json.JSONDecodeError as e:
        raise _fail(source, f"not valid JSON (line {e.lineno}: {e.msg})") from None
    except RecursionError:
        raise _fail(source, "not valid JSON (nested too deeply)") from None
    try:
        typed = RouteResult.from_dict(result, source)  # every field of the document, typed
    except ValueError as e:
        raise ExportError(str(e)) from None
    if result["scenario"] is None:
        raise _fail(
            source,
            "the result has no scenario (an explicit-distance instance): there are no coordinates to export",
        )
    try:
        scenario = Scenario.from_dict(result["scenario"], source=f"{source} scenario")
    except ScenarioError as e:
        raise ExportError(str(e)) from None
    heads, order = check_result(result, scenario, source)
    if result.get("sorties") is not None:  # their tours and sites, against the scenario
        try:
            _sortie_bounds(result, scenario, typed.uav, heads, order)
        except ExportError as e:
            raise _fail(source, str(e).removeprefix("result: ")) from None
    return result, scenario, typed.uav


def _mission_route(
    scenario: Scenario,
    heads: np.ndarray,
    order: np.ndarray,
    uav: UavParams,
    sortie: int = 0,
    uav_index: int = 0,
    site: int = 0,
) -> MissionRoute:
    """The route site -> heads[order] -> site (site 0 the base station; the cycle through them without a
    base), from the model."""
    if scenario.distance == "explicit":
        raise ExportError("an explicit-distance instance has no coordinates to export")
    volumes = scenario.cluster_data_volume(uav.data_volume_bits)
    nodes = heads[order]
    start = scenario.sites[site] if scenario.has_base else scenario.positions[nodes[0]]
    flight = scenario.flight_length(heads, order, site)
    energy = float(total_energy(flight, volumes[order], uav))
    return MissionRoute(
        start_xy=np.array(start, dtype=float),
        has_base=scenario.has_base,
        clusters=order.copy(),
        nodes=nodes,
        sink_xy=scenario.positions[nodes].copy(),
        hold_s=volumes[order] / uav.transmission_rate_bps,
        data_volume_bits=volumes[order].copy(),
        height_m=float(scenario.flight_height_m),
        tour_length_m=scenario.tour_length(heads, order, site),
        flight_length_m=flight,
        energy_j=energy,
        sortie=sortie,
        uav=uav_index,
        site=site,
        battery_used=energy / uav.battery_j,
        over_battery=energy > uav.usable_energy_j,
    )


def route_from_result(result: dict, scenario: Scenario, uav: UavParams) -> MissionRoute:
    """The whole route of a (checked) result as one flight; hold times, lengths and energy from the model."""
    heads, order = check_result(result, scenario)
    return _mission_route(scenario, heads, order, uav)


def _sortie_bounds(
    result: dict, scenario: Scenario, uav: UavParams, heads, order
) -> list[tuple[int, int, int, int]]:
    """(start, stop, uav, site) of each sortie over the visiting order: the result's own, or the optimal
    split."""
    if result.get("sorties") is None:
        uavs = result.get("uavs", 1)
        objective = result.get("objective", "energy")
        try:
            plan = split_route(scenario, heads, order, uav, uavs=uavs, objective=objective)
        except ValueError as e:
            raise ExportError(f"result: {e}") from None
        return [(s.start, s.stop, s.uav, s.site) for s in plan.sorties]
    sorties = result["sorties"]
    if not isinstance(sorties, list) or not sorties:
        raise ExportError("result: 'sorties' must be a non-empty list")
    bounds, at = [], 0
    for i, item in enumerate(sorties):
        tour = item.get("tour") if isinstance(item, dict) else None
        if not isinstance(tour, list) or not tour:
            raise ExportError(f"result: sorties[{i}] needs a non-empty 'tour' of node ids")
        u = item.get("uav", 0)
        if not isinstance(u, int) or isinstance(u, bool) or u < 0:
            raise ExportError(f"result: sorties[{i}].uav must be an integer >= 0, got {u!r}")
        site = item.get("site", 0)
        if not isinstance(site, int) or isinstance(site, bool) or not 0 <= site < max(1, scenario.num_sites):
            allowed = (
                f"0 (the base) or a launch site 1..{scenario.num_sites - 1} of its scenario"
                if scenario.num_sites > 1
                else "0 (the base; its scenario has no launch sites)"
            )
            raise ExportError(f"result: sorties[{i}].site must be {allowed}, got {site!r}")
        bounds.append((at, at + len(tour), u, site))
        at += len(tour)
    if [node for item in sorties for node in item["tour"]] != result["tour"]:
        raise ExportError("result: the sorties' tours, one after the other, must be the result's 'tour'")
    if not scenario.has_base and len(bounds) > 1:
        raise ExportError("result: a scenario without a base station cannot be flown in several sorties")
    return bounds


def sorties_from_result(result: dict, scenario: Scenario, uav: UavParams) -> list[MissionRoute]:
    """One ``MissionRoute`` per sortie of a (checked) result, each from its site (the base, or a launch site)
    and back to it."""
    heads, order = check_result(result, scenario)
    bounds = _sortie_bounds(result, scenario, uav, heads, order)
    return [
        _mission_route(scenario, heads, order[i:j], uav, n, u, site)
        for n, (i, j, u, site) in enumerate(bounds)
    ]


def battery_line(routes: list[MissionRoute], uav: UavParams) -> str:
    """How much battery the flights use, in words: "1 sortie, 74 % of a 130 Wh battery (limit 80 %)"."""
    used = ", ".join(f"{100 * r.battery_used:.0f}" for r in routes)
    noun = "sortie" if len(routes) == 1 else "sorties"
    fleet = len({r.uav for r in routes})
    flown = f" by {fleet} UAVs" if fleet > 1 else ""
    flown += sites_phrase(r.site for r in routes)
    return (
        f"{len(routes)} {noun}{flown}, {used} % of a {uav.battery_wh:g} Wh battery "
        f"(limit {100 - uav.reserve_percent:g} %)"
    )


def check_battery(routes: list[MissionRoute], uav: UavParams) -> None:
    """``ExportError`` naming the first sortie that needs more than the usable battery."""
    for r in routes:
        if r.over_battery:
            raise ExportError(
                f"sortie {r.sortie + 1} needs {r.energy_j / 3600:.1f} Wh, more than the usable "
                f"{uav.usable_energy_j / 3600:.1f} Wh ({uav.battery_wh:g} Wh less {uav.reserve_percent:g} % "
                "reserve): a sink is out of reach and back on one battery (give --allow-over-battery to "
                "write it anyway)"
            )


# --------------------------------------------------------------------------------------------- formats


def _require_origin(scenario: Scenario) -> tuple[float, float]:
    if scenario.origin_latlon is None:
        raise ExportError(
            "a .plan needs a geo-referenced scenario (origin lat/lon); this one is metric-only "
            "- export csv or geojson instead"
        )
    return geo.check_origin(scenario.origin_latlon)


def _latlon(xy: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    """(M, 2) lat, lon (degrees) of (M, 2) local points."""
    lat, lon = geo.to_latlon(xy[:, 0], xy[:, 1], origin)
    return np.column_stack([lat, lon])


def _plan_item(seq: int, command: int, params: list, height: float) -> dict[str, Any]:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": height,
        "AltitudeMode": QGC_ALTITUDE_RELATIVE,
        "autoContinue": True,
        "command": command,
        "doJumpId": seq,
        "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
        "params": params,
        "type": "SimpleItem",
    }


def to_qgc_plan(result: dict, scenario: Scenario, uav: UavParams, sortie: int = 0) -> dict[str, Any]:
    """A QGroundControl .plan document (JSON) flying sortie ``sortie`` (0-based) of the result at height h.

    Items, all ``SimpleItem`` in frame 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT, altitude above the launch point):
    NAV_TAKEOFF (22) at the start to h; one NAV_WAYPOINT (16) per sink in visiting order with params[0] = the
    hold time c_i^data / r_trans (s); NAV_RETURN_TO_LAUNCH (20). ``plannedHomePosition`` is the start with
    altitude 0: the file does not know the ground's height above sea level, and every item is relative to
    home. Cruise and hover speed: v_UAV. Firmware PX4, vehicle a quadrotor.

    Raises ``ExportError`` for a metric-only scenario (no ``origin_latlon``) or no such sortie.
    """
    routes = sorties_from_result(result, scenario, uav)
    if not 0 <= sortie < len(routes):
        raise ExportError(f"the result has {len(routes)} sortie(s), not a sortie {sortie + 1}")
    return plan_for_route(routes[sortie], scenario, uav)


def plan_for_route(route: MissionRoute, scenario: Scenario, uav: UavParams) -> dict[str, Any]:
    """The .plan document of one flight (``to_qgc_plan``)."""
    origin = _require_origin(scenario)
    h = route.height_m
    ((home_lat, home_lon),) = _latlon(route.start_xy[None, :], origin).tolist()
    items = [_plan_item(1, MAV_CMD_NAV_TAKEOFF, [0, 0, 0, None, home_lat, home_lon, h], h)]
    for (lat, lon), hold in zip(_latlon(route.sink_xy, origin).tolist(), route.hold_s.tolist()):
        items.append(_plan_item(len(items) + 1, MAV_CMD_NAV_WAYPOINT, [hold, 0, 0, None, lat, lon, h], h))
    items.append(_plan_item(len(items) + 1, MAV_CMD_NAV_RETURN_TO_LAUNCH, [0, 0, 0, 0, 0, 0, 0], h))
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_PX4,
            "vehicleType": MAV_TYPE_QUADROTOR,
            "cruiseSpeed": uav.speed_mps,
            "hoverSpeed": uav.speed_mps,
            "globalPlanAltitudeMode": QGC_ALTITUDE_RELATIVE,
            "plannedHomePosition": [home_lat, home_lon, 0],
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def to_geojson(result: dict, scenario: Scenario, uav: UavParams) -> dict[str, Any]:
    """A GeoJSON FeatureCollection of the route, its sinks, the base station and every sensor.

    Features carry a ``kind`` property: ``route``, one per sortie (LineString start -> sinks -> start; algo,
    sortie and uav numbered from 1, site (0 the base, i launch site i), energy_j, battery_used, tour_length_m,
    flight_length_m, height_m), ``sink`` (cluster id, order index from 0 over the whole tour, sortie, node_id,
    hold_s, data_volume_bits), ``base`` (only with a base station), ``launch_site`` (site: i) and ``sensor``
    (id, cluster; and, when the scenario has its own volumes, data_volume_bits: the cluster's volume split
    evenly over its sensors, so that re-importing sums it back). A geo-referenced scenario gives RFC 7946
    coordinates [lon, lat]; a metric-only one gives [x, y] in metres and the collection says so with a
    top-level ``"crs": "local metric, metres"`` member (which the importer reads).
    ``core.missions.importers.import_sensors`` reads the file back: sensors, clusters, volumes and base.
    """
    routes = sorties_from_result(result, scenario, uav)
    origin = None if scenario.origin_latlon is None else geo.check_origin(scenario.origin_latlon)

    def coords(xy: np.ndarray) -> list[list[float]]:
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        if origin is None:
            return xy.tolist()
        return _latlon(xy, origin)[:, ::-1].tolist()  # [lon, lat]

    features: list[dict[str, Any]] = []
    for route in routes:
        line = np.vstack([route.start_xy, route.sink_xy, route.start_xy])
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": coords(line)},
                "properties": {
                    "kind": "route",
                    "algo": result.get("algo"),
                    "sortie": route.sortie + 1,
                    "uav": route.uav + 1,
                    "site": route.site,
                    "energy_j": route.energy_j,
                    "battery_used": route.battery_used,
                    "tour_length_m": route.tour_length_m,
                    "flight_length_m": route.flight_length_m,
                    "height_m": route.height_m,
                },
            }
        )
    order = 0
    for route in routes:
        for xy, c, node, hold, volume in zip(
            route.sink_xy,
            route.clusters.tolist(),
            route.nodes.tolist(),
            route.hold_s.tolist(),
            route.data_volume_bits.tolist(),
        ):
            features.append(
                {
                    "type": "Feature",
                    "geometry": {"type": "Point", "coordinates": coords(xy)[0]},
                    "properties": {
                        "kind": "sink",
                        "cluster": int(scenario.cluster_ids[c]),
                        "order": order,
                        "sortie": route.sortie + 1,
                        "node_id": int(scenario.node_ids[node]),
                        "hold_s": hold,
                        "data_volume_bits": volume,
                    },
                }
            )
            order += 1
    for site, xy in enumerate(scenario.sites):
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": coords(xy)[0]},
                "properties": {"kind": "base"} if site == 0 else {"kind": "launch_site", "site": site},
            }
        )
    share = None if scenario.data_volume_bits is None else scenario.data_volume_bits / scenario.cluster_sizes
    sensors = zip(coords(scenario.positions), scenario.node_ids.tolist(), scenario.cluster.tolist())
    for xy, node_id, c in sensors:
        props = {"kind": "sensor", "id": node_id, "cluster": int(scenario.cluster_ids[c])}
        if share is not None:
            props["data_volume_bits"] = float(share[c])
        features.append(
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": xy}, "properties": props}
        )
    doc: dict[str, Any] = {"type": "FeatureCollection"}
    if origin is None:
        doc["crs"] = METRIC_CRS
    doc["features"] = features
    return doc


WAYPOINT_COLUMNS = (
    "seq",
    "kind",
    "cluster",
    "node_id",
    "x_m",
    "y_m",
    "lat",
    "lon",
    "alt_m",
    "hold_s",
    "sortie",
    "site",
)
"""Columns of ``to_waypoints_csv``; ``lat`` and ``lon`` only for a geo-referenced scenario."""


def to_waypoints_csv(result: dict, scenario: Scenario, uav: UavParams) -> str:
    """The route as CSV text, one row per waypoint in flying order.

    Columns: seq (from 0), kind (``base``, ``launch_site`` or ``sink``), cluster (id; empty for the base),
    node_id (empty for the base), x_m, y_m, lat, lon (degrees; these two only when the scenario is
    geo-referenced), alt_m (0 at the base, h at a sink), hold_s (0 at the base), sortie (from 1), site (the
    sortie's: 0 the base, i launch site i). With a base station every sortie starts and ends with a row of its
    site; without one the rows are the sinks of the cycle, which closes back to the first.
    """
    routes = sorties_from_result(result, scenario, uav)
    origin = None if scenario.origin_latlon is None else geo.check_origin(scenario.origin_latlon)
    columns = [c for c in WAYPOINT_COLUMNS if origin is not None or c not in ("lat", "lon")]
    rows: list[dict[str, Any]] = []

    def add(kind: str, xy: np.ndarray, cluster: Any, node_id: Any, alt: float, hold: float) -> None:
        row = {
            "sortie": route.sortie + 1,
            "seq": len(rows),
            "kind": kind,
            "cluster": cluster,
            "node_id": node_id,
            "x_m": float(xy[0]),
            "y_m": float(xy[1]),
            "alt_m": alt,
            "hold_s": hold,
            "site": route.site,
        }
        if origin is not None:
            ((row["lat"], row["lon"]),) = _latlon(np.asarray(xy, dtype=float)[None, :], origin).tolist()
        rows.append(row)

    for route in routes:
        start = "base" if route.site == 0 else "launch_site"
        if route.has_base:
            add(start, route.start_xy, "", "", 0.0, 0.0)
        for xy, c, node, hold in zip(
            route.sink_xy, route.clusters.tolist(), route.nodes.tolist(), route.hold_s.tolist()
        ):
            add("sink", xy, int(scenario.cluster_ids[c]), int(scenario.node_ids[node]), route.height_m, hold)
        if route.has_base:
            add(start, route.start_xy, "", "", 0.0, 0.0)
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def to_wpl(route: MissionRoute, scenario: Scenario) -> str:
    """One flight as a QGC WPL 110 ``.waypoints`` text (the Mission Planner / ArduPilot format).

    Tab-separated lines ``INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE``: line 0 is home
    (frame 0, global, altitude 0 as in the .plan), then NAV_TAKEOFF to h, one NAV_WAYPOINT per sink with
    P1 = its hold time, NAV_RETURN_TO_LAUNCH, all in frame 3 (altitude relative to home).
    """
    origin = _require_origin(scenario)
    h = route.height_m
    ((home_lat, home_lon),) = _latlon(route.start_xy[None, :], origin).tolist()
    rows = [
        (MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, 0.0, home_lat, home_lon, 0.0),
        (MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_TAKEOFF, 0.0, home_lat, home_lon, h),
    ]
    for (lat, lon), hold in zip(_latlon(route.sink_xy, origin).tolist(), route.hold_s.tolist()):
        rows.append((MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT, hold, lat, lon, h))
    rows.append((MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0, 0.0))
    lines = ["QGC WPL 110"]
    for i, (frame, command, p1, lat, lon, alt) in enumerate(rows):
        fields = [i, int(i == 0), frame, command, repr(float(p1)), 0, 0, 0]
        lines.append("\t".join(str(v) for v in fields + [f"{lat:.10f}", f"{lon:.10f}", f"{alt:.6f}", 1]))
    return "\n".join(lines) + "\n"


def format_for(path: str | Path, fmt: str | None = None) -> str:
    """The export format: ``fmt`` if given, else from the output's suffix (.plan, .geojson/.json, .csv,
    .waypoints)."""
    if fmt is not None:
        if fmt not in EXPORT_FORMATS:
            raise ExportError(f"format must be one of {', '.join(EXPORT_FORMATS)}, got {fmt!r}")
        return fmt
    suffix = Path(path).suffix.lower()
    if suffix not in FORMAT_SUFFIXES:
        raise ExportError(
            f"cannot tell the format from '{Path(path).name}'; give --format {'|'.join(EXPORT_FORMATS)}"
        )
    return FORMAT_SUFFIXES[suffix]


def sortie_paths(path: str | Path, count: int) -> list[Path]:
    """Where the files of ``count`` sorties go: ``path`` itself for one, ``stem-1.suffix``, ... for more."""
    p = Path(path)
    if count == 1:
        return [p]
    return [p.with_name(f"{p.stem}-{n}{p.suffix}") for n in range(1, count + 1)]


def render_files(
    fmt: str,
    result: dict,
    scenario: Scenario,
    uav: UavParams,
    path: str | Path,
    allow_over_battery: bool = False,
) -> list[tuple[Path, str]]:
    """(path, text) of every file of an export: one per sortie for .plan and .waypoints, else one.

    Raises ``ExportError`` when a sortie needs more than the usable battery, unless ``allow_over_battery``.
    """
    if fmt not in EXPORT_FORMATS:
        raise ExportError(f"format must be one of {', '.join(EXPORT_FORMATS)}, got {fmt!r}")
    routes = sorties_from_result(result, scenario, uav)
    if not allow_over_battery:
        check_battery(routes, uav)
    if fmt == "plan":
        texts = [
            json.dumps(plan_for_route(r, scenario, uav), indent=4, allow_nan=False) + "\n" for r in routes
        ]
    elif fmt == "waypoints":
        texts = [to_wpl(r, scenario) for r in routes]
    elif fmt == "geojson":
        texts = [json.dumps(to_geojson(result, scenario, uav), indent=1, allow_nan=False) + "\n"]
    else:
        texts = [to_waypoints_csv(result, scenario, uav)]
    return list(zip(sortie_paths(path, len(texts)), texts))


def render(fmt: str, result: dict, scenario: Scenario, uav: UavParams) -> str:
    """The text of a one-file export: ``fmt`` in ``EXPORT_FORMATS``; a flight format needs a single sortie.

    Raises ``ExportError`` when a sortie exceeds the usable battery, or a .plan/.waypoints has several sorties
    (use ``render_files``).
    """
    files = render_files(fmt, result, scenario, uav, f"mission.{fmt}")
    if len(files) != 1:
        raise ExportError(
            f"the route is flown in {len(files)} sorties: a {fmt} export is one file per sortie"
        )
    return files[0][1]


def write_export(
    path: str | Path,
    fmt: str,
    result: dict,
    scenario: Scenario,
    uav: UavParams,
    allow_over_battery: bool = False,
) -> list[Path]:
    """Write an export atomically (each file: temp file + rename); returns the paths written.

    Everything is rendered and checked before the first file is touched.
    """
    files = render_files(fmt, result, scenario, uav, path, allow_over_battery)
    for p, text in files:
        write_text_atomic(p, text)
    return [p for p, _ in files]
