"""The CHP that sees the map, pretrained across instances with the NOP: does it start a new game better?

    python bench/bench_map_chp_pretrain.py                     # 6 training games at 50 clusters, then 100
    python bench/bench_map_chp_pretrain.py --mode default --train-clusters 100 --games 4

Its network is shared by all clusters and reads local, scale-free features (Model note 35), so the same
weights fit any instance. Training: one gf-attention game (``--chp map``) after another on
``bench_core.wsn_instance`` seeds 20, 21, ... (``--games``, ``--train-epochs`` NOP epochs each), each game's
CHP starting from the weights the last one ended with (its NOP, the pretrained attention policy with a fresh
instance layer, as always). Evaluation, on validation instances ``wsn_instance`` seeds 5-6 at
``--eval-clusters``: the same game (``--eval-epochs``) from a fresh map CHP and from the pretrained one.
``--mode learners`` plays without local search, where the CHP's sinks are the learners' own; one flight.
One torch thread; ``--out`` keeps the pretrained weights (a ``torch.save`` of the network's state dict).
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import row, wsn_instance  # noqa: E402

from core.algorithms import algorithm  # noqa: E402
from core.game.game import StackelbergGame  # noqa: E402
from core.solve import torch_threads  # noqa: E402

GF_ATTENTION = algorithm("gf-attention")


def game(s, seed: int, epochs: int, local_search: bool, weights: dict | None) -> StackelbergGame:
    """A gf-attention game with the map CHP, its networks set to ``weights`` when given."""
    params = GF_ATTENTION.game_params(
        battery_sorties=False, chp_network="map", local_search=local_search, nop_epochs=epochs
    )
    g = StackelbergGame(s, "gf-attention", seed, game=params)
    if weights is not None:
        g.chp.online.load_state_dict(weights)
        g.chp.target.load_state_dict(weights)
    return g


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("learners", "default"), default="learners")
    ap.add_argument("--train-clusters", type=int, default=50)
    ap.add_argument("--eval-clusters", type=int, default=100)
    ap.add_argument("--games", type=int, default=6, help="training games (default 6)")
    ap.add_argument("--train-epochs", type=int, default=1600)
    ap.add_argument("--eval-epochs", type=int, default=4000)
    ap.add_argument("--out", type=Path, default=None, help="save the pretrained weights here")
    args = ap.parse_args()
    torch_threads(1)
    local_search = args.mode == "default"
    weights = None
    c0 = time.process_time()
    for seed in range(20, 20 + args.games):
        s = wsn_instance(seed, args.train_clusters, False)
        g = game(s, seed, args.train_epochs, local_search, weights)
        result = g.run()
        weights = copy.deepcopy(g.chp.online.state_dict())
        print(
            f"training game {seed - 19}/{args.games} (seed {seed}, K = {args.train_clusters}): "
            f"{result.tour_length:,.0f} m, {g.chp.learn_steps} CHP learning steps, "
            f"{time.process_time() - c0:.0f} CPU s so far",
            flush=True,
        )
    if args.out is not None:
        torch.save(weights, args.out)
    print()
    print(row("seed", "K", "fresh map CHP m", "cpu s", "pretrained m", "cpu s", "pretrained vs fresh"))
    print(row(*["---"] * 7))
    for seed in (5, 6):
        s = wsn_instance(seed, args.eval_clusters, False)
        cells = []
        for start in (None, weights):
            c = time.process_time()
            length = game(s, 0, args.eval_epochs, local_search, start).run().tour_length
            cells.append((length, time.process_time() - c))
        (fresh, t_fresh), (pre, t_pre) = cells
        diff = f"{100.0 * (pre / fresh - 1.0):+.2f} %"
        cols = [f"{fresh:,.0f}", f"{t_fresh:.0f}", f"{pre:,.0f}", f"{t_pre:.0f}", diff]
        print(row(seed, args.eval_clusters, *cols))


if __name__ == "__main__":
    main()
