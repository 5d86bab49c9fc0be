"""``python -m core resume RUN_DIR`` (continue a recorded run from its last checkpoint), ``python -m core
runs [ROOT]`` (list recent runs) and ``python -m core replay RUN_DIR --html FILE`` (the run's replay as one
self-contained HTML file)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import datetime
from pathlib import Path

from core.atomic import write_text_atomic
from core.cli.args import CliError, positive_float, positive_int
from core.cli.solve import ProgressBar
from core.results import RouteResult
from core.solve import torch_threads


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "resume",
        help="continue a recorded run from its last checkpoint",
        description="Continue a run recorded with `solve --run-dir` from its last checkpoint, "
        "to the end of its epoch budget, recording into the same folder.",
    )
    p.add_argument("run_dir", help="the run folder (e.g. runs/20250101-120000-gf-dueling-seed0)")
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop after S seconds (the run stays resumable)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=positive_int,
        default=None,
        metavar="N",
        help="epochs between checkpoints (default: the run's own)",
    )
    p.add_argument("--threads", type=positive_int, default=1, help="torch threads (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, help="result JSON path (default: print a summary only)")
    p.set_defaults(handler=_resume)

    r = sub.add_parser(
        "runs",
        help="list recent recorded runs",
        description="List the most recently modified run folders under ROOT.",
    )
    r.add_argument("root", nargs="?", default="runs", help="folder holding the run folders (default runs)")
    r.add_argument("--limit", type=positive_int, default=10, help="how many (default 10)")
    r.add_argument("--json", action="store_true", help="one JSON object per run instead of a table")
    r.set_defaults(handler=_list)

    h = sub.add_parser(
        "replay",
        help="write a recorded run's replay as one self-contained HTML file",
        description="Write a recorded run's game, epoch by epoch (the best route and its sinks, the "
        "central-node route for comparison, the energy in each frame's title), as one HTML file with "
        "plotly.js inline: it opens with no server and no network. At most 200 frames, evenly sampled.",
    )
    h.add_argument("run_dir", help="the run folder (e.g. runs/20250101-120000-gf-dueling-seed0)")
    h.add_argument("--html", required=True, metavar="FILE", help="the HTML file to write")
    h.add_argument(
        "--max-frames",
        type=positive_int,
        default=200,
        metavar="N",
        help="most frames, evenly sampled, first and last epoch included (default 200)",
    )
    h.add_argument(
        "--central-time-limit",
        type=positive_float,
        default=2.0,
        metavar="S",
        help="PyVRP search time of the central-node route drawn for comparison (default 2 s)",
    )
    h.set_defaults(handler=_replay)


def _resume(args: argparse.Namespace) -> int:
    from core.runs.resume import resume_run  # the game (and torch) only when a run resumes

    torch_threads(args.threads)
    game, recorder = resume_run(args.run_dir, checkpoint_every=args.checkpoint_every)
    start = game.epoch
    bar = None
    if not game.done and not args.quiet and sys.stderr.isatty():
        bar = ProgressBar(game.params.nop_epochs, f"{game.algo} (resumed)")
        game.subscribe(bar)
    try:
        with recorder:
            game.run(time_limit_s=args.time_limit)
    finally:
        if bar is not None:
            bar.close()
    result = RouteResult.from_game(game, instance=recorder.config.get("instance", ""))
    doc = result.with_run(run_dir=str(recorder.run_dir)).to_dict()
    if args.out:
        write_text_atomic(args.out, json.dumps(doc, indent=1))
    status = recorder.config["status"]
    print(
        f"{recorder.run_dir.name}: {status} after {game.epoch} epochs (resumed at {start}), "
        f"tour {doc['tour_length']:.6g}, energy {doc['energy_j']:,.0f} J"
        + (f" -> {args.out}" if args.out else "")
    )
    return 0


def _replay(args: argparse.Namespace) -> int:
    from core.runs.replay_html import game_from_run, sample_epochs, write_replay_html

    if args.max_frames < 2:
        raise CliError(f"--max-frames must be at least 2, got {args.max_frames}")
    out = Path(args.html)
    if out.is_dir():
        raise CliError(f"{out}: is a folder, not a file name")
    if not out.parent.exists():
        raise CliError(f"{out.parent}: no such folder for --html")
    game = game_from_run(args.run_dir, central_time_limit_s=args.central_time_limit)
    write_replay_html(out, game, max_frames=args.max_frames)
    frames = len(sample_epochs(game.routes[0].epoch, game.last_epoch, args.max_frames))
    print(
        f"{game.name}: {frames} frames (epochs {game.routes[0].epoch} to {game.last_epoch}), "
        f"{out.stat().st_size / 1e6:,.1f} MB -> {out}"
    )
    return 0


def _list(args: argparse.Namespace) -> int:
    from core.runs.catalogue import list_runs

    runs = list_runs(args.root, limit=args.limit)
    if args.json:
        for r in runs:
            print(
                json.dumps(
                    {
                        "path": str(r.path),
                        "name": r.name,
                        "instance": r.instance,
                        "algo": r.algo,
                        "seed": r.seed,
                        "status": r.status,
                        "epochs": r.epochs,
                        "checkpoint_epoch": r.checkpoint_epoch,
                        "resumable": r.resumable,
                        "best_energy_j": None if math.isnan(r.best_energy_j) else r.best_energy_j,
                        "created": r.created,
                        "modified": r.modified,
                    }
                )
            )
        return 0
    if not runs:
        print(f"no runs under {args.root}")
        return 0
    for r in runs:
        when = datetime.fromtimestamp(r.modified).strftime("%Y-%m-%d %H:%M")
        energy = "-" if math.isnan(r.best_energy_j) else f"{r.best_energy_j:,.0f} J"
        ckpt = "" if r.checkpoint_epoch is None else f", checkpoint {r.checkpoint_epoch}"
        print(f"{r.name}  {r.status:<11} {r.epochs:>6} epochs{ckpt}  best {energy}  {when}")
    return 0
