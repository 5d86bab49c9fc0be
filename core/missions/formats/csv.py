"""Waypoint CSV: the sorties of a result as one table, a row per waypoint in flying order."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from core.missions import geo
from core.missions.routes import latlon_points, sorties_from_result
from core.model.params import UavParams
from core.model.scenario import Scenario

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
    "battery_left_j",
    "return_j",
)
"""Columns of ``to_waypoints_csv``; ``lat`` and ``lon`` only for a geo-referenced scenario, the last two only
with a base station."""


def to_waypoints_csv(result: dict, scenario: Scenario, uav: UavParams) -> str:
    """The route as CSV text, one row per waypoint in flying order.

    Columns: seq (from 0), kind (``base``, ``launch_site``, ``sink`` or ``detour``: a corner of the way
    around a no-fly zone, at h with no hold), cluster (id; empty for the base),
    node_id (empty for the base), x_m, y_m, lat, lon (degrees; these two only when the scenario is
    geo-referenced), alt_m (0 at the base, h at a sink), hold_s (0 at the base), sortie (from 1), site (the
    sortie's: 0 the base, i launch site i), battery_left_j (the usable energy left on arrival: at take-off the
    usable battery, at a sink before its hover, at landing what is left over) and return_j (the energy of the
    straight way home from a sink, descent included; 0 at the site: ``core.missions.homing``). With a base
    station every sortie starts and ends with a row of its site; without one the rows are the sinks of the
    cycle, which closes back to the first (and the last two columns are left out).
    """
    routes = sorties_from_result(result, scenario, uav)
    origin = None if scenario.origin_latlon is None else geo.check_origin(scenario.origin_latlon)
    columns = [c for c in WAYPOINT_COLUMNS if origin is not None or c not in ("lat", "lon")]
    if not scenario.has_base:
        columns = [c for c in columns if c not in ("battery_left_j", "return_j")]
    rows: list[dict[str, Any]] = []

    def add(
        kind: str, xy: np.ndarray, cluster: Any, node_id: Any, alt: float, hold: float, left=None, ret=None
    ) -> None:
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
        if left is not None:
            row["battery_left_j"], row["return_j"] = float(left), float(ret)
        if origin is not None:
            ((row["lat"], row["lon"]),) = latlon_points(np.asarray(xy, dtype=float)[None, :], origin).tolist()
        rows.append(row)

    for route in routes:
        start = "base" if route.site == 0 else "launch_site"
        home = route.homing
        if route.has_base:
            add(start, route.start_xy, "", "", 0.0, 0.0, uav.usable_energy_j, 0.0)
        for xy, k in route.waypoints():
            if k is None:  # a corner of a detour around a no-fly zone
                add("detour", xy, "", "", route.height_m, 0.0)
                continue
            c, node = int(route.clusters[k]), int(route.nodes[k])
            cid, nid = int(scenario.cluster_ids[c]), int(scenario.node_ids[node])
            hold = route.hold_s[k].item()
            if home is None:
                add("sink", xy, cid, nid, route.height_m, hold)
            else:
                add("sink", xy, cid, nid, route.height_m, hold, home.left_j[k], home.return_j[k])
        if route.has_base:
            add(start, route.start_xy, "", "", 0.0, 0.0, home.landing_left_j, 0.0)
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()
