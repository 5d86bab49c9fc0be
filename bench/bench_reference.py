"""Benchmark the PyVRP reference on the shared GTSPLIB instances: optimum, tour found, gap and time.

    python bench/bench_reference.py                  # instances of 76 to 200 nodes, 10 s each
    python bench/bench_reference.py --all --time-limit 5

Prints a Markdown table (instance, nodes, sets, optimum, found, gap %, wall s, iterations). Figures only, no
assertions: the pass/fail checks live in tests/game/test_reference.py.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from core.model.gtsplib import KNOWN_OPTIMA, read_gtsp
from core.routing.reference import solve_reference

DEFAULT_INSTANCES = Path(__file__).resolve().parents[2] / "shared" / "instances"
MIN_NODES, MAX_NODES = 76, 200


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=10.0, help="PyVRP search budget per instance (s)")
    parser.add_argument("--seed", type=int, default=0, help="PyVRP seed")
    parser.add_argument(
        "--all", action="store_true", help=f"every instance, not only {MIN_NODES}-{MAX_NODES} nodes"
    )
    parser.add_argument("--instances", type=Path, default=DEFAULT_INSTANCES, help="folder of .gtsp files")
    args = parser.parse_args(argv)

    if not args.instances.is_dir():
        parser.error(f"no instance folder at {args.instances}")
    scenarios = sorted((read_gtsp(p) for p in args.instances.glob("*.gtsp")), key=lambda s: s.num_sensors)
    if not args.all:
        scenarios = [s for s in scenarios if MIN_NODES <= s.num_sensors <= MAX_NODES]

    print(f"PyVRP reference, time limit {args.time_limit:g} s, seed {args.seed}\n")
    print(
        "| instance | nodes | sets | optimum | PyVRP | PyVRP gap % | reference (+ descent) | gap % | wall s "
        "| iterations |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for s in scenarios:
        r = solve_reference(s, time_limit_s=args.time_limit, seed=args.seed)
        optimum = KNOWN_OPTIMA.get(s.name)
        gap = "" if optimum is None else f"{100.0 * (r.tour_length - optimum) / optimum:.2f}"
        pgap = "" if optimum is None else f"{100.0 * (r.pyvrp_tour_length - optimum) / optimum:.2f}"
        print(
            f"| {s.name} | {s.num_sensors} | {s.num_clusters} | {optimum if optimum is not None else ''} "
            f"| {r.pyvrp_tour_length:g} | {pgap} | {r.tour_length:g} | {gap} | {r.wall_s:.1f} | "
            f"{r.iterations} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
