"""Watch the CHP/NOP Stackelberg game train in a live 3D browser dashboard, tweak it while it runs.

    python run_dashboard.py                      # the paper's setting, open the printed URL
    python run_dashboard.py --scenario my.json --algo gf-dqn --no-train
    python run_dashboard.py --resume runs/20250101-120000-gf-dueling-seed0   # go on with a recorded run

``python run_dashboard.py``, ``python -m dashboard`` and the installed ``uav-wsn-dashboard`` all run
``main`` here. Every game is recorded as a run folder under --runs-root (``core.runs``) unless --no-record.

The dashboard binds 127.0.0.1 unless --host says otherwise; it never opens a public share URL.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from core.algorithms import GAME_ALGORITHMS, algorithm
from core.cli.args import OneLineParser, add_game_options, add_no_fly_options, add_wind_options, wind_of
from core.model.params import GameParams, UavParams


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The options (``prog``: the name in the usage line; default: how the program was started)."""
    parser = OneLineParser(
        prog=prog,
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--port",
        type=int,
        default=8080,
        help="port to serve on; if it is busy the next free one is used (the URL printed is right)",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="interface to bind. Anything but 127.0.0.1 (e.g. 0.0.0.0) exposes the dashboard, "
        "with its controls, to everyone who can reach this machine",
    )
    parser.add_argument(
        "--control-token",
        metavar="TOKEN",
        help="only pages that type TOKEN (their Presenter folder) can change the run, the scenario or the "
        "files; the others watch. Default: none on 127.0.0.1, a generated one (printed) with --host",
    )
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        help="a scenario JSON (the core's format) or a GTSPLIB .gtsp file; default: the paper's "
        "setting (200 sensors, 20 clusters, 7 km x 2 km) generated from --scenario-seed",
    )
    parser.add_argument("--scenario-seed", type=int, default=0, help="seed of the generated default scenario")
    add_wind_options(parser)
    add_no_fly_options(parser)
    add_game_options(
        parser,
        GAME_ALGORITHMS,
        default_algo=GAME_ALGORITHMS[0],
        epochs=GameParams().nop_epochs,
        rounds=GameParams().rounds,
    )
    parser.add_argument(
        "--no-train",
        action="store_true",
        help="open the dashboard without training; press Start in the Run tab",
    )
    parser.add_argument(
        "--runs-root",
        metavar="DIR",
        default="runs",
        help="record every game as a run folder (config, history, best route, checkpoint) under DIR; "
        "the Runs tab lists them and resumes a stopped one",
    )
    parser.add_argument(
        "--no-record", action="store_true", help="write no run folders (the Runs tab stays empty)"
    )
    parser.add_argument(
        "--resume",
        metavar="RUN_DIR",
        help="start by resuming this run folder from its last checkpoint (its own scenario, algorithm "
        "and parameters; --scenario, --wind, --no-fly, --algo, --seed, --epochs and --rounds are then "
        "ignored)",
    )
    parser.add_argument(
        "--fps",
        type=float,
        default=10.0,
        help="scene refreshes per second (route, sinks, the flying UAV); lower it when the "
        "browser has no GPU",
    )
    parser.add_argument(
        "--no-uav",
        action="store_true",
        help="open pages with the UAV model hidden (tick 'UAV model' in a page's View tab to show it)",
    )
    parser.add_argument(
        "--fly-uav",
        action="store_true",
        help="open pages with the UAV model flying along the route (default: it waits at the route's "
        "start; a page's View tab can fly it). Each of its moves makes the browser redraw the scene: "
        "free with a GPU, but in a browser without one that takes about a core and slows its answers "
        "to clicks several times",
    )
    parser.add_argument(
        "--training-nice",
        type=int,
        default=10,
        metavar="N",
        help="raise the training thread's nice value by N (Linux; 0-19): it then yields the CPU to a "
        "browser on the same machine whenever they compete, so clicks are answered at once, and trains "
        "at full speed otherwise; 0 keeps the process's priority",
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=max(1, (os.cpu_count() or 2) - 1),
        help="torch intra-op threads of the training thread; the default leaves one core to "
        "the server and a local browser",
    )
    return parser


