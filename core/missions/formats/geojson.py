"""GeoJSON: one FeatureCollection of a result's sorties, their sinks, the base, the launch sites and sensors.

``to_geojson`` writes it; ``core.missions.importers.import_sensors`` reads it back.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.missions import geo
from core.missions.importers import METRIC_CRS
from core.missions.routes import latlon_points, sorties_from_result
from core.model.params import UavParams
from core.model.scenario import Scenario


def to_geojson(result: dict, scenario: Scenario, uav: UavParams) -> dict[str, Any]:
    """A GeoJSON FeatureCollection of the route, its sinks, the base station and every sensor.

    Features carry a ``kind`` property: ``route``, one per sortie (LineString start -> sinks -> start, with
    the corners of the detours around no-fly zones; algo, sortie and uav numbered from 1, site (0 the base, i
    launch site i), energy_j, battery_used, tour_length_m, flight_length_m, height_m), ``sink`` (cluster id,
    order index from 0 over the whole tour, sortie, node_id, hold_s, data_volume_bits), ``base`` (only with a
    base station), ``launch_site`` (site: i), ``no_fly`` (a Polygon per no-fly zone: name, clearance_m) and
    ``sensor`` (id, cluster; and, when the scenario has its own volumes, data_volume_bits: the cluster's
    volume split evenly over its sensors, so that re-importing sums it back). A geo-referenced scenario gives
    RFC 7946 coordinates [lon, lat]; a metric-only one gives [x, y] in metres and the collection says so with
    a top-level ``"crs": "local metric, metres"`` member (which the importer reads).
    ``core.missions.importers.import_sensors`` reads the file back: sensors, clusters, volumes and base.
    """
    routes = sorties_from_result(result, scenario, uav)
    origin = None if scenario.origin_latlon is None else geo.check_origin(scenario.origin_latlon)

    def coords(xy: np.ndarray) -> list[list[float]]:
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        if origin is None:
            return xy.tolist()
        return latlon_points(xy, origin)[:, ::-1].tolist()  # [lon, lat]

    features: list[dict[str, Any]] = []
    for route in routes:
        line = route.flown_xy()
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
    zones = scenario.no_fly
    for name, poly in zip(zones.names, zones.polygons) if zones is not None else ():
        ring = coords(np.vstack([poly, poly[:1]]))
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [ring]},
                "properties": {"kind": "no_fly", "name": name, "clearance_m": zones.clearance_m},
            }
        )
    doc: dict[str, Any] = {"type": "FeatureCollection"}
    if origin is None:
        doc["crs"] = METRIC_CRS
    doc["features"] = features
    return doc
