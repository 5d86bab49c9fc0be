"""Pretraining speed: steps/s of the attention NOP's POMO step on 1 and 2 processes at a few K.

    python bench/bench_pretrain.py                  # K 10, 30, 100; 1 process (1 and 2 threads), 2 processes
    python bench/bench_pretrain.py --ks 20 --steps 8
    python bench/bench_pretrain.py --device cuda    # adds the CUDA rows (1 process, and one per GPU)

Each row is its own process (the 2-process rows a ``torchrun --standalone --nproc-per-node 2``), training a
fresh policy on K clusters exactly (``PretrainConfig(min_clusters=K, max_clusters=K)``, the default B x P x K
of 25,600) with the code of ``core.training.pretrain`` (``Trainer.step``: the global batch's random choices
drawn on every rank, each rank decoding its B / world rows, DDP averaging the gradients). Every row trains the
same global batches (B rounded up to even everywhere), so steps/s compare like with like. One warm-up step,
then ``--steps`` timed steps between barriers; ``rollouts/s`` counts each step's B x P; with ``--repeat R``
the rows' runs are interleaved R times and each figure is the median. A CPU process runs ``--threads`` torch
threads (default 1; the "1 process, 2 threads" row is one process using both cores the 2 processes use). The
benchmark prints figures; it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def worker(args: argparse.Namespace) -> None:
    """One rank of one row: time ``args.steps`` steps, rank 0 prints a JSON line."""
    import numpy as np
    import torch

    from core.agents.attention import AttentionPolicy
    from core.training.distributed import Distributed
    from core.training.pretrain import PretrainConfig, Trainer

    torch.set_num_threads(args.threads)
    dist = Distributed.from_environment(args.device)
    try:
        config = PretrainConfig(min_clusters=args.k, max_clusters=args.k, batch_multiple=2).for_ranks(
            dist.world_size
        )
        torch.manual_seed(0)
        policy = AttentionPolicy().to(dist.device)
        opt = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
        trainer = Trainer(
            policy, opt, np.random.default_rng(0), torch.Generator().manual_seed(0), config, dist
        )
        trainer.step()  # warm-up
        dist.barrier()
        if dist.device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        rollouts = 0
        for _ in range(args.steps):
            info = trainer.step()
            rollouts += info["batch"] * info["starts"]
        if dist.device.type == "cuda":
            torch.cuda.synchronize()
        dist.barrier()
        wall = time.perf_counter() - t0
        if dist.is_main:
            batch, starts = config.batch_shape(args.k)  # a cycle's steps (15 %) have one start fewer
            row = {
                "k": args.k,
                "device": args.device,
                "procs": dist.world_size,
                "threads": args.threads,
                "batch": batch,
                "starts": starts,
                "steps_per_s": args.steps / wall,
                "rollouts_per_s": rollouts / wall,
            }
            print("ROW " + json.dumps(row), flush=True)
    finally:
        dist.close()


def run_row(k: int, procs: int, threads: int, device: str, steps: int) -> dict:
    me = [str(Path(__file__).resolve()), "--worker", "--k", str(k), "--threads", str(threads)]
    me += ["--device", device, "--steps", str(steps)]
    if procs == 1:
        cmd = [sys.executable, *me]
    else:
        cmd = [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc-per-node",
            str(procs),
            *me,
        ]
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    for line in done.stdout.splitlines():
        if line.startswith("ROW "):
            return json.loads(line[4:])
    raise SystemExit(f"row K={k} procs={procs} failed:\n{done.stderr[-3000:]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ks", default="10,30,100", help="cluster counts (default 10,30,100)")
    ap.add_argument("--steps", type=int, default=4, help="timed steps per row (default 4)")
    ap.add_argument("--device", choices=("cpu", "cuda"), default="cpu", help="cuda adds the CUDA rows")
    ap.add_argument("--threads", type=int, default=1, help="torch threads per CPU process (default 1)")
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs of each row, interleaved; the median (default 1)"
    )
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--k", type=int, default=10, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args)
        return
    rows = [("cpu", 1, args.threads), ("cpu", 1, 2 * args.threads), ("cpu", 2, args.threads)]
    if args.device == "cuda":
        import torch

        gpus = torch.cuda.device_count()
        rows += [("cuda", 1, args.threads)] + ([("cuda", gpus, args.threads)] if gpus > 1 else [])
    print(
        f"python bench/bench_pretrain.py --ks {args.ks} --steps {args.steps} --repeat {args.repeat}", end=""
    )
    print(f" --device {args.device}")
    print("| K | B x P | device | processes | threads each | steps/s | rollouts/s | vs 1 process, 1 thread |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for k in (int(x) for x in args.ks.split(",")):
        # The rows' runs interleaved, --repeat times, and the median of each: a load that drifts over the
        # minutes (a shared machine) then falls on every row alike.
        runs = [
            [run_row(k, procs, threads, device, args.steps) for device, procs, threads in rows]
            for _ in range(args.repeat)
        ]
        base = None
        for i, (device, procs, threads) in enumerate(rows):
            r = dict(runs[0][i])
            for key in ("steps_per_s", "rollouts_per_s"):
                r[key] = statistics.median(run[i][key] for run in runs)
            base = base or r["steps_per_s"]
            cells = [k, f"{r['batch']} x {r['starts']}", device, procs, threads, f"{r['steps_per_s']:.3f}"]
            cells += [f"{r['rollouts_per_s']:,.0f}", f"{r['steps_per_s'] / base:.2f}x"]
            print("| " + " | ".join(str(c) for c in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
