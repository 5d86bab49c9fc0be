"""Benchmark planning around no-fly zones: the game against the reference on the detoured distances.

    python bench/bench_nofly.py                              # paper scale, two walls, seeds 0-2
    python bench/bench_nofly.py --seeds 0 1 2 --algos gf-attention gf-dueling --time-limit 10

Two walls cross the paper's 7 km x 2 km area (x 2000-2300 m, y 200-1800 m and x 4500-4800 m, y 0-1500 m:
most straight legs between clusters on either side would cross them); the sensors inside a wall send but are
never sinks. For every seed: the reference (PyVRP on the detoured distances, then the descent) and each
game (CLI defaults). Prints a Markdown table, with how much the walls add to the reference's still-air
energy; figures only, the pass/fail checks live in tests/model/test_nofly*.py and tests/missions/.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from core.model.nofly import NoFlyZones
from core.model.params import UavParams
from core.model.scenario import paper_scenario
from core.solve import solve

WALLS = (
    np.array([[2000.0, 200.0], [2300.0, 200.0], [2300.0, 1800.0], [2000.0, 1800.0]]),
    np.array([[4500.0, 0.0], [4800.0, 0.0], [4800.0, 1500.0], [4500.0, 1500.0]]),
)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--algos", nargs="+", default=["gf-attention"])
    parser.add_argument("--time-limit", type=float, default=10.0, help="PyVRP search budget (s)")
    args = parser.parse_args(argv)
    uav = UavParams()
    zones = NoFlyZones(polygons=WALLS, names=("west wall", "east wall"))
    print(f"paper scale, two walls, reference PyVRP {args.time_limit:g} s + descent\n")
    print("| seed | algo | open sky reference kJ | reference kJ | game kJ | gap to reference % | game s |")
    print("|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        open_sky = paper_scenario(seed)
        walled = dataclasses.replace(open_sky, no_fly=zones)
        free = solve(open_sky, "reference", seed, time_limit_s=args.time_limit, uav=uav)
        ref = solve(walled, "reference", seed, time_limit_s=args.time_limit, uav=uav)
        for algo in args.algos:
            t0 = time.perf_counter()
            game = solve(walled, algo, seed, uav=uav)
            wall = time.perf_counter() - t0
            gap = (game.energy_j - ref.energy_j) / ref.energy_j * 100
            print(
                f"| {seed} | {algo} | {free.energy_j / 1e3:,.3f} | {ref.energy_j / 1e3:,.3f} "
                f"| {game.energy_j / 1e3:,.3f} | {gap:+.2f} | {wall:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
