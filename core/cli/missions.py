"""``python -m core import`` (sensor file -> scenario JSON) and ``python -m core export`` (result -> mission).

    python -m core import sensors.csv --out scenario.json --clusters 20 [--balanced] [--seed N]
                          [--height H] [--base X,Y] [--radio-range M] [--battery-wh WH [--reserve PCT]]
                          [--launch-sites auto|X,Y[;X,Y...]] [--split-regions] [--no-fly FILE]
    python -m core export result.json --format plan|geojson|csv|waypoints --out mission.plan
                          [--allow-over-battery]

Both print one summary line; input errors end as one line on stderr with exit code 2 (``core.cli.main``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from core.cli.args import (
    CliError,
    add_no_fly_options,
    add_wind_options,
    battery_uav,
    percent,
    positive_float,
    wind_of,
)
from core.missions.exporters import EXPORT_FORMATS, format_for, sortie_paths, write_export
from core.missions.importers import import_regions, import_sensors
from core.missions.routes import battery_line, load_result, sorties_from_result
from core.missions.zones import with_no_fly
from core.model.radio import sink_candidates
from core.model.sites import choose_launch_sites
from core.model.sorties import cluster_reach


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


def _sites(text: str) -> str | list[tuple[float, float]]:
    """``auto``, or ``X,Y;X,Y;...`` in metres -> a list of (x, y)."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        sites = [_xy(part) for part in text.split(";") if part.strip()]
    except argparse.ArgumentTypeError:
        sites = []
    if not sites or not all(math.isfinite(v) for xy in sites for v in xy):
        raise argparse.ArgumentTypeError(
            f"expected auto, or X,Y;X,Y;... in metres (pairs of numbers separated by ;), got {text!r}"
        )
    return sites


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
    p.add_argument(
        "--radio-range",
        type=positive_float,
        default=None,
        metavar="M",
        help="sensor radio range in m: report the clusters in which no node reaches every member "
        "(no sink candidate; `solve --radio-range` refuses them)",
    )
    p.add_argument(
        "--battery-wh",
        type=positive_float,
        default=None,
        metavar="WH",
        help="UAV battery in Wh: report the clusters that no sortie from the base can serve on it, and the "
        "battery that would reach them all (with --reserve alone: the default 129.96 Wh)",
    )
    p.add_argument(
        "--reserve",
        type=percent,
        default=None,
        metavar="PCT",
        help="share of the battery never planned for, in %% (default 20); reports the reach as --battery-wh",
    )
    p.add_argument(
        "--launch-sites",
        type=_sites,
        default=None,
        metavar="auto|X,Y;...",
        help="places besides the base that sorties may take off from and land at (the UAV is driven "
        "there): auto chooses the fewest sensor positions from which every cluster is in reach on the "
        "battery (--battery-wh; default 129.96 Wh), or give them as X,Y;X,Y in metres in the scenario "
        "frame (write --launch-sites=-5,3 for a negative X)",
    )
    p.add_argument(
        "--split-regions",
        action="store_true",
        help="a lat/lon deployment wider than the local frame's 100 km: write one scenario per region "
        "(OUT-1.json, OUT-2.json, ...) instead of refusing it; --clusters is shared in proportion",
    )
    add_no_fly_options(p)
    add_wind_options(p)
    p.set_defaults(handler=run_import)

    e = subparsers.add_parser(
        "export",
        help="write a solved route as QGroundControl .plan files, GeoJSON, CSV or QGC WPL .waypoints",
        description="Export a result written by `python -m core solve --out result.json`. A route that one "
        "battery cannot fly is split into sorties, each from its site and back (the result's own, or the "
        "optimal split of its tour); .plan and .waypoints then write one file per sortie: mission-1.plan, "
        "mission-2.plan, ... for --out mission.plan.",
    )
    e.add_argument("result", type=Path, help="solver result JSON")
    e.add_argument(
        "--format",
        choices=EXPORT_FORMATS,
        default=None,
        help="plan (QGroundControl), geojson, csv or waypoints (QGC WPL 110); default: from the --out suffix",
    )
    e.add_argument("--out", type=Path, required=True, help="file to write")
    e.add_argument(
        "--allow-over-battery",
        action="store_true",
        help="write a sortie that needs more than the usable battery anyway (with a warning); "
        "without it such an export is refused",
    )
    e.set_defaults(handler=run_export)


def _range_report(scenario, radio_range: float | None) -> str:
    """'' without a range; else how many nodes may be sinks (a warning on stderr for uncovered clusters)."""
    if radio_range is None:
        return ""
    cands = sink_candidates(scenario, radio_range)
    if cands.uncovered:
        print(f"warning: {cands.message(scenario)}", file=sys.stderr)
    return (
        f"; radio range {radio_range:g} m: {int(cands.mask.sum())} of {scenario.num_sensors} nodes may be "
        f"sinks, {len(cands.uncovered)} cluster(s) without a candidate"
    )


def _reach_report(scenario, args: argparse.Namespace) -> str:
    """'' without --battery-wh or --reserve; else whether one base reaches every cluster (a warning on
    stderr if not)."""
    if args.battery_wh is None and args.reserve is None:
        return ""
    uav = battery_uav(args)
    reach = cluster_reach(scenario, uav, sink_candidates(scenario, args.radio_range).mask)
    if reach.out_of_reach:
        print(f"warning: {reach.message(scenario)}", file=sys.stderr)
        return f"; {len(reach.out_of_reach)} cluster(s) out of reach on {uav.battery_wh:g} Wh"
    return (
        f"; every cluster in reach on {uav.battery_wh:g} Wh (the farthest needs "
        f"{reach.need_j.max() / 3600:.1f} of {uav.usable_energy_j / 3600:.1f} Wh usable)"
    )


