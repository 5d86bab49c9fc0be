"""``python -m core experiment {table2,table3,scaling}``: run a protocol as resumable jobs, write its table.

    python -m core experiment table3 --seeds 3 --epochs 1000 --out results/table3_quick
    python -m core experiment table2                      # the paper's protocol: 5 seeds, 4000 epochs
    python -m core experiment scaling --clusters 10,20 --epochs 500
    python -m core experiment table2 --ray auto           # the same jobs as Ray tasks on a cluster

``--out`` gets ``jobs/<key>.json`` (one per finished job), ``<name>.md`` / ``<name>.csv`` (the table),
``<name>_runs.csv`` (every run) and ``<name>.html`` (the curves or the scaling chart). Rerunning with the
same ``--out`` skips the finished jobs. Progress goes to stderr, the table to stdout.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import shlex
import sys
from pathlib import Path

from core.atomic import write_text_atomic
from core.cli.args import CliError, positive_float, positive_int
from core.experiments import figures, tables
from core.experiments.protocol import (
    SCALING_ALGORITHMS,
    SCALING_CLUSTERS,
    TABLES,
    JobSpec,
    scaling_jobs,
    table_jobs,
)
from core.experiments.runner import SweepResult, check_ray_address, default_workers, run_sweep
from core.model.params import GameParams

EXPERIMENTS = ("table2", "table3", "scaling")
DEFAULT_SEEDS = {"table2": 5, "table3": 5, "scaling": 3}


def _cluster_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers like 10,20,50, got {text!r}"
        ) from None
    if not values or any(v < 2 for v in values):
        raise argparse.ArgumentTypeError(f"every cluster count must be >= 2, got {text!r}")
    return tuple(dict.fromkeys(values))


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``experiment`` sub-command."""
    p = subparsers.add_parser(
        "experiment",
        help="run Table 2 / Table 3 / the scaling study as resumable jobs",
        description="Run one of the paper's experiments (or the scaling study) as independent, resumable "
        "jobs and write its table (Markdown, CSV) and figure (plotly HTML) into --out.",
    )
    p.add_argument(
        "name",
        choices=EXPERIMENTS,
        help="table2: G-F DQN vs DQN; table3: G-F Dueling vs Dueling (both at Table 1's three NOP "
        "learning rates); scaling: K = 10..100 clusters, G-F Dueling vs Dueling",
    )
    p.add_argument(
        "--seeds",
        type=positive_int,
        default=None,
        metavar="N",
        help="seeds 0..N-1, each its own generated scenario (default 5; scaling 3)",
    )
    p.add_argument(
        "--epochs",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"NOP epoch budget of every run (default Table 1's {GameParams().nop_epochs})",
    )
    p.add_argument("--out", type=Path, default=None, help="output folder (default results/<name>)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"local worker processes (default os.cpu_count() = {default_workers()}; 1 = sequential)",
    )
    where.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run the jobs as Ray tasks on the cluster at ADDRESS ('auto' = the one this machine "
        "belongs to, 'local' = start a private one here); needs the 'ray' extra, and this "
        "package installed on the cluster's nodes",
    )
    p.add_argument(
        "--ref-time-limit",
        type=positive_float,
        default=10.0,
        metavar="S",
        help="PyVRP search time of each reference (s, default 10)",
    )
    p.add_argument(
        "--clusters",
        type=_cluster_list,
        default=None,
        metavar="K,K,...",
        help=f"scaling only: cluster counts (default {','.join(map(str, SCALING_CLUSTERS))})",
    )
    p.add_argument(
        "--local-search",
        action="store_true",
        help="play the default game (local search, play on after an equilibrium) instead of the "
        "paper's method alone, which the paper's tables measure (Model notes 15-16)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(handler=run_experiment)


def build_jobs(args: argparse.Namespace) -> list[JobSpec]:
    seeds = args.seeds or DEFAULT_SEEDS[args.name]
    game = GameParams() if getattr(args, "local_search", False) else None
    if args.name == "scaling":
        return scaling_jobs(
            args.clusters or SCALING_CLUSTERS,
            seeds,
            epochs=args.epochs,
            ref_time_limit_s=args.ref_time_limit,
            game=game,
        )
    if args.clusters is not None:
        raise CliError("--clusters applies to the scaling experiment only")
    return table_jobs(
        TABLES[args.name], seeds, epochs=args.epochs, ref_time_limit_s=args.ref_time_limit, game=game
    )


def run_experiment(args: argparse.Namespace) -> int:
    jobs = build_jobs(args)
    if args.ray is not None:
        if importlib.util.find_spec("ray") is None:
            raise CliError("--ray needs Ray: pip install 'uav-wsn-game[ray]'")
        check_ray_address(args.ray)
    out = args.out or Path("results") / args.name
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m core " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else ""
    write_text_atomic(
        out / "protocol.json",
        json.dumps(
            {
                "experiment": args.name,
                "command": command,
                "jobs": [{"key": j.key, "spec": j.to_dict()} for j in jobs],
            },
            indent=1,
        ),
    )
    sweep = run_sweep(jobs, out, workers=args.workers, ray_address=args.ray, progress=not args.quiet)
    results = [sweep.results[j.key] for j in jobs if j.key in sweep.results]
    markdown = write_outputs(args.name, jobs, results, out, note=_note(args, jobs, sweep, command))
    print(markdown)
    print(
        f"wrote {out / (args.name + '.md')}, .csv, _runs.csv and .html ({len(sweep.ran)} jobs run, "
        f"{len(sweep.skipped)} reused, {sweep.wall_s:.0f} s)",
        file=sys.stderr,
    )
    if sweep.failed:
        print(
            f"error: {len(sweep.failed)} of {len(jobs)} jobs failed (the table lacks them; rerun the same "
            f"command to retry): {sweep.failed[0]}",
            file=sys.stderr,
        )
        return 1
    return 0


def _note(args: argparse.Namespace, jobs: list[JobSpec], sweep: SweepResult, command: str) -> str:
    train = [j for j in jobs if j.kind == "train"]
    seeds = sorted({j.seed for j in train})
    epochs = train[0].epochs if train else 0
    where = f"Ray ({args.ray})" if args.ray else f"{args.workers or default_workers()} worker process(es)"
    return (
        f"{len(seeds)} seed(s) ({', '.join(map(str, seeds))}), NOP epoch budget {epochs} per run, PyVRP "
        f"{args.ref_time_limit:g} s per reference; {len(jobs)} jobs ({len(sweep.ran)} run now on {where} in "
        f"{sweep.wall_s:.0f} s, {len(sweep.skipped)} reused)."
        + (f" Command: `{command}`." if command else "")
    )


def write_outputs(name: str, jobs: list[JobSpec], results: list[dict], out: Path, note: str = "") -> str:
    """Write ``<name>.md``, ``.csv``, ``_runs.csv`` and ``.html`` into ``out``; return the Markdown."""
    runs, refs = tables.summarize(results)
    if name == "scaling":
        params = {j.instance.params.num_clusters: j.instance.params for j in jobs}
        rows = tables.scaling_rows(
            runs,
            refs,
            SCALING_ALGORITHMS,
            {k: p.width_m * p.depth_m / 1e6 for k, p in params.items()},
            {k: p.num_sensors for k, p in params.items()},
        )
        markdown = tables.scaling_markdown(rows, note=note)
        csv_text = tables.scaling_csv(rows)
        fig = figures.scaling_figure(rows)
    else:
        protocol = TABLES[name]
        rows = tables.comparison_rows(protocol, runs, refs)
        markdown = tables.comparison_markdown(protocol, rows, note=note)
        csv_text = tables.comparison_csv(protocol, rows)
        fig = figures.comparison_figure(protocol, results, refs)
    write_text_atomic(out / f"{name}.md", markdown)
    write_text_atomic(out / f"{name}.csv", csv_text)
    write_text_atomic(out / f"{name}_runs.csv", tables.runs_csv(runs, refs))
    figures.write_figure(fig, out / f"{name}.html")
    return markdown
