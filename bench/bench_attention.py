"""The attention NOP against its targets: zero-shot, the learners alone, the default game, scale.

    python bench/bench_attention.py --part zero-shot   # --algo attention on the report sets (fast)
    python bench/bench_attention.py --part learners    # gf-attention --no-local-search, every report set
    python bench/bench_attention.py --part default     # gf-attention with local search: paper scale
    python bench/bench_attention.py --part scale       # gf-attention with local search at 50 and 100 clusters
                                                       # (one flight, unlimited battery: as the reference)

Report sets (never used to choose a setting): paper seeds 0-4 (the paper's generator), the shared GTSPLIB
instances of 76-200 nodes (gap to the proven optimum), and WSN-like instances of 20-50 clusters from
``bench_core.wsn_instance`` (seeds 0-1, its own generator, gap to the reference). The pretraining's validation
set (``core.training.pretrain``, seed 20261215, K in 10-100, sinks fixed) is the one the weights were
chosen on.

The games play the paper's one-flight objective (eq 1, ``battery_sorties=False``) because the references are
single tours: from about 16 km on a route needs more than one battery of the default UAV, and the game would
then minimise the multi-sortie energy (Model notes 18-19), not the tour the gap is measured on. At paper
scale (one sortie) both objectives are the same.

Every figure is measured here with one torch thread. ``cpu s`` is the process time of the solve, which on
this shared machine is the fairer speed figure (``wall s`` counts the other jobs' time slices too).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import INSTANCES, row, wsn_instance  # noqa: E402

from core.algorithms import algorithm  # noqa: E402
from core.model.gtsplib import KNOWN_OPTIMA, read_gtsp  # noqa: E402
from core.model.scenario import paper_scenario  # noqa: E402
from core.routing.reference import solve_reference  # noqa: E402
from core.solve import solve, torch_threads  # noqa: E402

GF_ATTENTION = algorithm("gf-attention")


def gtsplib(lo: int = 76, hi: int = 200):
    out = []
    for path in sorted(INSTANCES.glob("*.gtsp")):
        s = read_gtsp(path)
        if lo <= s.num_sensors <= hi and s.name in KNOWN_OPTIMA:
            out.append((s, float(KNOWN_OPTIMA[s.name])))
    return sorted(out, key=lambda t: t[0].num_sensors)


REF_CACHE: dict[str, float] = {}
CACHE_PATH: Path | None = None


def reference_length(s, seed: int, ref_time: float) -> float:
    """The reference's tour length, cached in ``--ref-cache`` (JSON) across parts."""
    import json

    key = f"{s.name}|{seed}|{ref_time}"
    if key not in REF_CACHE:
        REF_CACHE[key] = solve_reference(s, time_limit_s=ref_time, seed=seed).tour_length
        if CACHE_PATH is not None:
            CACHE_PATH.write_text(json.dumps(REF_CACHE, indent=1))
    return REF_CACHE[key]


def report_sets(which: str, ref_time: float, seeds: int):
    """(set name, scenario, seed, best known length) for the chosen sets."""
    if which in ("paper", "all"):
        for seed in range(seeds):
            s = paper_scenario(seed)
            yield "paper", s, seed, reference_length(s, seed, ref_time)
    if which in ("gtsplib", "all"):
        for s, opt in gtsplib():
            yield "gtsplib", s, 0, opt
    if which in ("unseen", "all"):
        for seed in range(2):
            for k, mixed in ((20, False), (30, True), (40, False), (50, True)):
                s = wsn_instance(seed, k, mixed)
                yield "unseen", s, seed, reference_length(s, seed, ref_time)
    if which == "scale":
        for k in (50, 100):
            s = wsn_instance(0, k, False)
            yield f"{k} clusters", s, 0, reference_length(s, 0, ref_time)


def run(algo: str, which: str, ref_time: float, seeds: int, game) -> None:
    print(row("set", "instance", "K", "seed", algo, "best known", "gap %", "wall s", "cpu s"))
    print(row(*["---"] * 9))
    gaps: dict[str, list[float]] = {}
    times: dict[str, list[float]] = {}
    for name, s, seed, best in report_sets(which, ref_time, seeds):
        c0, t0 = time.process_time(), time.perf_counter()
        res = solve(s, algo, seed, game=game)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        gap = 100.0 * (res.tour_length / best - 1.0)
        gaps.setdefault(name, []).append(gap)
        times.setdefault(name, []).append(cpu)
        print(
            row(
                name,
                s.name,
                s.num_clusters,
                seed,
                f"{res.tour_length:.1f}",
                f"{best:.1f}",
                f"{gap:.2f}",
                f"{wall:.2f}",
                f"{cpu:.2f}",
            ),
            flush=True,
        )
    print()
    for name in gaps:
        print(
            f"{name}: median gap {statistics.median(gaps[name]):.2f} % (max {max(gaps[name]):.2f} %) over "
            f"{len(gaps[name])}, median cpu {statistics.median(times[name]):.2f} s, "
            f"max {max(times[name]):.2f} s"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("zero-shot", "learners", "default", "scale"), default="zero-shot")
    ap.add_argument("--set", choices=("paper", "gtsplib", "unseen", "all"), default="all")
    ap.add_argument("--seeds", type=int, default=5, help="paper-scale seeds (default 5)")
    ap.add_argument("--ref-time", type=float, default=10.0, help="PyVRP seconds per reference (default 10)")
    ap.add_argument("--ref-cache", type=Path, default=None, help="JSON file caching the reference lengths")
    args = ap.parse_args()
    if args.ref_cache is not None:
        global CACHE_PATH
        import json

        CACHE_PATH = args.ref_cache
        if CACHE_PATH.exists():
            REF_CACHE.update(json.loads(CACHE_PATH.read_text()))
    torch_threads(1)
    one_flight = dict(battery_sorties=False)  # the references are single tours (see the docstring)
    if args.part == "zero-shot":
        run("attention", args.set, args.ref_time, args.seeds, None)
    elif args.part == "learners":
        game = GF_ATTENTION.game_params(local_search=False, **one_flight)
        run("gf-attention", args.set, args.ref_time, args.seeds, game)
    elif args.part == "default":
        run("gf-attention", "paper", args.ref_time, args.seeds, GF_ATTENTION.game_params(**one_flight))
    else:
        run("gf-attention", "scale", args.ref_time, args.seeds, GF_ATTENTION.game_params(**one_flight))


if __name__ == "__main__":
    main()
