"""Persistent, crash-safe training runs: one folder per run, resumable after a crash or a kill.

A run folder, ``<root>/<YYYYmmdd-HHMMSS>-<algo>-seed<N>/``::

    config.json     what runs (instance, algo, seed, parameters, scenario document), created/updated
                    times, ``status`` and the epoch of the last checkpoint; rewritten atomically
    history.jsonl   one JSON object per epoch (``HISTORY_FIELDS``, ``best_energy_j`` included), appended in
                    batches, each flushed and fsynced; non-finite numbers are written as null
    best.json       the best route so far as a result document (what ``solve --out`` writes, so
                    ``python -m core export`` reads it); rewritten atomically when the best improves
    checkpoint.pt   the whole game (``core.runs.checkpoint``) at the start, every ``checkpoint_every``
                    epochs and at the end; rewritten atomically
    routes.jsonl    the best route each time it changes: ``{"epoch", "heads", "order", "tour_length"}``
                    (node indices and cluster indices), appended with the history; what a replay draws
                    (``core.runs.replay_html``)
    .lock           held (``flock``) by the process recording the run; the OS drops it when that
                    process dies, even by SIGKILL

``RunRecorder`` is a game listener that writes the folder from the training thread (its disk work done by a
writer thread, the folder held by its lock). ``core.runs.resume`` reads a run back and resumes it from the
last checkpoint (``resume_run``); ``core.runs.catalogue`` lists recent runs for the dashboard
(``list_runs``).

Status: ``running``, then ``finished`` (the game ended: Nash equilibrium or epoch budget), ``stopped``
(Stop, a time limit or Ctrl-C: resumable) or ``failed`` (an exception; resumable from the last
checkpoint). ``core.runs.catalogue.list_runs`` reports a ``running`` run whose recorder has died as
``interrupted``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import threading
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from core.atomic import write_text_atomic
from core.game.events import HISTORY_FIELDS, HistoryView, Snapshot, route_energy
from core.game.game import StackelbergGame
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.results import RouteResult
from core.runs.checkpoint import game_state, save_checkpoint

try:
    import fcntl
except ImportError:  # not POSIX: runs still work, without the guard against two recorders
    fcntl = None

RUN_FORMAT = "uav-wsn-run"
RUN_VERSION = 1
CONFIG, HISTORY, BEST, CHECKPOINT, LOCK, ROUTES = (
    "config.json",
    "history.jsonl",
    "best.json",
    "checkpoint.pt",
    ".lock",
    "routes.jsonl",
)
STATUSES = ("running", "finished", "stopped", "failed")
DEFAULT_CHECKPOINT_EVERY = 200
ROW_FIELDS = HISTORY_FIELDS
"""The keys of a history.jsonl row: the game's history columns, the best route's energy over its sorties (J)
among them."""
_INT_FIELDS = ("epoch", "round", "partner")


class RunError(ValueError):
    """A run folder that cannot be used (missing, foreign, busy); the message names the problem."""


def finished(game: StackelbergGame) -> bool:
    """True when the game ended by itself (Nash equilibrium or NOP budget), not by Stop or an error."""
    return (
        game.done
        and game.error is None
        and (game.equilibria > 0 or game.nop_epochs >= game.params.nop_epochs)
    )


# ---------------------------------------------------------------------------------------------- the recorder


class RunRecorder:
    """Writes a run folder while a game trains: subscribe it to the game (``create`` and ``resume_run`` do).

    As a listener it is cheap: it notes how far the history has grown and writes the new rows every
    ``flush_interval_s`` (or ``flush_rows`` rows); every ``checkpoint_every`` epochs it copies the game's
    state (between two epochs, so the copy is consistent; about a millisecond) and a writer thread
    serialises and saves it; it closes itself when the game is done or fails. Call ``close`` if ``run()``
    returned for another reason (``max_epochs``, ``time_limit_s``), or use it as a context manager:
    an exception marks the run ``failed`` (``KeyboardInterrupt``: ``stopped``). Use it from the training
    thread only.
    """

    def __init__(
        self,
        run_dir: Path,
        game: StackelbergGame,
        config: dict[str, Any],
        *,
        rows: int,
        checkpoint_epoch: int,
        lock: Any = None,
        checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
        flush_interval_s: float = 1.0,
        flush_rows: int = 1000,
        last_route: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        if checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")
        self.run_dir = run_dir
        self.game = game
        self.config = config
        self.checkpoint_every = int(checkpoint_every)
        self.flush_interval_s = flush_interval_s
        self.flush_rows = flush_rows
        self.checkpoint_epoch = checkpoint_epoch
        """Epoch of the last checkpoint written."""
        self.closed = False
        self._lock = lock
        self._written = rows  # history rows in the file
        self._rows = rows  # history rows seen (written or pending)
        self._view: HistoryView | None = None  # the newest view: it holds every pending row
        self._sources: list[
            tuple[int, Scenario, UavParams]
        ] = []  # (first row, scenario, UAV) of the pending rows
        self._best_written = float("inf")
        self._best_dirty = False
        self._last_flush = time.monotonic()
        self._file = open(run_dir / HISTORY, "ab", buffering=0)  # noqa: SIM115 (open while recording)
        self._routes_file = open(run_dir / ROUTES, "ab", buffering=0)  # noqa: SIM115 (open while recording)
        self._last_route = last_route  # (heads, order) of the last line of routes.jsonl
        self._route_lines: list[tuple[int, str]] = []  # (epoch, line) not written yet
        self._config_lock = threading.Lock()
        self._writer = _BackgroundWriter(f"run-writer {run_dir.name}")

    @classmethod
    def create(
        cls,
        root: str | Path,
        game: StackelbergGame,
        *,
        instance: str = "",
        name: str | None = None,
        checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
        **options: Any,
    ) -> RunRecorder:
        """Make a new run folder under ``root`` for ``game``, write its config and first checkpoint, and
        subscribe the recorder to the game. ``options``: ``flush_interval_s``, ``flush_rows``."""
        run_dir = _new_run_dir(Path(root), name or f"{_stamp()}-{game.algo}-seed{game.seed}")
        lock = acquire_lock(run_dir)
        scenario = game.scenario
        config = {
            "format": RUN_FORMAT,
            "version": RUN_VERSION,
            "name": run_dir.name,
            "instance": instance or scenario.name,
            "algo": game.algo,
            "seed": int(game.seed),
            "created": now_iso(),
            "updated": now_iso(),
            "status": "running",
            "error": None,
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "checkpoint_every": int(checkpoint_every),
            "checkpoint_epoch": None,
            "resumed": [],
            "uav": dataclasses.asdict(game.uav),
            "game": dataclasses.asdict(game.params),
            "chp": dataclasses.asdict(game.chp_params) if game.chp is not None else None,
            "nop": dataclasses.asdict(game.nop_params),
            "scenario": None if scenario.distance == "explicit" else scenario.to_dict(),
        }
        recorder = cls(
            run_dir,
            game,
            config,
            rows=0,
            checkpoint_epoch=-1,
            lock=lock,
            checkpoint_every=checkpoint_every,
            **options,
        )
        recorder.catch_up(checkpoint=True)
        game.subscribe(recorder)
        return recorder

    def catch_up(self, checkpoint: bool = False) -> None:
        """Write what the folder lacks of the game now: the history rows it trained before (or that the file
        lost), its best route (best.json may hold one found after the checkpoint), the config, and with
        ``checkpoint`` a first checkpoint. A new or resumed recorder does this first."""
        g = self.game
        self._take(g.history.view(), g.scenario, g.uav, g.best_length)
        self._note_route(g.epoch, g.best_heads, g.best_order, g.best_length)
        self._best_dirty = True
        if checkpoint:
            self._write_config()  # at once: the folder is a run from now on
            self.checkpoint()
        else:
            self.flush()
            self._write_config()

    # ------------------------------------------------------------------ the listener

    def __call__(self, snap: Snapshot) -> None:
        if self.closed:
            return  # a finished game still publishes when it applies commands
        self._take(snap.history, snap.scenario, snap.uav, snap.best_tour_length)
        self._note_route(snap.epoch, snap.best_heads, snap.best_order, snap.best_tour_length)
        if snap.error is not None:
            self.close("failed", error=snap.error)
        elif snap.done:
            self.close()
        elif snap.epoch - self.checkpoint_epoch >= self.checkpoint_every:
            self.checkpoint()
        elif (
            self._rows - self._written >= self.flush_rows
            or time.monotonic() - self._last_flush >= self.flush_interval_s
        ):
            self.flush()

    def _take(self, history: HistoryView, scenario: Scenario, uav: UavParams, best_length: float) -> None:
        """Note the rows of ``history`` not seen yet (their energies use ``scenario`` and ``uav``)."""
        if history.n <= self._rows:
            return
        if not self._sources or self._sources[-1][1] is not scenario or self._sources[-1][2] is not uav:
            self._sources.append((self._rows, scenario, uav))
        self._view = history
        self._rows = history.n
        if best_length != self._best_written:  # a new best route (by cost: it may be longer)
            self._best_dirty = True

    def _note_route(self, epoch: int, heads: np.ndarray, order: np.ndarray, length: float) -> None:
        """Keep a routes.jsonl line for the best route if it is not the last one written or pending (two
        routes at one epoch, after a command: the newer replaces the older)."""
        last = self._last_route
        if last is not None and np.array_equal(last[0], heads) and np.array_equal(last[1], order):
            return
        self._last_route = (np.array(heads), np.array(order))
        line = json.dumps(
            {
                "epoch": int(epoch),
                "heads": [int(h) for h in heads],
                "order": [int(k) for k in order],
                "tour_length": float(length) if math.isfinite(length) else None,
            }
        )
        if self._route_lines and self._route_lines[-1][0] == int(epoch):
            self._route_lines.pop()
        self._route_lines.append((int(epoch), line + "\n"))

    # ------------------------------------------------------------------ writing

    def flush(self) -> None:
        """Append the pending rows (one ``write``; the writer thread fsyncs it) and, if the best improved,
        have the writer thread rewrite best.json."""
        if self._rows > self._written:
            self._file.write(_format_rows(self._pending_columns()).encode("utf-8"))
            self._written = self._rows
            self._sources.clear()
            fd = self._file.fileno()
            self._writer.submit("history", lambda: os.fsync(fd))
        if self._route_lines:
            self._routes_file.write("".join(line for _, line in self._route_lines).encode("utf-8"))
            self._route_lines.clear()
            routes_fd = self._routes_file.fileno()
            self._writer.submit("routes", lambda: os.fsync(routes_fd))
        if self._best_dirty:
            result = RouteResult.from_game(self.game, instance=self.config["instance"])
            doc = result.with_run(run=self.run_dir.name).to_dict()
            self._writer.submit("best", lambda: write_text_atomic(self.run_dir / BEST, json.dumps(doc)))
            self._best_written = float(self.game.best_length)
            self._best_dirty = False
        self._last_flush = time.monotonic()

    def _pending_columns(self) -> dict[str, np.ndarray]:
        """The rows seen but not written, as ``ROW_FIELDS`` columns."""
        start, stop = self._written, self._rows
        cols = {name: np.array(self._view.column(name)[start:stop]) for name in HISTORY_FIELDS}
        # The game records the best route's energy over its sorties; rows restored from a checkpoint made
        # before that column have nan there and get eq (1) for one flight, as they were written then.
        energy = cols["best_energy_j"]
        bounds = [first for first, _, _ in self._sources[1:]] + [stop]
        for (first, scenario, uav), end in zip(self._sources, bounds):
            a, b = first - start, end - start
            old = np.isnan(energy[a:b])
            if old.any():
                energy[a:b][old] = route_energy(scenario, uav, cols["best_tour_length"][a:b][old])
        return cols

    def checkpoint(self) -> None:
        """Flush, copy the whole game's state, and have the writer thread save it (call between two epochs:
        from the listener or after ``run``). A checkpoint still waiting to be written is superseded."""
        self.flush()
        state, epoch = game_state(self.game), self.game.epoch

        def save() -> None:
            save_checkpoint(self.run_dir / CHECKPOINT, state)
            self._write_config(checkpoint_epoch=epoch)

        self._writer.submit("checkpoint", save)
        self.checkpoint_epoch = epoch

    def wait(self) -> None:
        """Block until everything handed to the writer thread is on disk (re-raises a failed write)."""
        self._writer.drain()

    def close(
        self, status: str | None = None, *, error: str | None = None, checkpoint: bool | None = None
    ) -> None:
        """Write everything, a last checkpoint (unless failed), and the final status; then stop recording.

        ``status`` defaults to ``finished`` if the game ended by itself, else ``stopped``. ``checkpoint``
        defaults to True except for ``failed`` (the state after an exception may be half an epoch).
        """
        if self.closed:
            return
        status = status or ("finished" if finished(self.game) else "stopped")
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        if checkpoint is None:
            checkpoint = status != "failed"
        try:
            if checkpoint:
                self.checkpoint()
            else:
                self.flush()
            self._writer.drain()
            self._write_config(status=status, error=error)
        finally:
            self.closed = True
            self._writer.close()
            self._file.close()
            self._routes_file.close()
            release_lock(self._lock)
            self._lock = None

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close("stopped", checkpoint=False)  # interrupted mid-epoch: keep the last good checkpoint
        else:
            self.close("failed", error=f"{exc_type.__name__}: {exc}")

    def _write_config(self, **changes: Any) -> None:
        with self._config_lock:  # the training thread and the checkpoint writer
            self.config.update(changes, updated=now_iso())
            write_text_atomic(self.run_dir / CONFIG, json.dumps(self.config, indent=1))


class _BackgroundWriter:
    """One thread doing a recorder's disk work in order, off the training thread. A job still waiting is
    replaced by a newer one with the same key (each rewrites a whole file or syncs one, so only the newest
    matters). An exception in a job is raised again by the next ``submit`` or ``drain``."""

    def __init__(self, name: str) -> None:
        self._jobs: dict[str, Callable[[], None]] = {}
        self._cond = threading.Condition()
        self._busy = False
        self._stop = False
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._main, name=name, daemon=True)
        self._thread.start()

    def submit(self, key: str, job: Callable[[], None]) -> None:
        with self._cond:
            self._raise()
            self._jobs.pop(key, None)
            self._jobs[key] = job
            self._cond.notify_all()

    def drain(self) -> None:
        with self._cond:
            while self._jobs or self._busy:
                self._cond.wait()
            self._raise()

    def close(self) -> None:
        try:
            self.drain()
        finally:
            with self._cond:
                self._stop = True
                self._cond.notify_all()
            self._thread.join()

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def _main(self) -> None:
        while True:
            with self._cond:
                while not self._jobs and not self._stop:
                    self._cond.wait()
                if not self._jobs:
                    return
                job = self._jobs.pop(next(iter(self._jobs)))
                self._busy = True
            try:
                job()
            except BaseException as e:  # noqa: BLE001 (handed to the training thread)
                with self._cond:
                    self._error = e
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()


# ---------------------------------------------------------------------------------------------- helpers


_ROW_TEMPLATE = "{" + ",".join(f'"{name}":%s' for name in ROW_FIELDS) + "}\n"


def _format_rows(cols: dict[str, np.ndarray]) -> str:
    """JSON lines of ``ROW_FIELDS`` columns: integers for ``_INT_FIELDS``, exact (repr) floats, null for
    non-finite numbers (strict JSON)."""
    texts = []
    for name in ROW_FIELDS:
        values = cols[name].tolist()
        if name in _INT_FIELDS:
            texts.append([str(int(v)) if math.isfinite(v) else "null" for v in values])
        else:
            texts.append([repr(float(v)) if math.isfinite(v) else "null" for v in values])
    return "".join(_ROW_TEMPLATE % row for row in zip(*texts))


def _stamp() -> str:
    return time.strftime("%Y%m%d-%H%M%S")


def now_iso() -> str:
    return datetime.now().astimezone().isoformat(timespec="seconds")


def _new_run_dir(root: Path, name: str) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    for i in range(1, 1000):
        path = root / (name if i == 1 else f"{name}-{i}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise RunError(f"{root}: cannot make a new run folder named {name!r}")


def acquire_lock(run_dir: Path) -> Any:
    """Hold the run's lock file for this process (released by the OS if the process dies)."""
    if fcntl is None:
        return None
    f = open(run_dir / LOCK, "a+b")  # noqa: SIM115 (held until the recorder closes)
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise RunError(f"{run_dir}: this run is being recorded (by another process, or this one)") from None
    return f


def release_lock(lock: Any) -> None:
    if lock is not None:
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_UN)
        finally:
            lock.close()


def is_locked(run_dir: Path) -> bool:
    """True if a live process holds the run's lock (without fcntl: assume the recorded status is true)."""
    if fcntl is None:
        return True
    try:
        f = open(run_dir / LOCK, "rb")  # noqa: SIM115 (closed by the with below)
    except FileNotFoundError:
        return False
    with f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(f.fileno(), fcntl.LOCK_UN)
        return False
