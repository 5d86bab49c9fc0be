"""QGC WPL 110 ``.waypoints`` text (Mission Planner / ArduPilot): one sortie's mission items (``to_wpl``)."""

from __future__ import annotations

from core.missions.formats.plan import (
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    flight_waypoints,
)
from core.missions.routes import MissionRoute, latlon_points, require_origin
from core.model.scenario import Scenario

MAV_FRAME_GLOBAL = 0
"""MAVLink frame 0 (global, altitude above mean sea level): the home item's."""


def to_wpl(route: MissionRoute, scenario: Scenario) -> str:
    """One flight as a QGC WPL 110 ``.waypoints`` text (the Mission Planner / ArduPilot format).

    Tab-separated lines ``INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE``: line 0 is home
    (frame 0, global, altitude 0 as in the .plan), then NAV_TAKEOFF to h, one NAV_WAYPOINT per sink with
    P1 = its hold time (and one with P1 = 0 per corner of a detour around a no-fly zone),
    NAV_RETURN_TO_LAUNCH, all in frame 3 (altitude relative to home).
    """
    origin = require_origin(scenario)
    h = route.height_m
    ((home_lat, home_lon),) = latlon_points(route.start_xy[None, :], origin).tolist()
    rows = [
        (MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, 0.0, home_lat, home_lon, 0.0),
        (MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_TAKEOFF, 0.0, home_lat, home_lon, h),
    ]
    for lat, lon, hold in flight_waypoints(route, origin):
        rows.append((MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT, hold, lat, lon, h))
    rows.append((MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0, 0.0))
    lines = ["QGC WPL 110"]
    for i, (frame, command, p1, lat, lon, alt) in enumerate(rows):
        fields = [i, int(i == 0), frame, command, repr(float(p1)), 0, 0, 0]
        lines.append("\t".join(str(v) for v in fields + [f"{lat:.10f}", f"{lon:.10f}", f"{alt:.6f}", 1]))
    return "\n".join(lines) + "\n"
