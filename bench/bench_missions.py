"""Flyable missions: battery sorties, the multi-sortie reference, exported plans, radio range, geography.

    python bench/bench_missions.py [--part all|paper|wide|sites|radio|geo] [--time-limit S]
                                   [--battery-wh WH] [--areas WxD ...] [--launch-sites]

Prints Markdown tables (bench/README.md, "Missions and batteries"):

* paper: paper scale, default battery, 1 UAV: sorties and share of the battery for the reference's route
  (seeds 0-4) and the game's (seed 0).
* wide: 36 air-quality-like stations spread uniformly (generated as lat/lon, imported with k-means into 6
  clusters, base at the centroid) with a 150 Wh battery: over 80 km x 70 km (the wide deployment), and the
  same shape at 16 km x 14 km; the game's sorties against PyVRP's multi-sortie reference (same limit).
  With --launch-sites, a deployment the base cannot serve gets the fewest launch sites that reach every
  cluster (``core.model.sites.choose_launch_sites``, what ``import --launch-sites auto`` does), and both
  the game and PyVRP (one depot per site) fly from them.
  Every exported .plan is re-read and its energy recomputed from its own coordinates and hold times.
* sites: at paper scale (seeds 0-2) with two launch sites besides the base, the game against PyVRP's
  multi-depot reference (and the reference's energy from the base alone).
* radio: at paper scale (seeds 0-2), the range each cluster's best-placed node and its central node need
  to reach every member; the sensors' round energy and the network lifetime for the reference's sinks and
  for the central nodes, without and with a 500 m range.
* geo: the local frame against pyproj (largest difference, time for 100,000 points each way).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.missions import geo  # noqa: E402
from core.missions.exporters import write_export  # noqa: E402
from core.missions.importers import import_sensors  # noqa: E402
from core.missions.routes import sorties_from_result  # noqa: E402
from core.model.energy import flight_power, hover_power  # noqa: E402
from core.model.params import GameParams, UavParams  # noqa: E402
from core.model.radio import RadioParams, lifetime_rounds, reach, round_energy, sink_candidates  # noqa: E402
from core.model.scenario import paper_scenario  # noqa: E402
from core.model.sites import choose_launch_sites  # noqa: E402
from core.model.sorties import split_route  # noqa: E402
from core.routing.sortie_reference import solve_sortie_reference  # noqa: E402
from core.solve import solve, torch_threads  # noqa: E402

ORIGIN = (47.37, 8.54)  # around Zurich; any mid-latitude origin will do


def table(header: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def plan_energies(result: dict, scenario, uav: UavParams, folder: Path) -> list[float]:
    """Export the result's .plan files and recompute each one's energy from its own items."""
    written = write_export(folder / "mission.plan", "plan", result, scenario, uav, allow_over_battery=True)
    out = []
    for p in written:
        plan = json.loads(p.read_text())
        items = plan["mission"]["items"]
        home = plan["mission"]["plannedHomePosition"]
        pts = [(home[0], home[1])] + [(i["params"][4], i["params"][5]) for i in items if i["command"] == 16]
        pts.append((home[0], home[1]))
        x, y = geo.to_local(
            np.array([a for a, _ in pts]), np.array([b for _, b in pts]), scenario.origin_latlon
        )
        length = float(np.hypot(np.diff(x), np.diff(y)).sum()) + 2 * items[0]["params"][6]
        hold = sum(i["params"][0] for i in items if i["command"] == 16)
        out.append(flight_power(uav) / uav.speed_mps * length + hover_power(uav) * hold)
    return out


def part_paper(time_limit: float) -> None:
    uav = UavParams()
    rows = []
    for seed in range(5):
        r = solve(paper_scenario(seed), "reference", seed, time_limit_s=time_limit)
        rows.append(["reference", seed, len(r.sorties), f"{r.energy_j:,.0f}", r.battery_line, r.feasible])
    g = solve(paper_scenario(0), "gf-dueling", 0)
    rows.append(["gf-dueling", 0, len(g.sorties), f"{g.energy_j:,.0f}", g.battery_line, g.feasible])
    print(
        f"\nPaper scale, default battery ({uav.battery_wh:g} Wh, {uav.reserve_percent:g} % reserve), 1 UAV:\n"
    )
    print(table(["algo", "seed", "sorties", "energy J", "battery", "feasible"], rows))


def stations(tmp: Path, width_km: float, depth_km: float, seed: int) -> Path:
    """36 stations uniform over width x depth around ORIGIN, as a lat/lon CSV (what a user imports)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-width_km / 2, width_km / 2, 36) * 1000
    y = rng.uniform(-depth_km / 2, depth_km / 2, 36) * 1000
    lat, lon = geo.to_latlon(x, y, ORIGIN)
    p = tmp / f"stations-{width_km:g}x{depth_km:g}-s{seed}.csv"
    rows = "".join(f"{i},{float(a)!r},{float(b)!r}\n" for i, (a, b) in enumerate(zip(lat, lon)))
    p.write_text("id,lat,lon\n" + rows)
    return p


