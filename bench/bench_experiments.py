"""Benchmark the experiment runner: the Table 2 protocol, sequential against the local process pool.

    python bench/bench_experiments.py                          # 5 seeds, 4000 epochs: the full protocol
    python bench/bench_experiments.py --epochs 50 --rounds 2   # a few minutes on 2 cores

Runs the same jobs (G-F DQN and DQN at the three learning rates, plus one reference job per seed) twice into
fresh folders: ``--workers 1`` (in this process) and a pool of ``--workers`` processes (default
os.cpu_count()). Prints total wall time, jobs per minute, the pool's speed-up and how many cores were busy
(CPU seconds
of this process and its workers / wall seconds), and checks that both runs gave the same results. Figures
only, no timed assertions. ``--epochs`` shortens every run's NOP budget and ``--rounds`` the game (the G-F
runs' cost is mostly the CHP phases, one per round); say which you used when you quote the figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

from core.experiments.protocol import TABLES, table_jobs
from core.experiments.runner import run_sweep
from core.model.params import GameParams


def _cpu_seconds(who: int) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def _comparable(result: dict) -> dict:
    out = {k: v for k, v in result.items() if k not in ("wall_s", "train_wall_s")}
    if "history" in out:
        out["history"] = {
            k: [None if isinstance(x, float) and math.isnan(x) else x for x in v]
            for k, v in out["history"].items()
            if k != "wall_s"
        }
    for part in ("reference", "central"):
        if part in out:
            out[part] = {k: v for k, v in out[part].items() if k not in ("wall_s", "iterations")}
    return out


def _job_wall(result: dict) -> float:
    if result.get("kind") == "reference":
        return result["reference"]["wall_s"] + result["central"]["wall_s"]
    return result["wall_s"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds (default 5, as the protocol)")
    parser.add_argument("--epochs", type=int, default=None, help="NOP epoch budget per run (default 4000)")
    parser.add_argument("--rounds", type=int, default=None, help="game rounds (default 5)")
    parser.add_argument(
        "--ref-time-limit", type=float, default=2.0, help="PyVRP time per reference (s, default 2)"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="pool size (default: cores)")
    parser.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="measure each runner this many times, alternating (a shared machine's load drifts)",
    )
    args = parser.parse_args(argv)

    game = GameParams() if args.rounds is None else dataclasses.replace(GameParams(), rounds=args.rounds)
    jobs = table_jobs(
        TABLES["table2"], args.seeds, epochs=args.epochs, game=game, ref_time_limit_s=args.ref_time_limit
    )
    epochs = jobs[0].epochs
    print(
        f"Table 2 protocol: {args.seeds} seeds x 3 learning rates x (G-F DQN, DQN) + {args.seeds} "
        "reference jobs "
        f"= {len(jobs)} jobs; {epochs} NOP epochs, {game.rounds} rounds per run, PyVRP "
        f"{args.ref_time_limit:g} s "
        f"per reference; {os.cpu_count()} cores\n",
        flush=True,
    )
    rows, results = [], {}
    runners = [("sequential", 1), (f"pool of {args.workers}", args.workers)]
    for label, workers in [
        r for i in range(args.repeats) for r in (runners if i % 2 == 0 else runners[::-1])
    ]:
        with tempfile.TemporaryDirectory(prefix="bench_experiments_") as out:
            cpu0 = _cpu_seconds(resource.RUSAGE_SELF) + _cpu_seconds(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            sweep = run_sweep(jobs, Path(out), workers=workers, progress=False)
            wall = time.perf_counter() - t0
            cpu = _cpu_seconds(resource.RUSAGE_SELF) + _cpu_seconds(resource.RUSAGE_CHILDREN) - cpu0
        if sweep.failed:
            sys.exit(f"{label}: {len(sweep.failed)} jobs failed: {sweep.failed[0]}")
        results.setdefault(label, sweep.results)
        in_flight = sum(_job_wall(r) for r in sweep.results.values()) / wall
        rows.append((label, workers, wall, len(sweep.ran) / wall * 60, cpu / wall, in_flight))
        print(
            f"{label}: {wall:.1f} s, {cpu / wall:.2f} cores busy, {in_flight:.2f} jobs in flight",
            file=sys.stderr,
            flush=True,
        )

    print(
        "| runner | workers | run | wall (s) | jobs/min | speed-up vs sequential (same repeat) | cores busy "
        "| jobs in flight |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for i, (label, workers, wall, per_min, busy, in_flight) in enumerate(rows):
        pair = rows[i - i % 2 : i - i % 2 + 2]
        base = next(r[2] for r in pair if r[1] == 1)
        print(
            f"| {label} | {workers} | {i // 2 + 1} | {wall:.1f} | {per_min:.2f} | {base / wall:.2f}x | "
            f"{busy:.2f} "
            f"| {in_flight:.2f} |"
        )
    for label, _ in runners:
        print(
            f"\n{label}: median wall {statistics.median(r[2] for r in rows if r[0] == label):.1f} s", end=""
        )
    print(
        "\n\ncores busy = CPU seconds of this process and its workers / wall seconds (2.00 = both "
        "cores); jobs in "
        "flight = the jobs' own wall seconds summed / the sweep's wall seconds (how many ran at once)"
    )
    seq, pool = results.values()
    for kind in ("train", "reference"):
        keys = [j.key for j in jobs if j.kind == kind]
        same = sum(_comparable(seq[k]) == _comparable(pool[k]) for k in keys)
        print(
            f"\n{kind} jobs with identical results in both runs (up to wall-clock fields): "
            f"{same}/{len(keys)}",
            end="",
        )
    print(
        "\n(PyVRP's search is time-bounded: a reference repeats exactly once it has converged within the "
        "limit)"
    )


if __name__ == "__main__":
    main()
