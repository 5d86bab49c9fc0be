"""Read a run folder back and resume it: the config, the history (repaired after a crash), the game.

``resume_run`` rebuilds the game from the last checkpoint, repairs the history (a torn last line, rows after
the checkpoint) and records on into the same folder with a ``core.runs.recorder.RunRecorder``;
``read_config``, ``read_history`` and ``read_routes`` read a run's config.json, history.jsonl and
routes.jsonl.
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path
from typing import Any

import numpy as np

from core.game.game import StackelbergGame
from core.game.timeline import Route
from core.runs.checkpoint import load_checkpoint, restore_game
from core.runs.recorder import (
    CHECKPOINT,
    CONFIG,
    DEFAULT_CHECKPOINT_EVERY,
    HISTORY,
    ROUTES,
    ROW_FIELDS,
    RUN_FORMAT,
    RunError,
    RunRecorder,
    acquire_lock,
    finished,
    now_iso,
    release_lock,
)


def resume_run(
    run_dir: str | Path, *, checkpoint_every: int | None = None, **options: Any
) -> tuple[StackelbergGame, RunRecorder]:
    """Rebuild a run's game from its last checkpoint and go on recording into the same folder.

    The history file is repaired first: a torn last line and every row after the checkpoint's epoch are cut
    (rows missing up to it are rewritten from the checkpoint), so the resumed rows continue it with no gap
    and no duplicate. A ``stopped`` or ``failed`` game trains on; a ``finished`` one is returned done. The
    recorder is already subscribed to the game: call ``game.run()``. Raises ``RunError`` if the folder is
    not a run or another process is still recording it.
    """
    path = Path(run_dir)
    config = read_config(path)
    lock = acquire_lock(path)
    try:
        if not (path / CHECKPOINT).exists():
            raise RunError(f"{path}: no {CHECKPOINT} to resume from")
        for stale in path.glob(".*.tmp"):  # a write the kill interrupted (we hold the lock: nobody writes)
            stale.unlink(missing_ok=True)
        game = restore_game(load_checkpoint(path / CHECKPOINT))
        done = finished(game)
        game.done = done  # a stopped game (Stop, time limit) trains on
        kept = repair_history(path / HISTORY, game.epoch)
        routes = repair_routes(path / ROUTES, game.epoch)
        every = int(checkpoint_every or config.get("checkpoint_every") or DEFAULT_CHECKPOINT_EVERY)
        config["checkpoint_every"] = every
        config["resumed"] = [*config.get("resumed", []), {"at": now_iso(), "epoch": game.epoch}]
        config.update(
            status="finished" if done else "running", error=None, host=socket.gethostname(), pid=os.getpid()
        )
        recorder = RunRecorder(
            path,
            game,
            config,
            rows=kept,
            checkpoint_epoch=game.epoch,
            lock=lock,
            checkpoint_every=every,
            last_route=(routes[-1].heads, routes[-1].order) if routes else None,
            **options,
        )
    except BaseException:
        release_lock(lock)
        raise
    recorder.catch_up()
    if done:
        recorder.close("finished", checkpoint=False)
    else:
        game.subscribe(recorder)
    return game, recorder


def repair_history(path: str | Path, upto_epoch: int | None = None) -> int:
    """Cut ``history.jsonl`` after its last good row (with ``epoch <= upto_epoch``); return the rows kept.

    A good row is a complete line (ending in a newline) holding a JSON object whose epoch follows the
    previous row's. Everything from the first bad line on (a torn write, garbage after a power cut) goes.
    """
    p = Path(path)
    if not p.exists():
        p.touch()
        return 0
    data = p.read_bytes()
    rows, end = _good_rows(data, upto_epoch)
    if end < len(data):
        with open(p, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
    return len(rows)


def read_history(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The run's history as (epochs,) float columns (``ROW_FIELDS``; null -> nan), ignoring a torn end."""
    p = Path(run_dir) / HISTORY
    rows, _ = _good_rows(p.read_bytes() if p.exists() else b"", None)
    return {
        name: np.array([np.nan if r.get(name) is None else r[name] for r in rows], dtype=float)
        for name in ROW_FIELDS
    }


def repair_routes(path: str | Path, upto_epoch: int) -> list[Route]:
    """Cut ``routes.jsonl`` after its last good line with ``epoch <= upto_epoch`` (the checkpoint's: the
    resumed game finds the later ones again); return the routes kept."""
    p = Path(path)
    if not p.exists():
        p.touch()
        return []
    data = p.read_bytes()
    routes, end = _good_routes(data, upto_epoch)
    if end < len(data):
        with open(p, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
    return routes


def read_routes(run_dir: str | Path) -> list[Route]:
    """The run's best routes (``routes.jsonl``), each from its epoch on, one per epoch (the newest line of an
    epoch), ignoring a torn end; raises ``RunError`` if the run has no such file (recorded before routes
    were kept)."""
    p = Path(run_dir) / ROUTES
    if not p.exists():
        raise RunError(
            f"{Path(run_dir)}: no {ROUTES} (a run recorded before routes were kept cannot be replayed)"
        )
    routes, _ = _good_routes(p.read_bytes(), None)
    by_epoch: dict[int, Route] = {}
    for r in routes:
        by_epoch[r.epoch] = r
    return [by_epoch[e] for e in sorted(by_epoch)]


def _good_routes(data: bytes, upto_epoch: int | None) -> tuple[list[Route], int]:
    """Parse complete route lines from the start of ``data`` (epochs never decreasing); return them and the
    byte offset after."""
    routes: list[Route] = []
    end = 0
    while True:
        nl = data.find(b"\n", end)
        if nl < 0:
            break
        try:
            row = json.loads(data[end:nl])
            epoch = int(row["epoch"])
            heads = np.array(row["heads"], dtype=np.int32)
            order = np.array(row["order"], dtype=np.int32)
            length = float("nan") if row["tour_length"] is None else float(row["tour_length"])
        except (ValueError, KeyError, TypeError):
            break
        if heads.ndim != 1 or order.shape != heads.shape or (routes and epoch < routes[-1].epoch):
            break
        if upto_epoch is not None and epoch > upto_epoch:
            break
        routes.append(Route(epoch, heads, order, length))
        end = nl + 1
    return routes, end


def read_config(run_dir: str | Path) -> dict[str, Any]:
    """The run's config.json; raises ``RunError`` if the folder is not a run."""
    path = Path(run_dir)
    if not path.is_dir():
        raise RunError(f"{path}: no such run folder")
    try:
        config = json.loads((path / CONFIG).read_text())
    except FileNotFoundError:
        raise RunError(f"{path}: not a run folder (no {CONFIG})") from None
    except (OSError, ValueError) as e:
        raise RunError(f"{path / CONFIG}: unreadable ({e})") from None
    if not isinstance(config, dict) or config.get("format") != RUN_FORMAT:
        raise RunError(f"{path / CONFIG}: not a run config")
    return config


def _good_rows(data: bytes, upto_epoch: int | None) -> tuple[list[dict], int]:
    """Parse complete, consecutive rows from the start of ``data``; return them and the byte offset after."""
    rows: list[dict] = []
    end = 0
    while True:
        nl = data.find(b"\n", end)
        if nl < 0:
            break  # no newline: a torn last line (or nothing)
        try:
            row = json.loads(data[end:nl])
        except ValueError:
            break
        if not isinstance(row, dict) or row.get("epoch") != len(rows) + 1:
            break
        if upto_epoch is not None and row["epoch"] > upto_epoch:
            break
        rows.append(row)
        end = nl + 1
    return rows, end
