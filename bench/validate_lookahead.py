"""Validation runs of the learners' look-ahead (Model note 29), on sets never reported.

    python bench/validate_lookahead.py --set paper               # paper generator seeds 100-109
    python bench/validate_lookahead.py --set gtsplib-like        # 6 random instances, GTSPLIB's clustering
    python bench/validate_lookahead.py --set wsn                 # wsn_instance seeds 5-6, 30 (mixed) / 50
    python bench/validate_lookahead.py --set paper --steps 0     # without the look-ahead
    python bench/validate_lookahead.py --set wsn --choices 4 --cap 50   # alternatives of note 29

Each run is gf-attention --no-local-search (the learners alone) with the given look-ahead settings.

The GTSPLIB-like instances are uniform random integer points cut into ceil(n/5) sets by the procedure of the
shared instances' README (first centre: the node farthest from node 1; each further centre: the node farthest
from the chosen ones; every node joins its nearest centre), EUC_2D distances; their reference is PyVRP's
10 s route (``solve_reference``), as for the paper and WSN sets. One torch thread; ``cpu s`` is the solve's
process time. The games play the paper's one-flight objective, as ``bench_attention.py`` does.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_attention  # noqa: E402
from bench_core import row, wsn_instance  # noqa: E402

from core.algorithms import algorithm  # noqa: E402
from core.game import lookahead as lookahead_module  # noqa: E402
from core.model.gtsplib import read_gtsp  # noqa: E402
from core.model.scenario import paper_scenario  # noqa: E402
from core.solve import solve, torch_threads  # noqa: E402

GTSPLIB_LIKE = ((80, 100, 1), (100, 100, 2), (100, 4000, 3), (120, 4000, 4), (150, 100, 5), (150, 4000, 6))
"""(nodes, coordinate range, seed) of the GTSPLIB-like validation instances."""


def gtsplib_like(nodes: int, side: int, seed: int, folder: Path):
    """A random instance clustered as GTSPLIB's are (written as a .gtsp file and read back)."""
    rng = np.random.default_rng(1000 + seed)
    xy = rng.integers(0, side, size=(nodes, 2))
    sets = math.ceil(nodes / 5)
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    centres = [int(np.argmax(d[0]))]
    while len(centres) < sets:
        centres.append(int(np.argmax(d[:, centres].min(1))))
    member_of = np.argmin(d[:, centres], axis=1)
    name = f"v{sets}r{nodes}s{seed}"
    lines = [f"NAME : {name}", "TYPE : GTSP", f"DIMENSION : {nodes}", f"GTSP_SETS : {sets}"]
    lines += ["EDGE_WEIGHT_TYPE : EUC_2D", "NODE_COORD_SECTION"]
    lines += [f"{i + 1} {x} {y}" for i, (x, y) in enumerate(xy)]
    lines.append("GTSP_SET_SECTION")
    for c in range(sets):
        lines.append(f"{c + 1} " + " ".join(str(i + 1) for i in np.flatnonzero(member_of == c)) + " -1")
    path = folder / f"{name}.gtsp"
    path.write_text("\n".join([*lines, "EOF"]) + "\n")
    return read_gtsp(path)


def instances(which: str, folder: Path):
    """(scenario, seed) of the chosen validation set."""
    if which == "paper":
        return [(paper_scenario(seed), seed) for seed in range(100, 110)]
    if which == "gtsplib-like":
        return [(gtsplib_like(n, side, seed, folder), 0) for n, side, seed in GTSPLIB_LIKE]
    return [(wsn_instance(seed, k, mixed), seed) for seed in (5, 6) for k, mixed in ((30, True), (50, False))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=("paper", "gtsplib-like", "wsn"), default="paper")
    ap.add_argument("--steps", type=int, default=None, help="look-ahead steps (default: gf-attention's, 4)")
    ap.add_argument(
        "--choices", type=int, default=lookahead_module.REPLY_CHOICES, help="proposals per chooser"
    )
    ap.add_argument("--cap", type=int, default=None, help="CHP phase cap (default: gf-attention's, 100)")
    ap.add_argument("--ref-cache", type=Path, default=None, help="JSON file caching the reference lengths")
    args = ap.parse_args()
    torch_threads(1)
    lookahead_module.REPLY_CHOICES = args.choices
    changes = dict(battery_sorties=False, local_search=False)
    if args.steps is not None:
        changes["reply_lookahead"] = args.steps
    if args.cap is not None:
        changes["chp_max_epochs"] = args.cap
    params = algorithm("gf-attention").game_params(**changes)
    if args.ref_cache is not None:  # the references are cached as bench_attention.py caches them
        bench_attention.CACHE_PATH = args.ref_cache
        if args.ref_cache.exists():
            bench_attention.REF_CACHE.update(json.loads(args.ref_cache.read_text()))
    print(
        f"learners alone, look-ahead {params.reply_lookahead} steps x {args.choices} choices, "
        f"CHP cap {params.chp_max_epochs}, set {args.set}"
    )
    print(row("instance", "K", "seed", "gf-attention", "reference", "gap %", "cpu s"))
    print(row(*["---"] * 7))
    gaps = []
    with tempfile.TemporaryDirectory() as tmp:
        for s, seed in instances(args.set, Path(tmp)):
            reference = bench_attention.reference_length(s, seed, 10.0)
            t = time.process_time()
            res = solve(s, "gf-attention", seed, game=params)
            cpu = time.process_time() - t
            gaps.append(100 * (res.tour_length / reference - 1))
            length, ref = f"{res.tour_length:.1f}", f"{reference:.1f}"
            print(row(s.name, s.num_clusters, seed, length, ref, f"{gaps[-1]:.2f}", f"{cpu:.1f}"), flush=True)
    median, mean = statistics.median(gaps), statistics.mean(gaps)
    print(f"\nmedian gap {median:.2f} %, mean {mean:.2f} % over {len(gaps)}")


if __name__ == "__main__":
    main()
