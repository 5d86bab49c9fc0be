"""The run folders under a root, as the dashboard and ``python -m core runs`` list them.

``list_runs`` lists the most recently modified runs (``RunInfo``: status, epochs, best route, whether a
resume would train on), ``run_info`` one of them, ``resumable_run`` one that a resume would train on. A
``running`` run whose recorder has died is reported as ``interrupted``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from core.runs.recorder import CHECKPOINT, CONFIG, HISTORY, RunError, is_locked
from core.runs.resume import read_config


@dataclass(frozen=True)
class RunInfo:
    """One run folder as the dashboard lists it."""

    path: Path
    name: str
    """The folder's name (unique under its root; a copied or renamed folder lists under its own name)."""
    instance: str
    algo: str
    seed: int
    status: str
    """``running``, ``finished``, ``stopped``, ``failed``, or ``interrupted`` (running, recorder gone)."""
    epochs: int
    """Epochs in the history file."""
    checkpoint_epoch: int | None
    """Epoch a resume starts from (None: no checkpoint)."""
    best_energy_j: float
    """Energy of the best route so far (J; nan before the first row)."""
    best_tour_length: float
    created: str
    """ISO 8601 time the run began."""
    modified: float
    """Seconds since the epoch of the last write to the folder."""

    @property
    def resumable(self) -> bool:
        """A resume would train on: a checkpoint exists and the run neither finished nor is still running."""
        return self.checkpoint_epoch is not None and self.status in ("stopped", "failed", "interrupted")


def resumable_run(run_dir: str | Path, label: str | None = None) -> RunInfo:
    """``run_info`` of a run a resume would train on; else ``RunError`` naming it (``label``, default its
    name) and why not."""
    info = run_info(run_dir)
    if not info.resumable:
        why = "it has no checkpoint" if info.checkpoint_epoch is None else f"it is {info.status}"
        raise RunError(f"{label or info.name}: cannot resume, {why}")
    return info


def list_runs(root: str | Path, limit: int | None = 10) -> list[RunInfo]:
    """The ``limit`` most recently modified runs under ``root``, newest first (unreadable folders skipped)."""
    base = Path(root)
    if not base.is_dir():
        return []
    folders = [(m, d) for d in base.iterdir() if d.is_dir() and (m := _modified(d)) is not None]
    folders.sort(key=lambda md: md[0], reverse=True)  # stat only; read configs of the newest alone
    infos = []
    for _, d in folders:
        if limit is not None and len(infos) >= limit:
            break
        try:
            infos.append(run_info(d))
        except (RunError, OSError, ValueError, KeyError, TypeError):
            continue
    return infos


def run_info(run_dir: str | Path) -> RunInfo:
    """What ``list_runs`` shows of one run folder (reads config.json, best.json and the history's end)."""
    path = Path(run_dir)
    config = read_config(path)
    status = config.get("status", "running")
    if status == "running" and not is_locked(path):
        status = "interrupted"
    last = _last_row(path / HISTORY)
    best_length = (
        float("nan")
        if last is None or last.get("best_tour_length") is None
        else float(last["best_tour_length"])
    )
    best_energy = (
        float("nan") if last is None or last.get("best_energy_j") is None else float(last["best_energy_j"])
    )
    ckpt = config.get("checkpoint_epoch") if (path / CHECKPOINT).exists() else None
    modified = _modified(path) or 0.0
    return RunInfo(
        path=path,
        name=path.name,
        instance=str(config.get("instance", "")),
        algo=str(config.get("algo", "")),
        seed=int(config.get("seed", 0)),
        status=status,
        epochs=0 if last is None else int(last["epoch"]),
        checkpoint_epoch=ckpt,
        best_energy_j=best_energy,
        best_tour_length=best_length,
        created=str(config.get("created", "")),
        modified=modified,
    )


def _last_row(path: Path) -> dict | None:
    """The last complete row of a history file, read from its end."""
    if not path.exists():
        return None
    with open(path, "rb") as f:
        size = f.seek(0, os.SEEK_END)
        block = 4096
        while True:
            start = max(0, size - block)
            f.seek(start)
            data = f.read(size - start)
            lines = data.split(b"\n")[:-1]  # drop what follows the last newline (torn or empty)
            if start > 0:
                lines = lines[1:]  # the first may be cut
            for line in reversed(lines):
                try:
                    row = json.loads(line)
                except ValueError:
                    continue
                if isinstance(row, dict) and isinstance(row.get("epoch"), int):
                    return row
            if start == 0:
                return None
            block *= 4


def _modified(run_dir: Path) -> float | None:
    """Newest modification time of a run's files (None: no config.json, not a run)."""
    times = []
    for name in (CONFIG, HISTORY, CHECKPOINT):
        try:
            times.append((run_dir / name).stat().st_mtime)
        except OSError:
            if name == CONFIG:
                return None
    return max(times)
