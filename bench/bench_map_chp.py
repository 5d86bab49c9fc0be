"""gf-attention with the paper's CHP against the CHP that sees the map (Model note 35), at scale.

    python bench/bench_map_chp.py                          # K = 100, 200 and 500, 60 s of play each
    python bench/bench_map_chp.py --clusters 100 --seconds 30

On ``bench_core.wsn_instance(seed, K, False)`` (K clusters of 10 sensors over 7 km x 2 km scaled with K), one
flight (``battery_sorties=False``, as ``bench_attention.py``: from about 16 km a route needs more than one
battery). For each CHP: the time to build the game, the epochs played in a fixed wall budget and their rate,
and the final energy. The paper's CHP is skipped where its first layers (K x n_max (K + 1) x hidden weights,
one per chooser) exceed ``--max-paper-weights`` (at K = 500 about 160 M: it is not even built in 5
CPU-minutes and needs about 5 GB). One torch thread; ``cpu s`` is the process time, the fairer speed figure
on a shared machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import row, wsn_instance  # noqa: E402

from core.algorithms import algorithm  # noqa: E402
from core.game.game import StackelbergGame  # noqa: E402
from core.solve import torch_threads  # noqa: E402

GF_ATTENTION = algorithm("gf-attention")


def paper_weights(scenario, hidden: int) -> int:
    """The paper CHP's first-layer weights: K choosers of n_max (K + 1) inputs x ``hidden``."""
    k, n_max = scenario.num_clusters, int(scenario.cluster_sizes.max())
    return k * n_max * (k + 1) * hidden


def play(scenario, chp: str, seed: int, seconds: float) -> list:
    """One game for ``seconds`` of play: its table row."""
    game_params = GF_ATTENTION.game_params(battery_sorties=False, chp_network=chp)
    t0, c0 = time.perf_counter(), time.process_time()
    game = StackelbergGame(scenario, "gf-attention", seed, game=game_params)
    build_s = time.perf_counter() - t0
    t1, c1 = time.perf_counter(), time.process_time()
    result = game.run(time_limit_s=seconds)
    wall, cpu = time.perf_counter() - t1, time.process_time() - c1
    size = sum(p.numel() for p in game.chp.online.parameters())
    return [
        scenario.num_clusters,
        chp,
        f"{size:,}",
        f"{build_s:.1f}",
        f"{time.process_time() - c0 - cpu:.1f}",
        result.epochs,
        result.chp_epochs,
        game.chp.learn_steps,
        f"{result.epochs / wall:.1f}",
        f"{cpu:.0f}",
        f"{result.energy_j:,.0f}",
        "done" if game.done else "budget",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clusters", type=int, nargs="+", default=[100, 200, 500], help="K values")
    ap.add_argument("--seed", type=int, default=0, help="instance and game seed")
    ap.add_argument("--seconds", type=float, default=60.0, help="wall budget of each game's play")
    ap.add_argument(
        "--max-paper-weights",
        type=float,
        default=30e6,
        help="skip the paper CHP where its first layers would hold more weights (default 30 M)",
    )
    args = ap.parse_args()
    torch_threads(1)
    header = (
        "K",
        "CHP",
        "CHP weights",
        "build s",
        "build cpu s",
        "epochs",
        "CHP epochs",
        "CHP learn steps",
        "epochs/s",
        "cpu s",
        "energy J",
        "ended",
    )
    print(row(*header))
    print(row(*["---"] * len(header)))
    hidden = GF_ATTENTION.game_chp().hidden
    for k in args.clusters:
        scenario = wsn_instance(args.seed, k, False)
        for chp in ("paper", "map"):
            if chp == "paper" and paper_weights(scenario, hidden) > args.max_paper_weights:
                weights = paper_weights(scenario, hidden)
                print(row(k, chp, f"{weights:,} (skipped: over --max-paper-weights)", *["-"] * 9), flush=True)
                continue
            print(row(*play(scenario, chp, args.seed, args.seconds)), flush=True)


if __name__ == "__main__":
    main()
