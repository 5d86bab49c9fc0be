"""Checkpoints of a running game: everything needed to continue it bit for bit, in one ``torch.save`` file.

Each class owns its state (``state_dict`` / ``load_state_dict``, as torch modules and SB3 do): the game, both
learners, their tour environment and the ε schedules. This module adds only the version, the game's
constructor arguments and the process's torch random state, and reads and writes the file.
``game_state(game)`` copies the game between two epochs into a plain dict; ``restore_game(state)`` rebuilds
the game with the same constructor arguments and loads the state into it, so that stepping the restored game
gives the same epochs, rows and routes as stepping the original would have. ``save_checkpoint`` /
``load_checkpoint`` write and read the file atomically (temp file + rename); the file holds only tensors,
numbers, strings and containers, so it loads with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import dataclasses
import io
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from core.atomic import write_bytes_atomic
from core.game.game import StackelbergGame
from core.model.params import AgentParams, GameParams, UavParams
from core.model.scenario import Scenario

CHECKPOINT_FORMAT = "uav-wsn-game-checkpoint"
CHECKPOINT_VERSION = 3  # 3: each class's own state_dict; 2: local search and play-on state


def game_state(game: StackelbergGame) -> dict[str, Any]:
    """Everything needed to continue ``game`` exactly, as a dict of copies (the game may keep training).

    Call it between two epochs (from a listener, or when ``step``/``run`` has returned).
    """
    state: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "saved_at": time.time(),
        "algo": game.algo,
        "seed": int(game.seed),
        "scenario": _scenario_fields(game.scenario),
        "uav": dataclasses.asdict(game.uav),
        "params": dataclasses.asdict(game.params),
        "chp_params": dataclasses.asdict(game.chp_params),
        "nop_params": dataclasses.asdict(game.nop_params),
        "torch_rng": torch.get_rng_state(),
        "game": game.state_dict(),
    }
    return _pack(state)


def restore_game(state: dict[str, Any]) -> StackelbergGame:
    """Rebuild the game ``game_state`` saved, ready to ``step()`` on from where it was.

    Also restores the process's torch random state to the saved one (the game itself only draws from it
    at construction, inside a fork, so this changes nothing for other code that does not rely on it).
    """
    _check_format(state)
    s = _unpack(state)
    game = StackelbergGame(
        Scenario(**s["scenario"]),
        s["algo"],
        s["seed"],
        uav=UavParams(**s["uav"]),
        game=GameParams(**s["params"]),
        chp=AgentParams(**s["chp_params"]),
        nop=AgentParams(**s["nop_params"]),
    )
    try:
        game.load_state_dict(s["game"])
    except ValueError as e:
        raise ValueError(f"checkpoint: {e}") from None
    torch.set_rng_state(s["torch_rng"])
    return game


def checkpoint_epoch(state: dict[str, Any]) -> int:
    """Epochs done when ``state`` was taken."""
    return int(state["game"]["epoch"])


# ---------------------------------------------------------------------------------------------- files


def checkpoint_bytes(state: dict[str, Any]) -> bytes:
    """``state`` serialised with ``torch.save``."""
    buf = io.BytesIO()
    torch.save(state, buf)
    return buf.getvalue()


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` to ``path`` atomically: a reader (or a resume) sees the old file or the new one."""
    write_bytes_atomic(path, checkpoint_bytes(state))


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint file (safe loading: tensors and plain containers only)."""
    p = Path(path)
    try:
        state = torch.load(p, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise FileNotFoundError(f"{p}: no such checkpoint") from None
    except Exception as e:  # noqa: BLE001 (a truncated or foreign file: one line, not a traceback)
        raise ValueError(f"{p}: not a readable checkpoint ({type(e).__name__})") from None
    _check_format(state, str(p))
    return state


# ---------------------------------------------------------------------------------------------- helpers


def _scenario_fields(scenario: Scenario) -> dict[str, Any]:
    """The scenario's constructor arguments; exact, and also for explicit-distance instances."""
    return {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)}


def _check_format(state: Any, source: str = "checkpoint") -> None:
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{source}: not a game checkpoint")
    version = state.get("version")
    if version != CHECKPOINT_VERSION:
        older = isinstance(version, int) and version < CHECKPOINT_VERSION
        raise ValueError(
            f"{source}: checkpoint version {version!r} was written by {'an older' if older else 'another'} "
            f"version of this code, which reads version {CHECKPOINT_VERSION} only: start the run again"
        )


_ARRAY = "__ndarray__"


def _pack(obj: Any) -> Any:
    """Deep copy into what ``torch.load(weights_only=True)`` accepts: numpy arrays become tagged tensors."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().clone()
    if isinstance(obj, np.ndarray):
        return {_ARRAY: torch.from_numpy(np.array(obj, copy=True, order="C"))}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _pack(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_pack(v) for v in obj)
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"checkpoint: cannot save a {type(obj).__name__}")


def _unpack(obj: Any) -> Any:
    """Inverse of ``_pack`` (tagged tensors back to numpy arrays; other tensors stay tensors)."""
    if isinstance(obj, dict):
        if len(obj) == 1 and _ARRAY in obj:
            return obj[_ARRAY].numpy().copy()
        return {k: _unpack(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_unpack(v) for v in obj)
    return obj
