"""Run independent jobs: one after another, on a local process pool, or as Ray tasks on a cluster.

Every runner calls the same ``execute_job(spec) -> result`` (or an injected replacement) and reports each
result to the caller the moment it arrives, in completion order. ``run_sweep`` adds the ``ResultStore``:
finished jobs are skipped, each new result is written before anything else happens, and progress (jobs
done / total, ETA) goes to a listener.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import socket
import sys
import time
import urllib.parse
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from core.experiments.protocol import JobSpec
from core.experiments.store import ResultStore

Execute = Callable[[JobSpec], dict[str, Any]]


# ---------------------------------------------------------------------------------------------- one job


def execute_job(spec: JobSpec) -> dict[str, Any]:
    """Run one job in this process (torch on one thread) and return its result document.

    A training job returns ``core.solve.solve``'s result document with the history. A reference job returns
    ``{"kind": "reference", "instance", "seed", "reference": {...}, "central": {...}}`` where each part has
    ``tour_length``, ``energy_j``, ``heads`` and ``order`` (ids as in the solve document), ``iterations`` and
    ``wall_s``: PyVRP's near-optimal GTSP tour and its tour through the central nodes.
    """
    from core.solve import solve, torch_threads

    torch_threads(1)
    scenario = spec.instance.build()
    if spec.kind == "train":
        result = solve(
            scenario,
            spec.algo,
            spec.seed,
            instance=spec.instance.label,
            game=spec.game,
            uav=spec.uav,
            lr_nop=spec.learning_rate_nop,
            lr_chp=spec.learning_rate_chp,
            keep_history=True,
        )
        return {"kind": "train", **result.to_dict()}

    from core.results import RouteResult
    from core.routing.reference import reference_for_central, solve_reference

    def part(ref) -> dict[str, Any]:
        r = RouteResult.from_route(
            scenario, spec.uav, "reference", spec.seed, ref.heads, ref.order, ref.tour_length
        )
        return {
            "tour_length": r.tour_length,
            "energy_j": r.energy_j,
            "heads": list(r.heads),
            "order": list(r.order),
            "iterations": int(ref.iterations),
            "wall_s": float(ref.wall_s),
        }

    t = float(spec.reference_time_limit_s)
    return {
        "kind": "reference",
        "instance": spec.instance.label,
        "seed": spec.seed,
        "reference": part(solve_reference(scenario, time_limit_s=t, seed=spec.seed)),
        "central": part(reference_for_central(scenario, time_limit_s=t, seed=spec.seed)),
    }


class JobFailed(RuntimeError):
    """A job raised; ``key`` names it."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"job {key} failed: {message}")
        self.key = key


# ---------------------------------------------------------------------------------------------- runners


def default_workers() -> int:
    return os.cpu_count() or 1


def run_jobs(
    specs: Sequence[JobSpec],
    *,
    execute: Execute = execute_job,
    workers: int | None = None,
    ray_address: str | None = None,
) -> Iterator[tuple[JobSpec, dict[str, Any] | JobFailed]]:
    """Yield ``(spec, result)`` for every job as it finishes (a failed job yields a ``JobFailed``).

    ``workers == 1``: in this process, in order. ``workers > 1``: a pool of that many processes (default
    ``os.cpu_count()``). ``ray_address``: Ray tasks on the cluster at that address ("auto" = the one this
    machine belongs to; an already initialised Ray is used as it is). Closing the iterator early (an
    exception in the caller) cancels the jobs that have not started.
    """
    specs = list(specs)
    if not specs:
        return iter(())
    if ray_address is not None:
        return _ray(specs, execute, ray_address)
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if workers == 1 or len(specs) == 1:
        return _sequential(specs, execute)
    return _pool(specs, execute, min(workers, len(specs)))


def _call(execute: Execute, spec: JobSpec) -> dict[str, Any] | JobFailed:
    try:
        return execute(spec)
    except Exception as e:  # noqa: BLE001 - reported per job; the sweep goes on with the others
        return JobFailed(spec.key, f"{type(e).__name__}: {e}")


def _sequential(specs: list[JobSpec], execute: Execute) -> Iterator[tuple[JobSpec, Any]]:
    for spec in specs:
        yield spec, _call(execute, spec)


def _worker_init() -> None:
    # One process per core; a small network is fastest on one thread (also set by execute_job).
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)