def area(text: str) -> tuple[float, float]:
    """'80x70' -> (80.0, 70.0): width and depth in km."""
    try:
        width, depth = (float(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxDEPTH in km such as 80x70, got {text!r}") from None
    if not (width > 0 and depth > 0):
        raise argparse.ArgumentTypeError(f"width and depth must be positive, got {text!r}")
    return width, depth


def part_wide(
    time_limit: float,
    battery_wh: float = 150.0,
    areas: tuple = ((80.0, 70.0), (16.0, 14.0)),
    launch_sites: bool = False,
) -> None:
    uav = UavParams(battery_wh=battery_wh)
    rows, plan_rows = [], []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for width, depth in areas:
            for seed in range(3):
                scenario = import_sensors(stations(tmp, width, depth, seed), num_clusters=6, seed=0)
                # The farthest cluster's best sink, flown alone: can one battery reach it at all?
                need = [
                    min(
                        split_route(scenario, np.array([n] * 6), np.array([c]), uav).energy_j
                        for n in scenario.members[c]
                    )
                    for c in range(6)
                ]
                far = max(need) / 3600
                name = f"{width:g} km x {depth:g} km, s{seed}"
                sites = 0
                if launch_sites and far > uav.usable_energy_j / 3600:
                    chosen = choose_launch_sites(scenario, uav)
                    scenario = dataclasses.replace(scenario, launch_sites=chosen)
                    sites = len(chosen)
                elif far > uav.usable_energy_j / 3600:
                    rows.append([name, f"{far:.0f}", 0, "out of reach", "", "", "", "", ""])
                    continue
                t = time.perf_counter()
                ref = solve_sortie_reference(scenario, uav, time_limit_s=time_limit, seed=0)
                ref_s = time.perf_counter() - t
                t = time.perf_counter()
                game = solve(scenario, "gf-dueling", 0, uav=uav, game=GameParams())
                game_s = time.perf_counter() - t
                gap = (game.energy_j / ref.plan.energy_j - 1) * 100
                rows.append(
                    [
                        name,
                        f"{far:.0f}",
                        sites,
                        f"{game.energy_j:,.0f}",
                        len(game.sorties),
                        f"{ref.plan.energy_j:,.0f}",
                        len(ref.plan.sorties),
                        f"{gap:.2f}",
                        f"{game_s:.0f} / {ref_s:.0f}",
                    ]
                )
                energies = plan_energies(game.to_dict(), scenario, uav, tmp)
                plan_rows.append(
                    [
                        name,
                        len(energies),
                        f"{max(energies) / 3600:.1f}",
                        f"{uav.usable_energy_j / 3600:.1f}",
                        max(energies) <= uav.usable_energy_j,
                    ]
                )
                routes = sorties_from_result(game.to_dict(), scenario, uav)
                assert abs(sum(r.energy_j for r in routes) - game.energy_j) < 1e-6 * game.energy_j
    print(f"\n36 stations, 6 clusters, base at the centroid, {uav.battery_wh:g} Wh battery (usable "
          f"{uav.usable_energy_j / 3600:.0f} Wh); G-F Dueling (default budget) vs PyVRP multi-sortie "
          f"({time_limit:g} s):\n")  # fmt: skip
    print(
        table(
            [
                "deployment",
                "farthest cluster alone from the base, Wh",
                "launch sites",
                "G-F Dueling J",
                "sorties",
                "PyVRP multi-sortie J",
                "sorties",
                "gap %",
                "wall s (game / PyVRP)",
            ],
            rows,
        )
    )
    print("\nExported .plan files, energy recomputed from each file's own coordinates and hold times:\n")
    print(table(["deployment", "plans", "largest plan Wh", "usable Wh", "all within"], plan_rows))


def part_sites(time_limit: float) -> None:
    """Paper scale (seeds 0-2), default battery, with two launch sites beside the base: the sensors nearest
    the middle of the area and the middle of its right edge (the base is at the middle of the left edge)."""
    uav = UavParams()
    rows = []
    for seed in range(3):
        s = paper_scenario(seed)
        width, depth = s.positions.max(axis=0)
        spots = np.array([[width / 2, depth / 2], [width, depth / 2]])
        near = [int(np.argmin(np.linalg.norm(s.positions - p, axis=1))) for p in spots]
        s = dataclasses.replace(s, launch_sites=s.positions[near])
        t = time.perf_counter()
        ref = solve_sortie_reference(s, uav, time_limit_s=time_limit, seed=0)
        ref_s = time.perf_counter() - t
        one = solve(paper_scenario(seed), "reference", seed, time_limit_s=time_limit)
        t = time.perf_counter()
        game = solve(s, "gf-dueling", 0, uav=uav, game=GameParams())
        game_s = time.perf_counter() - t
        rows.append(
            [
                seed,
                f"{one.energy_j:,.0f}",
                f"{game.energy_j:,.0f}",
                len(game.sorties),
                f"{ref.plan.energy_j:,.0f}",
                len(ref.plan.sorties),
                f"{(game.energy_j / ref.plan.energy_j - 1) * 100:.2f}",
                f"{game_s:.0f} / {ref_s:.0f}",
            ]
        )
    print("\nPaper scale, default battery, two launch sites (middle, right edge); G-F Dueling vs PyVRP "
          f"multi-depot ({time_limit:g} s):\n")  # fmt: skip
    header = ["seed", "reference from the base alone J", "G-F Dueling J", "sorties", "PyVRP multi-depot J"]
    print(table(header + ["sorties", "gap %", "wall s (game / PyVRP)"], rows))


def part_radio(time_limit: float) -> None:
    uav, radio = UavParams(), RadioParams()
    rows, ledger = [], []
    for seed in range(3):
        s = paper_scenario(seed)
        r = reach(s)
        best = np.array([r[m].min() for m in s.members])
        central = r[s.central_nodes]
        cands = sink_candidates(s, 500.0)
        rows.append(
            [
                seed,
                f"{np.median(best):.0f}",
                f"{best.max():.0f}",
                f"{np.median(central):.0f}",
                f"{central.max():.0f}",
                f"{int(cands.mask.sum())} / {s.num_sensors}",
                len(cands.uncovered),
            ]
        )
        for label, game in (("no range", GameParams()), ("500 m", GameParams(radio_range_m=500.0))):
            ref = solve(s, "reference", seed, time_limit_s=time_limit, game=game)
            index = {int(n): i for i, n in enumerate(s.node_ids)}
            heads = np.array([index[h] for h in ref.heads])
            e_ref = round_energy(s, heads, uav, radio)
            e_cen = round_energy(s, s.central_nodes, uav, radio)
            out_of_range = sum(
                bool(np.linalg.norm(s.positions[m] - s.positions[heads[c]], axis=1).max() > 500.0)
                for c, m in enumerate(s.members)
            )
            ledger.append(
                [
                    seed,
                    label,
                    f"{ref.energy_j:,.0f}",
                    f"{e_ref.sum():.1f}",
                    f"{e_cen.sum():.1f}",
                    lifetime_rounds(e_ref, radio),
                    lifetime_rounds(e_cen, radio),
                    out_of_range,
                ]
            )
    print("\nRadio range each cluster needs at paper scale (m; best-placed node / central node):\n")
    print(
        table(
            ["seed", "best median", "best worst", "central median", "central worst", "candidates at 500 m",
             "uncovered at 500 m"],
            rows,
        )
    )  # fmt: skip
    print(
        f"\nSensors' ledger per collection round (first-order radio model, {radio.sensor_battery_j:g} J "
        "per sensor), reference route's sinks vs central nodes:\n"
    )
    print(
        table(
            ["seed", "range", "UAV J (reference)", "sensors J (reference sinks)", "sensors J (central)",
             "lifetime rounds (reference)", "lifetime rounds (central)", "reference clusters out of 500 m"],
            ledger,
        )
    )  # fmt: skip


def _best_of(f, n: int = 7) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def part_geo() -> None:
    import pyproj

    rng = np.random.default_rng(0)
    lat = ORIGIN[0] + rng.uniform(-0.85, 0.85, 100_000)
    lon = ORIGIN[1] + rng.uniform(-1.2, 1.2, 100_000)
    proj4 = f"+proj=ortho +lat_0={ORIGIN[0]} +lon_0={ORIGIN[1]} +ellps=WGS84 +units=m"

    def transformer():
        return pyproj.Transformer.from_crs("EPSG:4326", pyproj.CRS.from_proj4(proj4), always_xy=True)

    t = transformer()
    x, y = geo.to_local(lat, lon, ORIGIN)
    px, py = t.transform(lon, lat)
    back_lat, back_lon = geo.to_latlon(px, py, ORIGIN)
    plon, plat = t.transform(px, py, direction="INVERSE")
    fwd = max(np.abs(x - px).max(), np.abs(y - py).max())
    inv = max(np.abs(back_lat - plat).max(), np.abs(back_lon - plon).max())
    la, lo = lat[:200], lon[:200]
    fwd_hand = _best_of(lambda: geo.to_local(lat, lon, ORIGIN))
    fwd_proj = _best_of(lambda: t.transform(lon, lat))
    inv_hand = _best_of(lambda: geo.to_latlon(x, y, ORIGIN))
    inv_proj = _best_of(lambda: t.transform(x, y, direction="INVERSE"))
    small_hand = _best_of(lambda: geo.to_local(la, lo, ORIGIN), 50)
    small_proj = _best_of(lambda: transformer().transform(lo, la), 20)
    rows = [
        ["lat/lon -> x, y, 100,000 points", f"{fwd:.1e} m", f"{fwd_hand:.4f}", f"{fwd_proj:.4f}"],
        ["x, y -> lat/lon, 100,000 points", f"{inv:.1e} deg", f"{inv_hand:.4f}", f"{inv_proj:.4f}"],
        ["lat/lon -> x, y, 200 points, new transformer", "", f"{small_hand:.5f}", f"{small_proj:.5f}"],
    ]  # fmt: skip
    print(
        "\nLocal frame vs pyproj (+proj=ortho, WGS84), points within about 100 km (best of several runs):\n"
    )
    print(table(["case", "largest difference", "hand-written s", "pyproj s"], rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("all", "paper", "wide", "sites", "radio", "geo"), default="all")
    ap.add_argument("--time-limit", type=float, default=10.0, help="PyVRP search time per reference (s)")
    ap.add_argument(
        "--battery-wh", type=float, default=150.0, help="battery of the wide part (Wh; default 150)"
    )
    ap.add_argument(
        "--launch-sites",
        action="store_true",
        help="wide part: give a deployment the base cannot serve the fewest launch sites that reach it",
    )
    ap.add_argument(
        "--areas",
        type=area,
        nargs="+",
        default=[(80.0, 70.0), (16.0, 14.0)],
        metavar="WxD",
        help="deployments of the wide part, width x depth in km (default: 80x70 16x14)",
    )
    args = ap.parse_args()
    torch_threads(1)
    if args.part in ("all", "geo"):
        part_geo()
    if args.part in ("all", "radio"):
        part_radio(args.time_limit)
    if args.part in ("all", "paper"):
        part_paper(args.time_limit)
    if args.part in ("all", "sites"):
        part_sites(args.time_limit)
    if args.part in ("all", "wide"):
        if not args.battery_wh > 0:
            ap.error(f"--battery-wh must be positive, got {args.battery_wh:g}")
        part_wide(args.time_limit, args.battery_wh, tuple(args.areas), args.launch_sites)


if __name__ == "__main__":
    main()
