"""Does the game's own learning add? EAS fine-tuning against the policy's greedy multi-start, same sinks.

    python bench/bench_finetune.py                                   # K 20 50 100, seeds 0-4, 25 steps
    python bench/bench_finetune.py --clusters 100 200 --seeds 0 1 2 --steps 60 --weights other.pt

On ``bench_core.wsn_instance`` (never used to choose a setting) the sinks are fixed at the central nodes, so
only the NOP plays. Three tours through them:

- *greedy*: the pretrained policy's greedy tour over every first move and the 8 symmetries (what
  ``--algo attention`` starts from, and what the NOP's first phase is handed);
- *sampled*: the best of as many sampled tours as EAS draws, from the pretrained policy with no learning
  (the instance layer frozen at zero): what sampling alone finds;
- *EAS*: the game's NOP (``core.agents.attention_nop.AttentionNOP``, gf-attention's defaults) after
  ``--steps`` fine-tuning steps: the best tour it sampled, or its greedy tour at the end if shorter.

Prints a Markdown table of the gaps to the greedy tour, and how often EAS beats greedy and beats sampling.
Figures only; the learners' tests live in tests/agents/test_attention_nop.py.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402
from bench_core import row, wsn_instance  # noqa: E402

from core.agents.attention import points_for, policy_tour  # noqa: E402
from core.agents.attention_nop import AttentionNOP, pretrained_policy  # noqa: E402
from core.agents.schedule import AnnealedEpsilon  # noqa: E402
from core.algorithms import algorithm  # noqa: E402


def fine_tune(scenario, heads, steps: int, seed: int, learn: bool, policy) -> tuple[float, int]:
    """(best length, tours drawn) of the NOP's ``steps`` steps; ``learn=False`` freezes the instance layer."""
    spec = algorithm("gf-attention")
    params = spec.nop_defaults()
    game = spec.game_params()
    eps = AnnealedEpsilon(params.epsilon_start, params.epsilon_growth, game.rounds)
    nop = AttentionNOP(scenario, params, eps, np.random.default_rng(seed), policy=policy, seed=seed)
    if not learn:
        for p in nop.adapter.parameters():
            p.requires_grad_(False)
    nop.begin_phase(heads)
    drawn, best = 0, np.inf
    for _ in range(steps):
        orders = nop.run_episodes(None, train=True)
        drawn += len(orders)
        best = min(best, min(scenario.tour_length(heads, o) for o in orders))
    return min(best, scenario.tour_length(heads, nop.greedy_order())), drawn


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clusters", type=int, nargs="+", default=[20, 50, 100])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument(
        "--steps",
        type=int,
        default=25,
        help="EAS steps per instance (default 25: a game's 4000 NOP epochs at 160 tours a step)",
    )
    ap.add_argument("--weights", default=None, help="policy weights (default: the shipped ones)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    policy = pretrained_policy(args.weights)
    print(f"EAS {args.steps} steps vs greedy multi-start x 8 symmetries, central sinks fixed\n")
    print(row("K", "seed", "greedy m", "sampled %", "EAS %", "EAS s"))
    print(row(*["---"] * 6))
    beats_greedy = beats_sampling = total = 0
    gains = []
    for k in args.clusters:
        for seed in args.seeds:
            s = wsn_instance(seed, k, False)
            heads = s.central_nodes.copy()
            greedy = policy_tour(policy, points_for(s, heads))[1]
            sampled, _ = fine_tune(s, heads, args.steps, seed, False, policy)
            t0 = time.process_time()
            eas, _ = fine_tune(s, heads, args.steps, seed, True, policy)
            cpu = time.process_time() - t0
            gap = lambda x: 100 * (x - greedy) / greedy  # noqa: E731
            print(
                row(k, seed, f"{greedy:,.0f}", f"{gap(sampled):+.2f}", f"{gap(eas):+.2f}", f"{cpu:.1f}"),
                flush=True,
            )
            total += 1
            beats_greedy += eas < greedy * (1 - 1e-9)
            beats_sampling += eas < sampled * (1 - 1e-9)
            gains.append(gap(eas))
    print(
        f"\nEAS beats the greedy multi-start on {beats_greedy} of {total} instances and sampling without "
        f"learning on {beats_sampling} of {total}; median EAS gap to greedy {statistics.median(gains):+.2f} %"
    )


if __name__ == "__main__":
    main()