def flown_scenario(scenario, args: argparse.Namespace):
    """``scenario`` (None: the paper's setting from ``--scenario-seed``) in the wind of ``--wind`` /
    ``--wind-any`` and around the zones of ``--no-fly``, as ``python -m core solve`` applies them. A wind the
    default UAV cannot fly in, or a zone file that does not fit, raises ValueError in one line."""
    import dataclasses

    from core.missions.zones import with_no_fly
    from core.model.scenario import ScenarioError, paper_scenario
    from core.model.wind import WindError, in_wind

    if scenario is None:
        scenario = paper_scenario(args.scenario_seed)
    if args.no_fly is not None:
        scenario = with_no_fly(scenario, args.no_fly, args.no_fly_clearance)  # NoFlyFileError names the file
    wind = wind_of(args)
    if wind is not None:
        flag = "--wind-any" if wind.any_direction else "--wind"
        try:
            scenario = dataclasses.replace(scenario, wind=wind)
            in_wind(scenario, UavParams())  # the dashboard's UAV must hold its ground speed in it
        except (ScenarioError, WindError) as e:
            raise ValueError(f"{flag}: {e}") from None
    return scenario


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse the options, start the dashboard and serve until Ctrl-C; returns the exit code (2: bad input)."""
    args = build_parser(prog).parse_args(argv)
    try:
        game = algorithm(args.algo).game_params(
            nop_epochs=args.epochs, rounds=args.rounds, chp_network=args.chp
        )
        if args.port < 0 or args.port > 65535:
            raise ValueError(f"--port must be in 0..65535, got {args.port}")
        if args.fps <= 0:
            raise ValueError(f"--fps must be > 0, got {args.fps}")
        if not 0 <= args.training_nice <= 19:
            raise ValueError(f"--training-nice must be between 0 and 19, got {args.training_nice}")
        if args.torch_threads < 1:
            raise ValueError(f"--torch-threads must be >= 1, got {args.torch_threads}")
        token = args.control_token
        if token is not None:
            from dashboard.access import check_token

            token = check_token(token)
        resume = None
        if args.resume:
            from core.runs.catalogue import resumable_run

            resume = resumable_run(args.resume, label=f"--resume {args.resume}").path  # RunError in one line
        scenario = None
        if args.scenario:
            from core.solve import load_instance

            scenario = load_instance(args.scenario)
        if wind_of(args) is not None or args.no_fly is not None:
            scenario = flown_scenario(scenario, args)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    import torch

    torch.set_num_threads(args.torch_threads)
    from dashboard.app import LOCALHOST, DashboardApp, DashboardConfig, scenario_summary

    if args.host != LOCALHOST:
        if token is None:
            from dashboard.access import new_token

            token = new_token()
        print(
            f"WARNING: binding {args.host}: the dashboard is exposed to the network. Pages watch only "
            "until the control token is typed into their Presenter folder. Use the default "
            f"--host {LOCALHOST} unless you mean it.",
            file=sys.stderr,
        )
    app = DashboardApp(
        DashboardConfig(
            host=args.host,
            port=args.port,
            scenario=scenario,
            scenario_seed=args.scenario_seed,
            algo=args.algo,
            seed=args.seed,
            game=game,
            autostart=not args.no_train,
            scene_hz=args.fps,
            uav_hz=args.fps,
            show_uav=not args.no_uav,
            fly_uav=args.fly_uav,
            training_nice=args.training_nice,
            runs_root=None if args.no_record else Path(args.runs_root),
            resume_from=resume,
            control_token=token,
        )
    )
    if resume is not None:
        print(f"resuming {resume}" + (" (press Start)" if args.no_train else ""))
    else:
        label = algorithm(args.algo).label
        print(
            f"{scenario_summary(app.settings.scenario)}; {label}, seed {args.seed}, "
            f"{args.epochs} NOP epochs" + (" (press Start)" if args.no_train else "")
        )
    if not args.no_record:
        print(f"Recording runs under {Path(args.runs_root).resolve()}")
    if token is not None:
        print(f"Control token: {token}   (type it into a page's Presenter folder to control the run)")
    print(f"Dashboard: {app.url}   (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("stopping", file=sys.stderr)
    finally:
        app.close()
    return 0
