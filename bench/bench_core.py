"""Core benchmark: speed, memory and route quality of the game with Table 1's budget.

    python bench/bench_core.py --part paper     # 5 paper-scale seeds: wall, steps/s, peak RSS, gap, baseline
    python bench/bench_core.py --part gtsplib   # shared GTSPLIB instances of 76-200 nodes: gap to the optimum
    python bench/bench_core.py --part unseen    # new WSN-like instances (20-30 clusters, equal / mixed sizes)
    python bench/bench_core.py --part reward --seeds 3   # NOP reward: eq (12) vs negative distance
    add --paper-method to any part: the paper's learners alone (no local search, stop at the first
    equilibrium)

Every run uses the default settings (no per-instance tuning), one torch thread, runs one after another.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.model.gtsplib import KNOWN_OPTIMA, read_gtsp  # noqa: E402
from core.model.params import GameParams  # noqa: E402
from core.model.scenario import Scenario, paper_scenario  # noqa: E402
from core.routing.reference import solve_reference  # noqa: E402
from core.solve import solve, torch_threads  # noqa: E402

INSTANCES = Path(__file__).resolve().parents[2] / "shared" / "instances"
GAME = GameParams()  # set from --paper-method


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def wsn_instance(seed: int, clusters: int, mixed: bool) -> Scenario:
    """A WSN-like instance the method was never tuned on: 7 km x 2 km scaled with K, sizes equal or 4-16."""
    rng = np.random.default_rng(10_000 + seed)
    sizes = rng.integers(4, 17, size=clusters) if mixed else np.full(clusters, 10)
    width, depth, spread = 7000.0 * clusters / 20, 2000.0, rng.uniform(100, 300)
    centres = np.column_stack(
        [rng.uniform(spread, width - spread, clusters), rng.uniform(spread, depth - spread, clusters)]
    )
    cluster = np.repeat(np.arange(clusters), sizes)
    pos = centres[cluster] + rng.normal(0, spread, size=(len(cluster), 2))
    return Scenario(
        positions=pos,
        cluster=cluster,
        node_ids=np.arange(len(cluster)),
        cluster_ids=np.arange(clusters),
        base_station=np.array([0.0, depth / 2]),
        flight_height_m=100.0,
        name=f"wsn-{clusters}{'-mixed' if mixed else ''}-s{seed}",
    )


def row(*cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def part_paper(seeds: int, ref_time: float, algo: str) -> None:
    print(
        row(
            "seed",
            f"{algo} wall s",
            "steps/s",
            "epochs",
            "equilibrium",
            f"{algo} energy J",
            "reference J",
            "gap %",
            "Dueling (central) J",
            "G-F <= baseline",
        )
    )
    print(row(*["---"] * 10))
    gaps, walls, rates = [], [], []
    for seed in range(seeds):
        s = paper_scenario(seed)
        gf = solve(s, algo, seed, game=GAME).to_dict()
        base = solve(s, "dueling", seed, game=GAME).to_dict()
        ref_doc = solve(s, "reference", seed, time_limit_s=ref_time).to_dict()
        gap = (gf["tour_length"] / ref_doc["tour_length"] - 1) * 100
        rate = gf["env_steps"] / gf["train_wall_s"]
        gaps.append(gap)
        walls.append(gf["wall_s"])
        rates.append(rate)
        print(
            row(
                seed,
                f"{gf['wall_s']:.1f}",
                f"{rate:,.0f}",
                gf["epochs"],
                gf["equilibrium"],
                f"{gf['energy_j']:,.0f}",
                f"{ref_doc['energy_j']:,.0f}",
                f"{gap:.2f}",
                f"{base['energy_j']:,.0f}",
                gf["energy_j"] <= base["energy_j"],
            ),
            flush=True,
        )
    print(
        f"\nmedian over {seeds} seeds: wall {statistics.median(walls):.1f} s, "
        f"{statistics.median(rates):,.0f} env "
        f"steps/s, gap {statistics.median(gaps):.2f} %; peak RSS {peak_rss_mib():.0f} MiB"
    )


def part_gtsplib(ref_time: float, algo: str, lo: int, hi: int) -> None:
    print(
        row(
            "instance",
            "nodes",
            "sets",
            "optimum",
            algo,
            "gap %",
            "wall s",
            "PyVRP",
            "PyVRP gap %",
            "reference",
            "reference gap %",
        )
    )
    print(row(*["---"] * 11))
    gaps, ref_gaps = [], []
    for path in sorted(
        INSTANCES.glob("*.gtsp"), key=lambda p: int("".join(filter(str.isdigit, p.stem[2:])) or 0)
    ):
        s = read_gtsp(path)
        if not lo <= s.num_sensors <= hi:
            continue
        opt = KNOWN_OPTIMA[s.name]
        gf = solve(s, algo, 0, game=GAME).to_dict()
        ref = solve_reference(s, time_limit_s=ref_time, seed=0)
        gap = (gf["tour_length"] / opt - 1) * 100
        ref_gap = (ref.tour_length / opt - 1) * 100
        pyvrp_gap = (ref.pyvrp_tour_length / opt - 1) * 100
        gaps.append(gap)
        ref_gaps.append(ref_gap)
        print(
            row(
                s.name,
                s.num_sensors,
                s.num_clusters,
                opt,
                f"{gf['tour_length']:.0f}",
                f"{gap:.2f}",
                f"{gf['wall_s']:.1f}",
                f"{ref.pyvrp_tour_length:.0f}",
                f"{pyvrp_gap:.2f}",
                f"{ref.tour_length:.0f}",
                f"{ref_gap:.2f}",
            ),
            flush=True,
        )
    print(
        f"\nmedian gap {algo} {statistics.median(gaps):.2f} % (max {max(gaps):.2f}), reference "
        f"{statistics.median(ref_gaps):.2f} % (max {max(ref_gaps):.2f})"
    )


def part_unseen(ref_time: float, algo: str, seeds: int) -> None:
    print(row("instance", "clusters", "sensors", algo, "reference", "gap %", "wall s"))
    print(row(*["---"] * 7))
    gaps = []
    for seed in range(seeds):
        for clusters, mixed in ((20, False), (25, True), (30, False), (30, True)):
            s = wsn_instance(seed, clusters, mixed)
            gf = solve(s, algo, seed, game=GAME).to_dict()
            ref = solve_reference(s, time_limit_s=ref_time, seed=seed)
            gap = (gf["tour_length"] / ref.tour_length - 1) * 100
            gaps.append(gap)
            print(
                row(
                    s.name,
                    clusters,
                    s.num_sensors,
                    f"{gf['tour_length']:.0f}",
                    f"{ref.tour_length:.0f}",
                    f"{gap:.2f}",
                    f"{gf['wall_s']:.1f}",
                ),
                flush=True,
            )
    print(f"\nmedian gap {statistics.median(gaps):.2f} % over {len(gaps)} instances")


def part_reward(ref_time: float, algo: str, seeds: int) -> None:
    """The NOP reward: eq (12) P_flight / d against -d / mean leg, same seeds, same budget."""
    import dataclasses

    print(row("seed", "reward", "energy J", "gap %", "wall s"))
    print(row(*["---"] * 5))
    gaps: dict[str, list[float]] = {"negative_distance": [], "paper": []}
    for seed in range(seeds):
        s = paper_scenario(seed)
        ref = solve_reference(s, time_limit_s=ref_time, seed=seed)
        for reward in gaps:
            doc = solve(s, algo, seed, game=dataclasses.replace(GAME, nop_reward=reward)).to_dict()
            gap = (doc["tour_length"] / ref.tour_length - 1) * 100
            gaps[reward].append(gap)
            print(
                row(seed, reward, f"{doc['energy_j']:,.0f}", f"{gap:.2f}", f"{doc['wall_s']:.1f}"), flush=True
            )
    for reward, g in gaps.items():
        print(f"median gap with {reward}: {statistics.median(g):.2f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("paper", "gtsplib", "unseen", "reward"), default="paper")
    ap.add_argument("--algo", default="gf-dueling")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--ref-time", type=float, default=10.0, help="PyVRP search time per instance (s)")
    ap.add_argument(
        "--paper-method",
        action="store_true",
        help="the paper's learners alone (no local search, stop at the first equilibrium)",
    )
    ap.add_argument("--min-nodes", type=int, default=76)
    ap.add_argument("--max-nodes", type=int, default=200)
    args = ap.parse_args()
    global GAME
    GAME = GameParams.paper_method() if args.paper_method else GameParams()
    print(f"game: {'paper method' if args.paper_method else 'default (local search, play on)'}")
    torch_threads(1)
    t0 = time.perf_counter()
    if args.part == "paper":
        part_paper(args.seeds, args.ref_time, args.algo)
    elif args.part == "gtsplib":
        part_gtsplib(args.ref_time, args.algo, args.min_nodes, args.max_nodes)
    elif args.part == "reward":
        part_reward(args.ref_time, args.algo, args.seeds)
    else:
        part_unseen(args.ref_time, args.algo, args.seeds)
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
