"""The headless solver: ``python -m core solve INSTANCE --algo ... --seed N --out result.json``.

``load_instance`` turns "paper", a scenario JSON or a GTSPLIB file into a ``Scenario``; ``solve`` runs one
algorithm on it and returns the result document (the JSON the CLI writes, the experiments collect and the
exporters read).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np

from core.game.events import route_energy
from core.model.params import GameParams, UavParams, chp_defaults, nop_defaults
from core.model.scenario import Scenario, ScenarioError, paper_scenario

RL_ALGORITHMS = ("gf-dqn", "gf-dueling", "dqn", "dueling")
ALGORITHM_CHOICES = (*RL_ALGORITHMS, "reference")


def load_instance(instance: str, seed: int = 0) -> Scenario:
    """``"paper"`` (the generated default scenario for ``seed``), a ``.gtsp`` file or a scenario JSON file."""
    if instance == "paper":
        return paper_scenario(seed)
    path = Path(instance)
    if not path.exists():
        raise ScenarioError(f"{instance}: no such file (give 'paper', a scenario .json or a GTSPLIB .gtsp)")
    if path.is_dir():
        raise ScenarioError(f"{instance}: is a folder, not an instance file")
    if path.suffix.lower() == ".gtsp":
        from core.model.gtsplib import read_gtsp

        return read_gtsp(path)
    return Scenario.load(path)


def torch_threads(n: int) -> None:
    """Small networks run fastest on one thread; experiments run one process per core."""
    import torch

    torch.set_num_threads(n)


def solve(
    scenario: Scenario,
    algo: str,
    seed: int = 0,
    *,
    instance: str = "",
    epochs: int | None = None,
    time_limit_s: float | None = None,
    uav: UavParams | None = None,
    game: GameParams | None = None,
    lr_nop: float | None = None,
    lr_chp: float | None = None,
    progress=None,
    keep_history: bool = False,
    run_dir: str | Path | None = None,
    checkpoint_every: int | None = None,
) -> dict[str, Any]:
    """Run ``algo`` on ``scenario`` and return the result document.

    Args:
        epochs: NOP epoch budget (default Table 1's 4000).
        time_limit_s: wall-clock limit; for ``reference`` the PyVRP search time (default 10 s).
        progress: optional listener called with every ``Snapshot`` (a progress bar).
        keep_history: include the per-epoch history columns in the document.
        run_dir: record the run (config, history, best, checkpoints) in a new folder under this one
            (``core.runs.recorder``); the document then names it in ``run_dir``. RL algorithms only.
        checkpoint_every: epochs between the recorded run's checkpoints (default ``core.runs.recorder``').
    """
    uav = uav or UavParams()
    if run_dir is not None and algo not in RL_ALGORITHMS:
        raise ValueError(f"a recorded run (--run-dir) needs an RL algorithm, not {algo!r}")
    t0 = time.perf_counter()
    if algo == "reference":
        from core.game.reference import solve_reference

        ref = solve_reference(scenario, time_limit_s=time_limit_s or 10.0, seed=seed)
        heads, order, tour_length = ref.heads, ref.order, ref.tour_length
        extra: dict[str, Any] = {"epochs": 0, "equilibrium": False}
    elif algo in RL_ALGORITHMS:
        from core.game.game import ALGORITHMS, StackelbergGame

        game = game or GameParams()
        if epochs is not None:
            game = dataclasses.replace(game, nop_epochs=epochs)
        dueling = ALGORITHMS[algo][1]
        chp = chp_defaults(dueling)
        nop = nop_defaults(dueling)
        if lr_nop is not None:
            nop = dataclasses.replace(nop, learning_rate=lr_nop)
        if lr_chp is not None:
            chp = dataclasses.replace(chp, learning_rate=lr_chp)
        g = StackelbergGame(scenario, algo, seed, uav=uav, game=game, chp=chp, nop=nop)
        if progress is not None:
            g.subscribe(progress)
        if run_dir is None:
            res = g.run(time_limit_s=time_limit_s)
        else:
            from core.runs.recorder import RunRecorder

            options = {} if checkpoint_every is None else {"checkpoint_every": checkpoint_every}
            with RunRecorder.create(run_dir, g, instance=instance, **options) as recorder:
                res = g.run(time_limit_s=time_limit_s)
        heads, order, tour_length = res.heads, res.order, res.tour_length
        extra = game_summary(g)
        if run_dir is not None:
            extra["run_dir"] = str(recorder.run_dir)
        if keep_history:
            extra["history"] = res.history.as_dict()
    else:
        raise ValueError(f"algo must be one of {ALGORITHM_CHOICES}, got {algo!r}")
    return result_document(
        scenario,
        uav,
        algo,
        seed,
        heads,
        order,
        tour_length,
        instance=instance,
        wall_s=time.perf_counter() - t0,
        extra=extra,
    )


def result_document(
    scenario: Scenario,
    uav: UavParams,
    algo: str,
    seed: int,
    heads: np.ndarray,
    order: np.ndarray,
    tour_length: float,
    *,
    instance: str = "",
    wall_s: float = 0.0,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The result document of one route: (K,) ``heads`` (node indices) visited in ``order`` (clusters)."""
    ids = scenario.node_ids
    tour = [int(ids[h]) for h in np.asarray(heads)[np.asarray(order)]]
    doc = {
        "instance": instance or scenario.name,
        "algo": algo,
        "seed": seed,
        "heads": [int(ids[h]) for h in heads],
        "cluster_ids": [int(c) for c in scenario.cluster_ids],
        "order": [int(scenario.cluster_ids[c]) for c in order],
        "tour": tour,
        "tour_length": float(tour_length),
        "flight_length_m": float(scenario.flight_length(heads, order)),
        "energy_j": float(route_energy(scenario, uav, tour_length)),
        "wall_s": wall_s,
        **(extra or {}),
        "uav": dataclasses.asdict(uav),
        "scenario": None if scenario.distance == "explicit" else scenario.to_dict(),
    }
    doc.setdefault("epochs", 0)
    return doc


def game_summary(game) -> dict[str, Any]:
    """The training figures of a ``StackelbergGame`` that a result document carries besides the route."""
    res = game.result()
    return {
        "epochs": res.epochs,
        "chp_epochs": res.chp_epochs,
        "nop_epochs": res.nop_epochs,
        "rounds": res.rounds,
        "equilibrium": bool(res.equilibrium),
        "equilibria": res.equilibria,
        "env_steps": res.env_steps,
        "train_wall_s": res.wall_s,
        "local_search": game.params.local_search,
        "restart_at_equilibrium": game.params.restart_at_equilibrium,
        "learning_rate_nop": game.nop.params.learning_rate,
        "learning_rate_chp": game.chp.params.learning_rate if game.chp is not None else None,
    }


def game_document(game, *, instance: str = "", wall_s: float | None = None) -> dict[str, Any]:
    """The result document of the best route a game has found so far (its training wall time by default)."""
    res = game.result()
    return result_document(
        game.scenario,
        game.uav,
        game.algo,
        game.seed,
        res.heads,
        res.order,
        res.tour_length,
        instance=instance,
        wall_s=res.wall_s if wall_s is None else wall_s,
        extra=game_summary(game),
    )