def _pool(specs: list[JobSpec], execute: Execute, workers: int) -> Iterator[tuple[JobSpec, Any]]:
    # "spawn": workers start clean (no copied torch thread pools or locks from the parent).
    context = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_init)
    finished = False
    futures: dict[cf.Future, JobSpec] = {}
    try:
        futures = {pool.submit(_call, execute, spec): spec for spec in specs}
        for future in cf.as_completed(futures):
            spec = futures[future]
            try:
                result = future.result()
            except Exception as e:  # noqa: BLE001 - the worker process died (killed, out of memory)
                result = JobFailed(spec.key, f"{type(e).__name__}: {e}")
            yield spec, result
        finished = True
    finally:
        if not finished:
            # Stopped early (the caller raised or was interrupted): drop queued jobs and end the running
            # ones now rather than minutes later; their results were not stored, a restart runs them again.
            for future in futures:
                future.cancel()
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def check_ray_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast on a ``host:port`` (or ``ray://host:port``) nobody listens on; Ray itself retries for
    minutes."""
    if address in ("auto", "local"):
        return
    parsed = urllib.parse.urlsplit(address if "://" in address else f"//{address}")
    try:
        host, port = parsed.hostname, parsed.port
    except ValueError:
        raise ValueError(f"Ray address must be 'auto', 'local' or HOST:PORT, got {address!r}") from None
    if not host or port is None:
        raise ValueError(f"Ray address must be 'auto', 'local' or HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as e:
        raise ConnectionError(f"cannot reach a Ray cluster at {address} ({e.strerror or e})") from None


def _ray_task(execute: Execute, spec: JobSpec) -> dict[str, Any] | JobFailed:
    _worker_init()
    return _call(execute, spec)


def _ray(specs: list[JobSpec], execute: Execute, address: str) -> Iterator[tuple[JobSpec, Any]]:
    try:
        import ray
    except ImportError:
        raise RuntimeError("--ray needs Ray: pip install 'uav-wsn-game[ray]'") from None
    if not ray.is_initialized():
        check_ray_address(address)
        ray.init(address=address, logging_level="WARNING", log_to_driver=False)
    task = ray.remote(num_cpus=1)(_ray_task)
    refs = {task.remote(execute, spec): spec for spec in specs}
    try:
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                spec = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - the task's worker died
                    result = JobFailed(spec.key, f"{type(e).__name__}: {e}")
                yield spec, result
    finally:
        for ref in refs:
            ray.cancel(ref)


# ---------------------------------------------------------------------------------------------- progress


@dataclass
class SweepProgress:
    """Prints one line per finished job on ``stream``: done / total, the job, elapsed time and an ETA."""

    total: int
    skipped: int
    stream: TextIO | None = None
    started: float = field(default_factory=time.perf_counter)
    ran: int = 0

    def start(self) -> None:
        s = self.stream or sys.stderr
        todo = self.total - self.skipped
        print(f"{self.total} jobs: {self.skipped} already finished, {todo} to run", file=s, flush=True)

    def __call__(self, spec: JobSpec, result: dict[str, Any] | JobFailed) -> None:
        self.ran += 1
        elapsed = time.perf_counter() - self.started
        left = self.total - self.skipped - self.ran
        eta = elapsed / self.ran * left
        if isinstance(result, JobFailed):
            what = f"FAILED {result}"
        elif result.get("kind") == "reference":
            ref, central = result["reference"]["energy_j"], result["central"]["energy_j"]
            what = f"ref {ref:,.0f} J, central {central:,.0f} J"
        else:
            what = f"best {result['energy_j']:,.0f} J, {result['wall_s']:.1f} s"
        s = self.stream or sys.stderr
        print(
            f"[{self.skipped + self.ran}/{self.total}] {spec.label}: {what} | elapsed {_duration(elapsed)}, "
            f"ETA {_duration(eta)}",
            file=s,
            flush=True,
        )


def _duration(seconds: float) -> str:
    if not np.isfinite(seconds):
        return "?"
    seconds = round(seconds)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"


# ---------------------------------------------------------------------------------------------- sweep


@dataclass(frozen=True)
class SweepResult:
    """Results of a sweep by job key, and what this call did."""

    results: dict[str, dict[str, Any]]
    ran: list[str]
    """Keys of the jobs this call executed (and stored)."""
    skipped: list[str]
    """Keys found finished in the store."""
    failed: list[JobFailed]
    wall_s: float


def run_sweep(
    specs: Sequence[JobSpec],
    out: str | Path,
    *,
    execute: Execute = execute_job,
    workers: int | None = None,
    ray_address: str | None = None,
    on_result: Callable[[JobSpec, Any], None] | None = None,
    progress: bool = True,
    stream: TextIO | None = None,
) -> SweepResult:
    """Run the jobs of ``specs`` that ``out`` has no result for; store each result as it arrives.

    ``on_result(spec, result)`` is called after the result is on disk (an exception there stops the sweep;
    what finished is kept). Longest jobs start first, so a pool's cores stay busy to the end.
    """
    start = time.perf_counter()
    store = ResultStore(out)
    results, todo = store.split(list(specs))
    skipped = list(results)
    todo.sort(key=lambda s: -s.cost_rank)  # stable: protocol order within a rank
    reporter = SweepProgress(len(results) + len(todo), len(results), stream) if progress else None
    if reporter is not None:
        reporter.start()
    ran: list[str] = []
    failed: list[JobFailed] = []
    jobs = run_jobs(todo, execute=execute, workers=workers, ray_address=ray_address)
    try:
        for spec, result in jobs:
            if isinstance(result, JobFailed):
                failed.append(result)
            else:
                store.save(spec, result)
                results[spec.key] = result
                ran.append(spec.key)
            if reporter is not None:
                reporter(spec, result)
            if on_result is not None:
                on_result(spec, result)
    finally:
        close = getattr(jobs, "close", None)
        if close is not None:
            close()
    return SweepResult(results, ran, skipped, failed, time.perf_counter() - start)
