"""``python -m core pretrain --clusters 10-100 --minutes M --out FILE``: pretrain the attention NOP.

Under ``torchrun --nproc-per-node N -m core pretrain ...`` every process runs this module: it joins the
process group (``core.training.distributed``), rank 0 judges the files (``--out``, ``--resume``,
``--init``) and every rank stops with its one line when it refuses them; rank 0 alone shows progress.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from core.cli.args import CliError, positive_float, positive_int


def cluster_range(text: str) -> tuple[int, int]:
    """argparse type: 'MIN-MAX' (or one number) with 2 <= MIN <= MAX <= 500."""
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) <= 2 else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or not (2 <= lo <= hi <= 500):
        raise argparse.ArgumentTypeError(f"expected MIN-MAX with 2 <= MIN <= MAX <= 500, got {text!r}")
    return lo, hi


def _curriculum(text: str) -> tuple[int, int]:
    """argparse type: 'K0:STEPS' with K0 >= 2 and STEPS >= 1."""
    try:
        k0, steps = (int(v) for v in text.split(":"))
    except ValueError:
        k0 = steps = 0
    if k0 < 2 or steps < 1:
        raise argparse.ArgumentTypeError(f"expected K0:STEPS with K0 >= 2 and STEPS >= 1, got {text!r}")
    return k0, steps


def _aspect(text: str) -> float:
    """argparse type: a depth/width ratio in (0, 1]."""
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (0 < v <= 1):
        raise argparse.ArgumentTypeError(f"expected a ratio in (0, 1], got {text!r}")
    return v


def _k_list(text: str) -> tuple[int, ...]:
    """argparse type: comma-separated K values, each 2-500."""
    try:
        ks = tuple(int(v) for v in text.split(","))
    except ValueError:
        ks = ()
    if not ks or not all(2 <= k <= 500 for k in ks):
        raise argparse.ArgumentTypeError(f"expected K values 2-500 separated by commas, got {text!r}")
    return ks


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pretrain",
        help="pretrain the attention NOP on generated WSN instances",
        description="Train the attention NOP (POMO REINFORCE) on instances from the scenario generator, "
        "validate it against the reference every few minutes and checkpoint so a killed run resumes. "
        "Writes FILE (best weights), FILE.ckpt (resumable state) and FILE.valid.npz (validation set).",
    )
    p.add_argument("--clusters", type=cluster_range, default=(10, 100), metavar="MIN-MAX", help="K range")
    p.add_argument(
        "--minutes", type=positive_float, required=True, metavar="M", help="training minutes in all"
    )
    p.add_argument("--out", required=True, metavar="FILE", help="weights file to write")
    p.add_argument("--resume", action="store_true", help="continue from FILE.ckpt")
    p.add_argument(
        "--init",
        metavar="WEIGHTS",
        help="start a new run from this weights file (e.g. the shipped assets/attention_nop.pt): its "
        "model, minutes and step carry on, Adam starts afresh; use a --seed the earlier run did not use",
    )
    p.add_argument(
        "--lr",
        type=positive_float,
        default=None,
        help="Adam learning rate (default 2e-4; with --resume: the checkpoint's, or this one from now on)",
    )
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument(
        "--validate-every",
        type=positive_float,
        default=3.0,
        metavar="MIN",
        help="training minutes between validations and checkpoints (default 3; a resumed run keeps the "
        "checkpoint's)",
    )
    p.add_argument(
        "--rollouts-cost",
        type=positive_int,
        default=25_600,
        metavar="C",
        help="batch size B and starts P of a step are set so that B x P x K is about C (default 25600); "
        "with several processes B is the global batch's, rounded up to a multiple of their number (a "
        "resumed run keeps the checkpoint's)",
    )
    p.add_argument(
        "--max-steps",
        type=positive_int,
        default=None,
        metavar="N",
        help="also stop at step N (in all), with a checkpoint",
    )
    p.add_argument(
        "--device",
        choices=("cpu", "cuda"),
        default="cpu",
        help="where to train (default cpu); under torchrun on cuda each process uses cuda:LOCAL_RANK",
    )
    p.add_argument(
        "--distance-bias",
        action="store_true",
        help="a new run's policy adds -alpha log2(N) x distance to its attention (ICAM; Model note 36); "
        "with --init the alphas start at 0, so it starts as the weights given",
    )
    p.add_argument(
        "--min-aspect",
        type=_aspect,
        default=0.2,
        metavar="R",
        help="instances' depth/width is log-uniform in [R, 1] (default 0.2; 0.01 reaches long strips)",
    )
    p.add_argument(
        "--curriculum",
        type=_curriculum,
        default=(0, 0),
        metavar="K0:STEPS",
        help="the largest K of a step rises from K0 to the range's MAX over the first STEPS steps",
    )
    p.add_argument(
        "--validation-clusters",
        type=_k_list,
        default=None,
        metavar="K,K,...",
        help="the validation set's K values (default 10,20,30,50,100; per K --validation-per-k instances)",
    )
    p.add_argument(
        "--validation-per-k", type=positive_int, default=8, metavar="N", help="validation instances per K"
    )
    p.add_argument(
        "--validation-starts",
        type=positive_int,
        default=None,
        metavar="P",
        help="first moves per symmetry of the validation's greedy tours (default: all)",
    )
    p.add_argument("--threads", type=positive_int, default=1, help="torch threads per process (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=_pretrain)


def _check_files(args: argparse.Namespace, out: Path) -> None:
    """The refusals that look at the files (rank 0's judgement under torchrun)."""
    ckpt = Path(f"{out}.ckpt")
    if args.init and not Path(args.init).is_file():
        raise CliError(f"--init: {args.init} does not exist")
    if args.resume and not ckpt.exists():
        raise CliError(f"--resume: {ckpt} does not exist")
    if not args.resume and ckpt.exists():
        raise CliError(f"{ckpt} exists: pass --resume to continue it, or choose another --out")
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)


