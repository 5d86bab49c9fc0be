"""``python -m core import`` (sensor file -> scenario JSON) and ``python -m core export`` (result -> mission).

    python -m core import sensors.csv --out scenario.json --clusters 20 [--balanced] [--seed N]
                          [--height H] [--base X,Y]
    python -m core export result.json --format plan|geojson|csv --out mission.plan

Both print one summary line; input errors end as one line on stderr with exit code 2 (``core.cli.main``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from core.missions.exporters import EXPORT_FORMATS, format_for, load_result, route_from_result, write_export
from core.missions.importers import import_sensors


def _xy(text: str) -> tuple[float, float]:
    """``X,Y`` in metres -> (x, y)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = (float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres (two numbers), got {text!r}") from None
    return x, y


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``import`` and ``export`` sub-commands."""
    p = subparsers.add_parser(
        "import",
        help="read sensor positions (CSV or GeoJSON) into a scenario JSON",
        description="Read sensor positions (CSV with x,y or lat,lon columns, or a GeoJSON FeatureCollection "
        "of Points) into a scenario JSON. Without a cluster column the sensors are grouped by "
        "k-means.",
    )
    p.add_argument("file", type=Path, help="sensor file: .csv or .geojson")
    p.add_argument("--out", type=Path, required=True, help="scenario JSON to write")
    p.add_argument(
        "--clusters",
        type=int,
        default=None,
        metavar="K",
        help="number of clusters to form by k-means (needed when the file has no cluster column)",
    )
    p.add_argument(
        "--balanced", action="store_true", help="k-means with cluster sizes differing by at most 1"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the k-means initialisation (default 0)")
    p.add_argument(
        "--height", type=float, default=100.0, metavar="H", help="flight height h in m (default 100)"
    )
    p.add_argument(
        "--base",
        type=_xy,
        default=None,
        metavar="X,Y",
        help="base station in metres in the scenario frame, east and north of the origin for "
        "lat/lon input (default: the sensors' centroid; write --base=-5,3 for a negative X)",
    )
    p.set_defaults(handler=run_import)

    e = subparsers.add_parser(
        "export",
        help="write a solved route as a QGroundControl .plan, GeoJSON or waypoint CSV",
        description="Export a result written by `python -m core solve --out result.json`.",
    )
    e.add_argument("result", type=Path, help="solver result JSON")
    e.add_argument(
        "--format",
        choices=EXPORT_FORMATS,
        default=None,
        help="plan (QGroundControl), geojson or csv (default: from the --out suffix)",
    )
    e.add_argument("--out", type=Path, required=True, help="file to write")
    e.set_defaults(handler=run_export)


def run_import(args: argparse.Namespace) -> int:
    scenario = import_sensors(
        args.file,
        num_clusters=args.clusters,
        seed=args.seed,
        balanced=args.balanced,
        base_station=args.base,
        flight_height_m=args.height,
    )
    scenario.save(args.out)
    sizes = scenario.cluster_sizes
    if scenario.origin_latlon is None:
        where = "metric-only (no lat/lon origin)"
    else:
        where = f"geo-referenced at origin {scenario.origin_latlon[0]:.6f}, {scenario.origin_latlon[1]:.6f}"
    print(
        f"{scenario.num_sensors} sensors, {scenario.num_clusters} clusters "
        f"(sizes {sizes.min()}-{sizes.max()}), {where}; wrote {args.out}"
    )
    return 0


def run_export(args: argparse.Namespace) -> int:
    fmt = format_for(args.out, args.format)
    result, scenario, uav = load_result(args.result)
    write_export(args.out, fmt, result, scenario, uav)
    route = route_from_result(result, scenario, uav)
    print(
        f"{fmt}: {len(route.nodes)} sinks, {route.flight_length_m:.1f} m, {route.energy_j:.0f} J, "
        f"h = {route.height_m:g} m; wrote {args.out}"
    )
    return 0
