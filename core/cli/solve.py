"""``python -m core solve INSTANCE --algo ... --seed N --out result.json``: the CLI face of ``core.solve``."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from core.algorithms import ALGORITHMS, algorithm
from core.atomic import write_text_atomic
from core.cli.args import (
    add_game_options,
    add_no_fly_options,
    add_wind_options,
    battery_uav,
    nonnegative_float,
    percent,
    positive_float,
    positive_int,
    wind_of,
)
from core.game.events import Snapshot
from core.missions.routes import homing_line, sorties_from_result
from core.missions.zones import with_no_fly
from core.model.radio import sink_candidates
from core.model.scenario import Scenario, ScenarioError
from core.model.sorties import cluster_reach
from core.solve import load_instance, solve, torch_threads


class ProgressBar:
    """A tqdm bar over NOP epochs, fed by game snapshots (a listener)."""

    def __init__(self, total: int, label: str) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=total, desc=label, unit="epoch", file=sys.stderr, dynamic_ncols=True)
        self._last = 0

    def __call__(self, snap: Snapshot) -> None:
        if snap.nop_epochs > self._last:
            self._bar.update(snap.nop_epochs - self._last)
            self._last = snap.nop_epochs
        where = f"finish kick {snap.finish[0] + 1}/{snap.finish[1]}" if snap.finish else f"{snap.partner}"
        self._bar.set_postfix_str(
            f"round {snap.round} {where} best {snap.best_energy_j:,.0f} J", refresh=snap.finish is not None
        )

    def close(self) -> None:
        self._bar.close()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve",
        help="solve one instance with one algorithm",
        description="Solve one instance and write the result JSON.",
    )
    p.add_argument(
        "instance",
        help="'paper' (the generated paper scenario for --seed), a scenario .json, or a GTSPLIB .gtsp file",
    )
    add_game_options(
        p,
        tuple(ALGORITHMS),
        algo_help="gf-dqn / gf-dueling: the CHP/NOP game; dqn / dueling: the NOP on the central nodes "
        "(the paper's baselines); gf-attention: the game with the pretrained attention NOP fine-tuned per "
        "phase; attention: that policy with no training (zero-shot); reference: PyVRP near-optimal route",
        seed_help="random seed of the game and of the generated 'paper' scenario",
    )
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="S",
        help="wall-clock limit in seconds (reference: PyVRP search time, default 10)",
    )
    p.add_argument("--lr-nop", type=positive_float, default=None, help="NOP learning rate (default Table 1)")
    p.add_argument("--lr-chp", type=positive_float, default=None, help="CHP learning rate (default 0.001)")
    p.add_argument(
        "--nop-reward",
        choices=("negative_distance", "paper"),
        default=None,
        help="NOP reward: -d / mean leg (default) or eq (12) P_flight / d",
    )
    p.add_argument(
        "--no-local-search",
        action="store_true",
        help="the learners alone: no 2-opt/Or-opt or exact-sink polishing (Model note 15); gf-attention's "
        "CHP then looks ahead by the NOP's learned reply (Model note 29)",
    )
    p.add_argument(
        "--stop-at-equilibrium",
        action="store_true",
        help="end at the first Nash equilibrium instead of playing on from a perturbed copy",
    )
    p.add_argument(
        "--paper-method",
        action="store_true",
        help="both of the above, on the paper's one-flight energy (eq 1) instead of the battery sorties': "
        "the method exactly as the paper describes it",
    )
    p.add_argument("--threads", type=positive_int, default=1, help="torch threads (default 1)")
    p.add_argument("--history", action="store_true", help="include the per-epoch history in the result")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, help="result JSON path (default: print a summary only)")
    p.add_argument(
        "--run-dir",
        default=None,
        metavar="DIR",
        help="record the run in a new folder under DIR (config, history, best route, checkpoints); "
        "continue a killed run with `python -m core resume DIR/<run>`",
    )
    p.add_argument(
        "--checkpoint-every",
        type=positive_int,
        default=None,
        metavar="N",
        help="epochs between checkpoints of a recorded run (default 200)",
    )
    b = p.add_argument_group("battery, fleet and sensors")
    b.add_argument(
        "--battery-wh",
        type=positive_float,
        default=None,
        metavar="WH",
        help="energy of one UAV battery in Wh (default 129.96: DJI TB48D; docs/model-notes.md, note 18); a "
        "route that needs more flies as several sorties, each from the base or a launch site and back",
    )
    b.add_argument(
        "--reserve",
        type=percent,
        default=None,
        metavar="PCT",
        help="share of the battery never planned for, in %% (default 20)",
    )
    b.add_argument(
        "--uavs", type=positive_int, default=1, metavar="M", help="UAVs flying the sorties in parallel"
    )
    b.add_argument(
        "--objective",
        choices=("energy", "makespan"),
        default="energy",
        help="what the sorties minimise with several UAVs: total energy (default) or the longest flight",
    )
    b.add_argument(
        "--radio-range",
        type=positive_float,
        default=None,
        metavar="M",
        help="sensor radio range in m: a sink must reach every member of its cluster (default unlimited)",
    )
    b.add_argument(
        "--sensor-weight",
        type=nonnegative_float,
        default=0.0,
        metavar="W",
        help="weight of the sensors' radio energy per round in the route's cost (default 0: the paper's "
        "objective, the UAV's energy alone)",
    )
    add_wind_options(b)
    add_no_fly_options(b)
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    scenario = load_instance(args.instance, args.seed)
    if wind_of(args) is not None:
        try:
            scenario = dataclasses.replace(scenario, wind=wind_of(args))
        except ScenarioError as e:
            raise ValueError(f"--wind: {e}") from None
    if args.no_fly is not None:
        scenario = with_no_fly(scenario, args.no_fly, args.no_fly_clearance)
    torch_threads(args.threads)
    changes = {
        "uavs": args.uavs,
        "objective": args.objective,
        "radio_range_m": args.radio_range,
        "sensor_weight": args.sensor_weight,
        "chp_network": args.chp,
    }
    uav = battery_uav(args)
    if args.rounds is not None:
        changes["rounds"] = args.rounds
    if args.nop_reward is not None:
        changes["nop_reward"] = args.nop_reward
    if args.no_local_search or args.paper_method:
        changes["local_search"] = False
    if args.stop_at_equilibrium or args.paper_method:
        changes["restart_at_equilibrium"] = False
    if args.paper_method:
        changes["battery_sorties"] = False
    game = algorithm(args.algo).game_params(**changes)  # its defaults follow the switches (notes 28-29)
    bar = None
    if algorithm(args.algo).is_rl and not args.quiet and sys.stderr.isatty():
        bar = ProgressBar(args.epochs or game.nop_epochs, args.algo)
    try:
        result = solve(
            scenario,
            args.algo,
            args.seed,
            instance=args.instance,
            epochs=args.epochs,
            time_limit_s=args.time_limit,
            uav=uav,
            game=game,
            lr_nop=args.lr_nop,
            lr_chp=args.lr_chp,
            progress=bar,
            keep_history=args.history,
            run_dir=args.run_dir,
            checkpoint_every=args.checkpoint_every,
        )
        doc = result.to_dict()
    finally:
        if bar is not None:
            bar.close()
    if args.out:
        write_text_atomic(args.out, json.dumps(doc, indent=1))
    n_eq = doc.get("equilibria", 0)
    eq = f" (Nash equilibrium{f', {n_eq} reached' if n_eq > 1 else ''})" if doc.get("equilibrium") else ""
    route = f"tour {doc['tour_length']:.6g}"
    if scenario.num_sites > 1:  # the base's tour is not what is flown: each sortie leaves its own site
        route = f"flown {sum(s.length_m for s in result.sorties):.6g} m"
    wind = scenario.wind
    if wind is not None and not wind.calm:
        route += f" in wind {wind.describe()}"
    print(
        f"{doc['instance']} {doc['algo']} seed {doc['seed']}: {route}, "
        f"energy {doc['energy_j']:,.0f} J ({result.battery_line}), "
        + (f"{result.sensor_line}, " if result.sensor_line else "")
        + f"{doc['epochs']} epochs{eq}, "
        f"{doc['wall_s']:.1f} s"
        + (f" -> {args.out}" if args.out else "")
        + (f" (run {doc['run_dir']})" if doc.get("run_dir") else "")
    )
    if scenario.has_base and scenario.distance != "explicit" and result.feasible:
        line = homing_line(sorties_from_result(doc, Scenario.from_dict(doc["scenario"]), uav))
        if line:
            print(line)
    if not result.feasible:
        reach = (
            cluster_reach(scenario, uav, sink_candidates(scenario, args.radio_range).mask).message(scenario)
            if scenario.has_base
            else ""
        )
        print(
            "warning: a sortie needs more than the usable battery (a sink out of reach and back); "
            "`export` refuses it unless --allow-over-battery" + (f"\nwarning: {reach}" if reach else ""),
            file=sys.stderr,
        )
    return 0