def _pretrain(args: argparse.Namespace) -> int:
    import torch

    from core.training.distributed import Distributed
    from core.training.pretrain import PretrainConfig

    out = Path(args.out)
    if args.init and args.resume:
        raise CliError("--init starts a new run and --resume continues one: pass one of them")
    torch.set_num_threads(args.threads)
    config = PretrainConfig(
        min_clusters=args.clusters[0],
        max_clusters=args.clusters[1],
        learning_rate=2e-4 if args.lr is None else args.lr,
        seed=args.seed,
        validate_every_min=args.validate_every,
        checkpoint_every_min=args.validate_every,
        rollouts_cost=args.rollouts_cost,
        min_aspect=args.min_aspect,
        curriculum_from=args.curriculum[0],
        curriculum_steps=args.curriculum[1],
        validation_starts=args.validation_starts or 0,
    )
    dist = Distributed.from_environment(args.device)
    try:
        dist.from_main(lambda: _check_files(args, out), errors=(CliError, ValueError, OSError))
        state = _run(args, out, config, dist)
    except (CliError, ValueError, OSError) as e:
        if getattr(e, "relayed", False):
            return 2  # rank 0 prints the line
        raise
    finally:
        dist.close()
    if dist.is_main:
        ranks = f" on {dist.world_size} processes" if dist.world_size > 1 else ""
        print(
            f"{out}: {state.step} steps{ranks}, {state.minutes:.1f} min, "
            f"best validation gap {state.best_gap:.3f} %"
        )
    return 0


def _run(args: argparse.Namespace, out: Path, config, dist):
    from tqdm import tqdm

    from core.training.pretrain import pretrain

    quiet = args.quiet or not dist.is_main
    bar = []  # opened at the first step, so an input error prints no empty bar before its line

    def progress(state, info) -> None:
        if quiet:
            return
        if not bar:
            bar.append(tqdm(total=round(args.minutes * 60), unit="s", file=sys.stderr, dynamic_ncols=True))
        sec = min(round(state.minutes * 60), bar[0].total)
        bar[0].update(max(0, sec - bar[0].n))
        last = state.curve[-1]["gap"] if state.curve else float("nan")
        bar[0].set_postfix_str(f"step {state.step} K {info['k']} len {info['length']:.3f} val {last:.2f} %")

    def log(msg: str) -> None:
        (tqdm.write if bar else print)(msg, file=sys.stderr)

    launcher = f"torchrun (world size {dist.world_size})" if dist.world_size > 1 else "python"
    command = f"{launcher} -m core pretrain " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    try:
        return pretrain(
            out,
            args.minutes,
            config=None if args.resume else config,
            resume=args.resume,
            progress=progress,
            command=command,
            log=log,
            max_steps=args.max_steps,
            learning_rate=args.lr if args.resume else None,
            init=args.init,
            dist=dist,
            distance_bias=args.distance_bias,
            **({"valid_ks": args.validation_clusters} if args.validation_clusters else {}),
            valid_per_k=args.validation_per_k,
        )
    finally:
        if bar:
            bar[0].close()
