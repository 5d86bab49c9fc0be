"""Benchmark planning in a wind: the game against the asymmetric PyVRP reference, and what the wind-aware plan
saves against the still-air plan flown in the same wind.

    python bench/bench_wind.py                              # paper scale, --wind 8,270, seeds 0-2
    python bench/bench_wind.py --wind 8,270 --seeds 0 1 2 --algos gf-attention gf-dueling --time-limit 10

For every seed: the reference (PyVRP on the asymmetric planning lengths, then the descent) and each game
(CLI defaults) in the wind; the same game in still air, its route then flown in the wind as planned (in its
planned direction: a still-air plan has none preferred). Prints a Markdown table; figures only, the pass/fail
checks live in tests/model/test_wind.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from core.model.params import GameParams, UavParams
from core.model.scenario import paper_scenario
from core.model.wind import Wind, in_wind
from core.routing.objective import RouteObjective
from core.solve import solve


def flown_in(windy, uav: UavParams, result) -> float:
    """The UAV energy (J) of a result's route (node and cluster ids) flown in ``windy``'s wind, over its
    sorties."""
    air = in_wind(windy, uav)
    index = {int(n): i for i, n in enumerate(air.node_ids)}
    cindex = {int(c): k for k, c in enumerate(air.cluster_ids)}
    heads = np.array([index[h] for h in result.heads], dtype=np.int64)
    order = np.array([cindex[c] for c in result.order], dtype=np.int64)
    objective = RouteObjective(air, uav, GameParams(uavs=result.uavs, objective=result.objective))
    return objective.uav_energy(heads, order, air.tour_length(heads, order))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wind", type=Wind.parse, default=Wind(8.0, 270.0), help="SPEED,FROM_DEG")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--algos", nargs="+", default=["gf-attention"])
    parser.add_argument("--time-limit", type=float, default=10.0, help="PyVRP search budget (s)")
    args = parser.parse_args(argv)
    uav = UavParams()
    print(f"paper scale, wind {args.wind.describe()}, reference PyVRP {args.time_limit:g} s + descent\n")
    print(
        "| seed | algo | reference kJ | game kJ | gap to reference % | still-air plan in the wind kJ "
        "| wind-aware saves % | game s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        still = paper_scenario(seed)
        windy = dataclasses.replace(still, wind=args.wind)
        ref = solve(windy, "reference", seed, time_limit_s=args.time_limit, uav=uav)
        for algo in args.algos:
            t0 = time.perf_counter()
            game = solve(windy, algo, seed, uav=uav)
            wall = time.perf_counter() - t0
            calm = solve(still, algo, seed, uav=uav)
            calm_in_wind = flown_in(windy, uav, calm)
            gap = (game.energy_j - ref.energy_j) / ref.energy_j * 100
            saves = (calm_in_wind - game.energy_j) / calm_in_wind * 100
            print(
                f"| {seed} | {algo} | {ref.energy_j / 1e3:,.3f} | {game.energy_j / 1e3:,.3f} | {gap:+.2f} "
                f"| {calm_in_wind / 1e3:,.3f} | {saves:.2f} | {wall:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
