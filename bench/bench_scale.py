"""Profile the games at 100, 200 and 500 clusters: epochs per second and where the time goes.

    python bench/bench_scale.py                                   # gf-attention, K = 100 200 500, 60 s each
    python bench/bench_scale.py --clusters 100 200 --algos gf-attention gf-dueling --seconds 120

For every K a WSN-like instance (``bench_core.wsn_instance``, seed 0, 10 sensors per cluster) is played
for a wall-clock budget under cProfile, one torch thread. Prints, per game: epochs reached, epochs per
second, the best energy and the functions of the project with the largest own time (``tottime``) and
cumulative time, so a slow part at scale is named. Figures only, no assertions.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import wsn_instance  # noqa: E402

from core.game.game import StackelbergGame  # noqa: E402
from core.model.params import UavParams  # noqa: E402

ROOT = str(Path(__file__).resolve().parents[1])


def project_rows(stats: pstats.Stats, key: str, top: int) -> list[tuple[str, float, float, int]]:
    """(function, own s, cumulative s, calls) of the project's functions with the largest ``key``."""
    rows = []
    for (path, line, name), (_, calls, tottime, cumtime, _) in stats.stats.items():
        if not path.startswith(ROOT) or "/bench/" in path:
            continue
        rel = path[len(ROOT) + 1 :]
        rows.append((f"{rel}:{line} {name}", tottime, cumtime, calls))
    index = 1 if key == "tottime" else 2
    return sorted(rows, key=lambda r: -r[index])[:top]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clusters", type=int, nargs="+", default=[100, 200, 500])
    parser.add_argument("--algos", nargs="+", default=["gf-attention"])
    parser.add_argument("--seconds", type=float, default=60.0, help="wall-clock budget per game (s)")
    parser.add_argument("--top", type=int, default=8, help="functions listed per game")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    uav = UavParams(battery_wh=1_000_000.0)  # one flight: the learners' part, not the split, is profiled
    for k in args.clusters:
        scenario = wsn_instance(0, k, mixed=False)
        for algo in args.algos:
            t0 = time.perf_counter()
            game = StackelbergGame(scenario, algo, 0, uav=uav)
            built = time.perf_counter() - t0
            profile = cProfile.Profile()
            profile.enable()
            t1 = time.perf_counter()
            result = game.run(time_limit_s=args.seconds)
            played = time.perf_counter() - t1
            profile.disable()
            stats = pstats.Stats(profile)
            print(
                f"\n### K = {k}, {algo}: {result.epochs} epochs in {played:.1f} s "
                f"({result.epochs / played:.1f} epochs/s; built in {built:.1f} s), best "
                f"{result.energy_j / 1e3:,.1f} kJ\n"
            )
            print("| function (own time) | own s | cumulative s | calls |")
            print("|---|---|---|---|")
            for name, own, cum, calls in project_rows(stats, "tottime", args.top):
                print(f"| `{name}` | {own:.2f} | {cum:.2f} | {calls} |")
            print("\n| function (cumulative) | own s | cumulative s | calls |")
            print("|---|---|---|---|")
            for name, own, cum, calls in project_rows(stats, "cumtime", args.top):
                print(f"| `{name}` | {own:.2f} | {cum:.2f} | {calls} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
