"""The large GTSPLIB instances (500-1,100 nodes, bench/instances): one algorithm's gap to the best known.

    python bench/bench_gtsplib_large.py                          # gf-attention on all five (long)
    python bench/bench_gtsplib_large.py --algo attention         # zero-shot (fast)
    python bench/bench_gtsplib_large.py --algo reference --time-limit 60 --instances 107att532 157rat783

The values are the GLNS benchmark's best known (``core.model.gtsplib.BEST_KNOWN``, sources in
bench/instances/README.md), not proven optima, so a gap can be negative. The games play the one-flight
objective (``battery_sorties=False``) as bench/bench_attention.py does for GTSPLIB: the best known values are
single tours. ``--epochs`` and ``--time-limit`` go to ``core.solve.solve`` (for ``reference`` the time limit
is PyVRP's search time, default 10 s).

One torch thread. ``cpu s`` is the process time of the solve, the fairer speed figure on a shared machine
(``wall s`` counts the other jobs' time slices too).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import row  # noqa: E402

from core.algorithms import ALGORITHMS, algorithm  # noqa: E402
from core.model.gtsplib import BEST_KNOWN, read_gtsp  # noqa: E402
from core.solve import solve, torch_threads  # noqa: E402

LARGE = Path(__file__).resolve().parent / "instances"


def run(
    names: list[str], algo: str, seed: int, epochs: int | None, time_limit_s: float | None
) -> list[float]:
    """Solve each instance once, print a Markdown row per instance, return the gaps (%)."""
    game = algorithm(algo).game_params(battery_sorties=False)  # one flight (see the docstring)
    print(row("instance", "clusters", "nodes", "best known", f"{algo} length", "gap %", "wall s", "cpu s"))
    print(row(*["---"] * 8))
    gaps = []
    for name in names:
        s = read_gtsp(LARGE / f"{name}.gtsp")
        best = BEST_KNOWN[name].length
        c0, t0 = time.process_time(), time.perf_counter()
        res = solve(s, algo, seed, instance=name, epochs=epochs, time_limit_s=time_limit_s, game=game)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        gap = 100.0 * (res.tour_length / best - 1.0)
        gaps.append(gap)
        print(
            row(
                name,
                s.num_clusters,
                s.num_sensors,
                best,
                f"{res.tour_length:.0f}",
                f"{gap:.2f}",
                f"{wall:.1f}",
                f"{cpu:.1f}",
            ),
            flush=True,
        )
    print()
    print(f"{algo}: median gap {statistics.median(gaps):.2f} % (max {max(gaps):.2f} %) over {len(gaps)}")
    return gaps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", choices=sorted(ALGORITHMS), default="gf-attention")
    ap.add_argument(
        "--instances", nargs="+", choices=sorted(BEST_KNOWN), default=sorted(BEST_KNOWN), metavar="NAME"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--epochs", type=int, default=None, help="NOP epoch budget (RL algorithms)")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per instance (solve's limit)")
    args = ap.parse_args()
    torch_threads(1)
    run(args.instances, args.algo, args.seed, args.epochs, args.time_limit)


if __name__ == "__main__":
    main()
