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
    launch site i), energy_j, battery_used, tour_length_m, flight_length_m, height_m; with a base station
    landing_left_j and point_of_no_return: the index of the sortie's last sink from which home is in reach
    while a later one is not, null when home is in reach from every sink, ``core.missions.homing``),
    ``sink`` (cluster id, order index from 0 over the whole tour, sortie, node_id, hold_s, data_volume_bits;
    with a base station battery_left_j on arrival and return_j, the energy of the way home), ``base`` (only
    with a base station), ``launch_site`` (site: i), ``no_fly`` (a Polygon per no-fly zone: name,
    clearance_m) and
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
                    **(
                        {}
                        if route.homing is None
                        else {
                            "landing_left_j": route.homing.landing_left_j,
                            "point_of_no_return": route.homing.point_of_no_return,
                        }
                    ),
                },
            }
        )
    order = 0
    for route in routes:
        home = route.homing
        for i, (xy, c, node, hold, volume) in enumerate(
            zip(
                route.sink_xy,
                route.clusters.tolist(),
                route.nodes.tolist(),
                route.hold_s.tolist(),
                route.data_volume_bits.tolist(),
            )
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
                        **(
                            {}
                            if home is None
                            else {
                                "battery_left_j": float(home.left_j[i]),
                                "return_j": float(home.return_j[i]),
                            }
                        ),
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
