"""The learned planner at 100, 200 and 500 clusters against its targets: zero-shot, the learners alone, the
default game, and PyVRP given the default game's time.

    python bench/bench_large.py --part zero-shot --repeat 3      # --algo attention, K = 100 200 500 (fast)
    python bench/bench_large.py --part learners --clusters 100 200  # gf-attention --no-local-search
    python bench/bench_large.py --part default --clusters 100 200 --seeds 0 --same-time   # and PyVRP
    python bench/bench_large.py --part default --clusters 500 --seeds 0 --chp map        # over an hour

Report set (never used to choose a setting): ``bench_core.wsn_instance(seed, K, False)`` for seeds 0-1
(``--seeds``), strips of 7 km x 2 km scaled with K, 10 sensors per cluster, one flight
(``battery_sorties=False``: the references are single tours). The yardstick is the best tour known for each
instance: PyVRP with ``--ref-time`` seconds (default 60) and the descent of Model note 17, kept in
``--ref-cache`` (default bench/large_refs.json, the values the figures in bench/README.md were measured
against) with any shorter tour a run of this script finds (its length and who found it), so a gap can be
negative only against a value that was later beaten. Two runs at once must not share one cache file.

One torch thread. ``cpu s`` is the solve's process time, the median of ``--repeat`` solves; ``first cpu s``
is the first, which in a fresh process also loads the weights, as one ``python -m core solve`` does.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import row, wsn_instance  # noqa: E402

from core.algorithms import algorithm  # noqa: E402
from core.routing.reference import solve_reference  # noqa: E402
from core.solve import solve, torch_threads  # noqa: E402

PARTS = {
    "zero-shot": ("attention", {}),
    "learners": ("gf-attention", {"local_search": False}),
    "default": ("gf-attention", {}),
}


def reference(cache: dict, s, seed: int, ref_time: float) -> dict:
    """{"length", "by"}: the best tour known for ``s``; PyVRP for ``ref_time`` s when none is cached."""
    key = f"{s.name}|{seed}"
    if key not in cache:
        length = solve_reference(s, time_limit_s=ref_time, seed=seed).tour_length
        cache[key] = {"length": length, "by": f"PyVRP {ref_time:g} s + descent"}
    return cache[key]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=sorted(PARTS), default="zero-shot")
    ap.add_argument("--clusters", type=int, nargs="+", default=[100, 200, 500])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--ref-time", type=float, default=60.0, help="PyVRP seconds per reference (default 60)")
    ap.add_argument(
        "--ref-cache",
        type=Path,
        default=Path(__file__).with_name("large_refs.json"),
        help="JSON of the best known",
    )
    ap.add_argument("--same-time", action="store_true", help="also PyVRP given the solve's wall time")
    ap.add_argument("--chp", choices=("paper", "map"), default=None, help="gf-attention's CHP network")
    ap.add_argument("--repeat", type=int, default=1, help="solves per instance: cpu s is their median")
    args = ap.parse_args()
    cache = json.loads(args.ref_cache.read_text()) if args.ref_cache.exists() else {}
    torch_threads(1)
    algo, overrides = PARTS[args.part]
    if args.chp is not None:
        overrides = {**overrides, "chp_network": args.chp}
    game = algorithm(algo).game_params(battery_sorties=False, **overrides) if algo != "attention" else None
    label = algo + (" (learners alone)" if args.part == "learners" else "")
    head = ["K", "seed", label, "best known", "gap %"]
    head += ["wall s", "cpu s", "first cpu s"] + (["PyVRP same time", "its gap %"] if args.same_time else [])
    print(row(*head))
    print(row(*["---"] * len(head)))
    gaps: dict[int, list[float]] = {}
    for k in args.clusters:
        for seed in args.seeds:
            s = wsn_instance(seed, k, False)
            best = reference(cache, s, seed, args.ref_time)
            args.ref_cache.write_text(json.dumps(cache, indent=1))
            cpus = []
            for _ in range(args.repeat):  # the same route each time (seeded): only the time differs
                c0, t0 = time.process_time(), time.perf_counter()
                res = solve(s, algo, seed, game=game)
                cpus.append(time.process_time() - c0)
                wall = time.perf_counter() - t0
            cpu = statistics.median(cpus)
            extra = []
            if args.same_time:
                same = solve_reference(s, time_limit_s=wall, seed=seed).tour_length
                extra = [f"{same:.0f}", f"{100.0 * (same / best['length'] - 1.0):.2f}"]
                if same < best["length"]:
                    cache[f"{s.name}|{seed}"] = {"length": same, "by": f"PyVRP {wall:.0f} s + descent"}
            gap = 100.0 * (res.tour_length / best["length"] - 1.0)
            gaps.setdefault(k, []).append(gap)
            if res.tour_length < best["length"]:
                cache[f"{s.name}|{seed}"] = {"length": res.tour_length, "by": f"{algo} {args.part}"}
            args.ref_cache.write_text(json.dumps(cache, indent=1))
            cells = [k, seed, f"{res.tour_length:.0f}", f"{best['length']:.0f} ({best['by']})", f"{gap:.2f}"]
            print(row(*cells, f"{wall:.1f}", f"{cpu:.2f}", f"{cpus[0]:.2f}", *extra), flush=True)
    print()
    for k, g in gaps.items():
        print(f"K = {k}: median gap {statistics.median(g):.2f} % (max {max(g):.2f} %) over {len(g)}")


if __name__ == "__main__":
    main()