def _with_sites(scenario, args: argparse.Namespace):
    """(scenario, text): the scenario with ``--launch-sites`` added and a summary fragment ('' without)."""
    if args.launch_sites is None:
        return scenario, ""
    if args.launch_sites == "auto":
        uav = battery_uav(args)
        limited = args.radio_range is not None or scenario.no_fly is not None
        mask = sink_candidates(scenario, args.radio_range).mask if limited else None
        try:
            sites = choose_launch_sites(scenario, uav, mask)
        except ValueError as e:
            raise CliError(f"--launch-sites auto: {e}") from None
        scenario = dataclasses.replace(
            scenario,
            launch_sites=np.vstack([scenario.sites[1:], sites]) if len(sites) else scenario.launch_sites,
        )
        return scenario, (
            f"; {len(sites)} launch site(s) chosen so that every cluster is in reach on {uav.battery_wh:g} Wh"
            if len(sites)
            else f"; no launch site needed: the base reaches every cluster on {uav.battery_wh:g} Wh"
        )
    sites = np.array(args.launch_sites, dtype=float)
    scenario = dataclasses.replace(scenario, launch_sites=np.vstack([scenario.sites[1:], sites]))
    return scenario, f"; {len(sites)} launch site(s) given"


def _summary(scenario, out: Path) -> str:
    sizes = scenario.cluster_sizes
    if scenario.origin_latlon is None:
        where = "metric-only (no lat/lon origin)"
    else:
        where = f"geo-referenced at origin {scenario.origin_latlon[0]:.6f}, {scenario.origin_latlon[1]:.6f}"
    zones = ""
    if scenario.no_fly is not None:
        zones = (
            f", {len(scenario.no_fly.polygons)} no-fly zone(s) ({int(scenario.in_no_fly.sum())} sensor(s) "
            "inside, never sinks)"
        )
    if scenario.wind is not None and not scenario.wind.calm:
        zones += f", wind {scenario.wind.describe()}"
    return (
        f"{scenario.num_sensors} sensors, {scenario.num_clusters} clusters "
        f"(sizes {sizes.min()}-{sizes.max()}), {where}{zones}; wrote {out}"
    )


def run_import(args: argparse.Namespace) -> int:
    if args.split_regions:
        scenarios = import_regions(
            args.file,
            num_clusters=args.clusters,
            seed=args.seed,
            balanced=args.balanced,
            base_station=args.base,
            flight_height_m=args.height,
        )
        if args.no_fly is not None:
            scenarios = [with_no_fly(s, args.no_fly, args.no_fly_clearance) for s in scenarios]
        if wind_of(args) is not None:
            scenarios = [dataclasses.replace(s, wind=wind_of(args)) for s in scenarios]
        outs = [args.out] if len(scenarios) == 1 else sortie_paths(args.out, len(scenarios))
        placed = [_with_sites(scenario, args) for scenario in scenarios]  # all checked before any write
        for (scenario, _), out in zip(placed, outs):
            scenario.save(out)
        for r, ((scenario, sites), out) in enumerate(zip(placed, outs), start=1):
            prefix = f"region {r} of {len(scenarios)}: " if len(scenarios) > 1 else ""
            print(
                prefix
                + _summary(scenario, out)
                + sites
                + _range_report(scenario, args.radio_range)
                + _reach_report(scenario, args)
            )
        return 0
    scenario = import_sensors(
        args.file,
        num_clusters=args.clusters,
        seed=args.seed,
        balanced=args.balanced,
        base_station=args.base,
        flight_height_m=args.height,
    )
    if args.no_fly is not None:
        scenario = with_no_fly(scenario, args.no_fly, args.no_fly_clearance)
    if wind_of(args) is not None:
        scenario = dataclasses.replace(scenario, wind=wind_of(args))
    scenario, sites = _with_sites(scenario, args)
    scenario.save(args.out)
    print(
        _summary(scenario, args.out)
        + sites
        + _range_report(scenario, args.radio_range)
        + _reach_report(scenario, args)
    )
    return 0


def run_export(args: argparse.Namespace) -> int:
    fmt = format_for(args.out, args.format)
    result, scenario, uav = load_result(args.result)
    written = write_export(args.out, fmt, result, scenario, uav, allow_over_battery=args.allow_over_battery)
    routes = sorties_from_result(result, scenario, uav)
    over = [r.sortie + 1 for r in routes if r.over_battery]
    if over:
        print(
            f"warning: sortie(s) {', '.join(map(str, over))} need more than the usable battery "
            f"({uav.usable_energy_j / 3600:.1f} Wh); written because of --allow-over-battery",
            file=sys.stderr,
        )
    sinks = sum(len(r.nodes) for r in routes)
    length = sum(r.flight_length_m for r in routes)
    energy = sum(r.energy_j for r in routes)
    names = ", ".join(str(p) for p in written)
    print(
        f"{fmt}: {sinks} sinks, {length:.1f} m, {energy:.0f} J, {battery_line(routes, uav)}, "
        f"h = {routes[0].height_m:g} m; wrote {names}"
    )
    return 0
