"""The headless solver: ``python -m core solve INSTANCE --algo ... --seed N --out result.json``.

``load_instance`` turns "paper", a scenario JSON or a GTSPLIB file into a ``Scenario``; ``solve`` runs one
algorithm on it and returns its ``RouteResult`` (whose document the CLI writes, the experiments collect and
the exporters read).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from core.algorithms import algorithm
from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario, ScenarioError, paper_scenario
from core.model.wind import in_wind
from core.results import RouteResult


def load_instance(instance: str, seed: int = 0) -> Scenario:
    """``"paper"`` (the generated default scenario for ``seed``), a GTSPLIB (``.gtsp``) file or a scenario
    JSON file; a bad one raises ``ScenarioError`` (a ValueError) in one line."""
    if instance == "paper":
        return paper_scenario(seed)
    path = Path(instance)
    if not path.exists():
        raise ScenarioError(f"{instance}: no such file (give 'paper', a scenario .json or a GTSPLIB .gtsp)")
    if path.is_dir():
        raise ScenarioError(f"{instance}: is a folder, not an instance file")
    if path.suffix.lower() in (".gtsp", ".tsp"):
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
) -> RouteResult:
    """Run ``algo`` on ``scenario`` and return its result (``to_dict()`` is the result document).

    Args:
        epochs: NOP epoch budget (default Table 1's 4000).
        time_limit_s: wall-clock limit; for ``reference`` the PyVRP search time (default 10 s).
        progress: optional listener called with every ``Snapshot`` (a progress bar).
        keep_history: include the per-epoch history columns in the result.
        run_dir: record the run (config, history, best, checkpoints) in a new folder under this one
            (``core.runs.recorder``); the result then names it in ``run_dir``. RL algorithms only.
        checkpoint_every: epochs between the recorded run's checkpoints (default ``core.runs.recorder``').
    """
    spec = algorithm(algo)
    uav = uav or UavParams()
    scenario = in_wind(scenario, uav)  # planning lengths in the scenario's wind (core.model.wind)
    if run_dir is not None and not spec.is_rl:
        raise ValueError(f"a recorded run (--run-dir) needs an RL algorithm, not {algo!r}")
    t0 = time.perf_counter()
    game = game or algorithm(algo).game_params()

    def route(heads: np.ndarray, order: np.ndarray, length: float) -> RouteResult:
        """The result of a route found without a game (zero-shot or reference)."""
        return RouteResult.from_route(
            scenario,
            uav,
            algo,
            seed,
            heads,
            order,
            length,
            instance=instance,
            wall_s=time.perf_counter() - t0,
            uavs=game.uavs,
            objective=game.objective,
            sensor_weight=game.sensor_weight,
        )

    if spec.kind == "zero-shot":
        from core.agents.attention_nop import zero_shot, zero_shot_rounds
        from core.routing.objective import RouteObjective

        mask = RouteObjective(scenario, uav, game).mask
        rounds = zero_shot_rounds(scenario.num_clusters)
        heads, order, length, _ = zero_shot(scenario, candidates=mask, max_rounds=rounds)
        return route(heads, order, length)
    if not spec.is_rl:
        heads, order, length = reference_route(scenario, uav, game, time_limit_s or 10.0, seed)
        return route(heads, order, length)
    from core.game.game import StackelbergGame

    if epochs is not None:
        game = dataclasses.replace(game, nop_epochs=epochs)
    chp = spec.game_chp()
    nop = spec.nop_defaults()
    if lr_nop is not None:
        nop = dataclasses.replace(nop, learning_rate=lr_nop)
    if lr_chp is not None:
        chp = dataclasses.replace(chp, learning_rate=lr_chp)
    g = StackelbergGame(scenario, algo, seed, uav=uav, game=game, chp=chp, nop=nop)
    if progress is not None:
        g.subscribe(progress)
    recorded = None
    if run_dir is None:
        g.run(time_limit_s=time_limit_s)
    else:
        from core.runs.recorder import RunRecorder

        options = {} if checkpoint_every is None else {"checkpoint_every": checkpoint_every}
        with RunRecorder.create(run_dir, g, instance=instance, **options) as recorder:
            g.run(time_limit_s=time_limit_s)
        recorded = str(recorder.run_dir)
    result = RouteResult.from_game(g, instance=instance, wall_s=time.perf_counter() - t0)
    history = g.result().history.as_dict() if keep_history else None
    return dataclasses.replace(result, run_dir=recorded, history=history)


def reference_route(
    scenario: Scenario, uav: UavParams, game: GameParams, time_limit_s: float, seed: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """The classical reference's route (heads, order, tour length) for the game's objective.

    PyVRP's single tour (``core.routing.reference``) among the radio-range candidates, with the sensor term
    (``--sensor-weight``) folded into its edges; then, for ``--objective makespan`` with M > 1 UAVs, the
    bisection on the routes' duration limit (``core.routing.makespan_reference``), otherwise, when the tour
    needs more than one battery or the scenario has launch sites, PyVRP with the usable battery as every
    route's duration limit and a depot per site (``core.routing.sortie_reference``), each searching
    ``time_limit_s``; the lower-cost route is kept (``RouteObjective``: the sorties' energy, the makespan for
    M UAVs, the sensor term). The makespan bisection plans from the base alone: with launch sites the makespan
    reference is the single tour, split by the exact DP.
    """
    from core.routing.makespan_reference import solve_makespan_reference
    from core.routing.objective import RouteObjective
    from core.routing.reference import solve_reference
    from core.routing.sortie_reference import solve_sortie_reference

    objective = RouteObjective(scenario, uav, game)
    scenario = objective.scenario  # in its wind
    mask = objective.mask if objective.restricted else None
    node_j = None if objective.sensor_j is None else objective.weight * objective.sensor_j
    tour = solve_reference(
        scenario, time_limit_s=time_limit_s, seed=seed, candidates=mask, node_cost=objective.node_cost_m
    )
    best = (
        objective.cost(tour.heads, tour.order, tour.tour_length),
        tour.heads,
        tour.order,
        tour.tour_length,
    )
    other = None
    if scenario.has_base and objective.kind == "makespan" and scenario.num_sites == 1:
        other = solve_makespan_reference(
            scenario, uav, objective.uavs, mask, time_limit_s=time_limit_s, seed=seed, node_cost_j=node_j
        )
    elif scenario.has_base and objective.kind == "energy" and not objective.fits_one_flight(tour.tour_length):
        try:
            other = solve_sortie_reference(
                scenario, uav, candidates=mask, time_limit_s=time_limit_s, seed=seed, node_cost_j=node_j
            )
        except ValueError:  # a cluster out of reach on one battery: no feasible sorties exist
            other = None
    if other is not None:
        length = scenario.tour_length(other.heads, other.order)
        cost = objective.cost(other.heads, other.order, length)
        if cost < best[0]:
            best = (cost, other.heads, other.order, length)
    return best[1], best[2], best[3]
