"""QGroundControl ``.plan`` files: one JSON mission per sortie (take-off, a waypoint per sink, return).

``to_qgc_plan`` writes one sortie of a result, ``plan_for_route`` one ``MissionRoute``; the MAVLink command,
frame and vehicle numbers they use are defined here (``core.missions.formats.wpl`` writes the same items).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.missions.routes import (
    ExportError,
    MissionRoute,
    latlon_points,
    require_origin,
    sorties_from_result,
)
from core.model.params import UavParams
from core.model.scenario import Scenario

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2
QGC_ALTITUDE_RELATIVE = 1
"""QGC's AltitudeMode 1: altitude relative to the launch (home) position."""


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


def flight_waypoints(route: MissionRoute, origin: tuple[float, float]) -> list[tuple[float, float, float]]:
    """(lat, lon, hold_s) of every NAV_WAYPOINT of a flight: the sinks with their hold times, and the corners
    of the detours around no-fly zones (hold 0) between them."""
    points = route.waypoints()
    if not points:
        return []
    latlon = latlon_points(np.array([xy for xy, _ in points]), origin).tolist()
    return [
        (lat, lon, 0.0 if k is None else float(route.hold_s[k])) for (lat, lon), (_, k) in zip(latlon, points)
    ]


def geofence_polygons(scenario: Scenario, origin: tuple[float, float]) -> list[dict[str, Any]]:
    """QGC ``geoFence.polygons``: each no-fly zone as an exclusion polygon (``inclusion: false``) of
    [lat, lon] corners; [] without zones."""
    if scenario.no_fly is None:
        return []
    return [
        {"inclusion": False, "polygon": latlon_points(p, origin).tolist(), "version": 1}
        for p in scenario.no_fly.polygons
    ]


def to_qgc_plan(result: dict, scenario: Scenario, uav: UavParams, sortie: int = 0) -> dict[str, Any]:
    """A QGroundControl .plan document (JSON) flying sortie ``sortie`` (0-based) of the result at height h.

    Items, all ``SimpleItem`` in frame 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT, altitude above the launch point):
    NAV_TAKEOFF (22) at the start to h; one NAV_WAYPOINT (16) per sink in visiting order with params[0] = the
    hold time c_i^data / r_trans (s), and one (hold 0) per corner of a leg's detour around a no-fly zone;
    NAV_RETURN_TO_LAUNCH (20). The no-fly zones are the geofence's exclusion polygons. ``plannedHomePosition``
    is the start with altitude 0: the file does not know the ground's height above sea level, and every item
    is relative to home. Cruise and hover speed: v_UAV. Firmware PX4, vehicle a quadrotor.

    Raises ``ExportError`` for a metric-only scenario (no ``origin_latlon``) or no such sortie.
    """
    routes = sorties_from_result(result, scenario, uav)
    if not 0 <= sortie < len(routes):
        raise ExportError(f"the result has {len(routes)} sortie(s), not a sortie {sortie + 1}")
    return plan_for_route(routes[sortie], scenario, uav)


def plan_for_route(route: MissionRoute, scenario: Scenario, uav: UavParams) -> dict[str, Any]:
    """The .plan document of one flight (``to_qgc_plan``)."""
    origin = require_origin(scenario)
    h = route.height_m
    ((home_lat, home_lon),) = latlon_points(route.start_xy[None, :], origin).tolist()
    items = [_plan_item(1, MAV_CMD_NAV_TAKEOFF, [0, 0, 0, None, home_lat, home_lon, h], h)]
    for lat, lon, hold in flight_waypoints(route, origin):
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
        "geoFence": {"circles": [], "polygons": geofence_polygons(scenario, origin), "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }
