"""Checkpoints of a running game: everything needed to continue it bit for bit, in one ``torch.save`` file.

``game_state(game)`` copies the game between two epochs into a plain dict (network and optimizer state of
both partners, replay memories, epsilon schedules, the numpy generator's state, counters, the best route,
the phase bookkeeping and the history); ``restore_game(state)`` rebuilds the game with the same constructor
arguments and loads that state into it, so that stepping the restored game gives the same epochs, rows and
routes as stepping the original would have. ``save_checkpoint`` / ``load_checkpoint`` write and read the
file atomically (temp file + rename); the file holds only tensors, numbers, strings and containers, so it
loads with ``torch.load(weights_only=True)``.

The attributes copied are listed once below (``GAME_ATTRIBUTES`` ...). They include private ones of
``StackelbergGame``, ``ClusterHeadProcessor`` and ``NavigationOrderProcessor``: when one of those classes
gains state, add its name here (``tests/test_checkpoint.py`` fails if a continued and a restored game drift
apart).
"""

from __future__ import annotations

import dataclasses
import io
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from core.game.events import HISTORY_FIELDS, History
from core.game.game import StackelbergGame
from core.model.params import AgentParams, GameParams, UavParams
from core.model.scenario import Scenario
from core.runs.atomic import write_bytes_atomic

CHECKPOINT_FORMAT = "uav-wsn-game-checkpoint"
CHECKPOINT_VERSION = 2  # 2: local search and play-on state (equilibria, _candidates)

# ---------------------------------------------------------------------------------------------- what is saved

GAME_ATTRIBUTES = (
    "heads",
    "order",
    "best_heads",
    "best_order",
    "best_length",
    "round",
    "phase",
    "epoch",
    "chp_epochs",
    "nop_epochs",
    "equilibrium",
    "done",
    "chp_utility",
    "nop_utility",
    "_phase_best",
    "_window",
    "_phase_epochs",
    "_utilities",
    "_wall",
    "equilibria",
    "_candidates",
)
"""``StackelbergGame`` attributes saved as they are (arrays, numbers, tuples, lists)."""

GAME_NOT_SAVED = (
    "paused",
    "_pause_at_round_end",
    "error",
    "notice",
    "_commands",
    "_listeners",
    "_lock",
    "_t0",
    "_rate",
)
"""Left out on purpose: user-interface state, the command queue, listeners, and wall-clock anchors
(``_wall`` is saved; the clock restarts from it). A restored game is not paused and has no error."""

EPSILON_ATTRIBUTES = ("value", "growth")
"""``AnnealedEpsilon`` attributes (``start`` and ``rounds`` come from the constructor arguments)."""

AGENT_ATTRIBUTES = ("learn_steps", "env_steps", "last_loss")
"""Attributes both learners have, besides their networks, optimizer, memory and (mutable) ``params``."""

CHP_ATTRIBUTES = (*AGENT_ATTRIBUTES, "state", "order", "_prev", "_next", "_first", "_last", "_unit")
"""``ClusterHeadProcessor``: the current joint choice and what ``set_order`` derived from the order (``_unit``
was measured on the state at the start of the phase, so it is copied rather than recomputed)."""

NOP_ATTRIBUTES = (*AGENT_ATTRIBUTES, "_moves", "train_every")
"""``NavigationOrderProcessor``."""

NOP_ENV_ATTRIBUTES = ("distances", "scale", "power_ratio", "_pos", "_visited")
"""``NavigationOrderEnv``: the sink distances of the current NOP phase and the gymnasium episode state."""


# ---------------------------------------------------------------------------------------------- state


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
        "game": {name: getattr(game, name) for name in GAME_ATTRIBUTES},
        "rng": game.rng.bit_generator.state,
        "torch_rng": torch.get_rng_state(),
        "eps_chp": {name: getattr(game.eps_chp, name) for name in EPSILON_ATTRIBUTES},
        "eps_nop": {name: getattr(game.eps_nop, name) for name in EPSILON_ATTRIBUTES},
        "chp": None if game.chp is None else _agent_state(game.chp, CHP_ATTRIBUTES),
        "nop": {
            **_agent_state(game.nop, NOP_ATTRIBUTES),
            "env": {name: getattr(game.nop.env, name) for name in NOP_ENV_ATTRIBUTES},
        },
        "history": {name: game.history.view().column(name) for name in HISTORY_FIELDS},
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
    if (game.chp is None) != (s["chp"] is None):
        raise ValueError("checkpoint: the CHP state does not match the algorithm")
    for name in GAME_ATTRIBUTES:
        setattr(game, name, s["game"][name])
    game.rng.bit_generator.state = s["rng"]  # the learners share this generator object
    torch.set_rng_state(s["torch_rng"])
    for eps, saved in ((game.eps_chp, s["eps_chp"]), (game.eps_nop, s["eps_nop"])):
        for name in EPSILON_ATTRIBUTES:
            setattr(eps, name, saved[name])
    if game.chp is not None:
        _load_agent(game.chp, s["chp"], CHP_ATTRIBUTES)
    _load_agent(game.nop, s["nop"], NOP_ATTRIBUTES)
    for name in NOP_ENV_ATTRIBUTES:
        setattr(game.nop.env, name, s["nop"]["env"][name])
    game.history = History.from_columns(s["history"])
    if len(game.history) != game.epoch:
        raise ValueError(f"checkpoint: {len(game.history)} history rows for {game.epoch} epochs")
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
    """Write ``state`` to ``path`` atomically: a reader (or a resumed run) sees the old file or the new one."""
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
    """The scenario's constructor arguments (not its caches); exact, and also for explicit-distance instances."""
    return {
        f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario) if not f.name.startswith("_")
    }


def _agent_state(agent, attributes: tuple[str, ...]) -> dict[str, Any]:
    return {
        "attributes": {name: getattr(agent, name) for name in attributes},
        "params": dataclasses.asdict(agent.params),
        "online": agent.online.state_dict(),
        "target": agent.target.state_dict(),
        "optimizer": agent.optimizer.state_dict(),
        "memory": agent.memory.state(),
    }


def _load_agent(agent, saved: dict[str, Any], attributes: tuple[str, ...]) -> None:
    for name in attributes:
        setattr(agent, name, saved["attributes"][name])
    agent.params = AgentParams(**saved["params"])
    agent.online.load_state_dict(saved["online"])
    agent.target.load_state_dict(saved["target"])
    agent.optimizer.load_state_dict(saved["optimizer"])
    agent.memory.load_state(saved["memory"])


def _check_format(state: Any, source: str = "checkpoint") -> None:
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{source}: not a game checkpoint")
    if state.get("version") != CHECKPOINT_VERSION:
        raise ValueError(
            f"{source}: checkpoint version {state.get('version')!r}, this code reads {CHECKPOINT_VERSION}"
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
