"""Export a solved route for flight software and GIS: a QGroundControl .plan, GeoJSON, a waypoint CSV, a
QGC WPL 110 .waypoints file.

The registry of the export formats: ``format_for`` names the format of an output path, ``render_files``
renders every file of an export (one per sortie for the flight formats: ``mission.plan``, or
``mission-1.plan``, ``mission-2.plan``, ... as ``sortie_paths`` names them), ``render`` the text of a one-file
export and ``write_export`` writes them atomically. A sortie over the usable battery (a sink the UAV cannot
reach and come back from) is refused unless the caller allows it explicitly.

Each format is a module of ``core.missions.formats`` (``plan``, ``geojson``, ``csv``, ``wpl``); the result
document, its checks and the ``MissionRoute`` it flies are in ``core.missions.routes``. Their public names
are importable from here too.
"""

from __future__ import annotations

import json
from pathlib import Path

from core.atomic import write_text_atomic
from core.missions.formats.csv import WAYPOINT_COLUMNS, to_waypoints_csv
from core.missions.formats.geojson import to_geojson
from core.missions.formats.plan import (
    MAV_AUTOPILOT_PX4,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_TYPE_QUADROTOR,
    QGC_ALTITUDE_RELATIVE,
    plan_for_route,
    to_qgc_plan,
)
from core.missions.formats.wpl import MAV_FRAME_GLOBAL, to_wpl
from core.missions.routes import (
    ExportError,
    MissionRoute,
    battery_line,
    check_battery,
    check_result,
    load_result,
    route_from_result,
    sorties_from_result,
)
from core.model.params import UavParams
from core.model.scenario import Scenario

__all__ = [
    "EXPORT_FORMATS",
    "FORMAT_SUFFIXES",
    "MAV_AUTOPILOT_PX4",
    "MAV_CMD_NAV_RETURN_TO_LAUNCH",
    "MAV_CMD_NAV_TAKEOFF",
    "MAV_CMD_NAV_WAYPOINT",
    "MAV_FRAME_GLOBAL",
    "MAV_FRAME_GLOBAL_RELATIVE_ALT",
    "MAV_TYPE_QUADROTOR",
    "PER_SORTIE_FORMATS",
    "QGC_ALTITUDE_RELATIVE",
    "WAYPOINT_COLUMNS",
    "ExportError",
    "MissionRoute",
    "battery_line",
    "check_battery",
    "check_result",
    "format_for",
    "load_result",
    "plan_for_route",
    "render",
    "render_files",
    "route_from_result",
    "sortie_paths",
    "sorties_from_result",
    "to_geojson",
    "to_qgc_plan",
    "to_waypoints_csv",
    "to_wpl",
    "write_export",
]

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
        check_battery(routes, uav, scenario)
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
