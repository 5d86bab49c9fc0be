"""argparse number types and the user-input error shared by every sub-command."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from core.algorithms import algorithm
from core.model.params import CHP_NETWORKS, UavParams
from core.model.wind import Wind, WindError


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr with exit code 2, like every other input error
    (argparse's own prints the whole usage first)."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: error: {message}\n")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return v


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (0 < v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return v


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (0 <= v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return v


def percent(text: str) -> float:
    """argparse type: a percentage in [0, 100)."""
    v = nonnegative_float(text)
    if v >= 100:
        raise argparse.ArgumentTypeError(f"must be below 100, got {text}")
    return v


def wind_type(text: str) -> Wind:
    """argparse type of ``--wind``: SPEED,FROM_DEG."""
    try:
        return Wind.parse(text)
    except WindError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def wind_any_type(text: str) -> Wind:
    """argparse type of ``--wind-any``: SPEED."""
    try:
        return Wind.parse_any(text)
    except WindError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_wind_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--wind SPEED,FROM_DEG`` and ``--wind-any SPEED`` (one of them; default: the scenario's own wind,
    none for a generated one)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--wind",
        type=wind_type,
        default=None,
        metavar="SPEED,FROM_DEG",
        help="fly in a steady wind: speed in m/s and the direction it blows from, degrees clockwise from "
        "north as in weather reports (e.g. 8,270: 8 m/s from the west); every leg is priced at its "
        "airspeed (docs/model-notes.md, note 33); default: the scenario's own wind, or still air",
    )
    group.add_argument(
        "--wind-any",
        type=wind_any_type,
        default=None,
        metavar="SPEED",
        help="plan for a wind of up to SPEED m/s from any direction: each leg priced at its worst heading",
    )


def wind_of(args: argparse.Namespace) -> Wind | None:
    """The wind ``--wind`` or ``--wind-any`` gave (None: neither)."""
    return args.wind if args.wind is not None else args.wind_any


def battery_uav(args: argparse.Namespace) -> UavParams:
    """The default UAV with ``--battery-wh`` and ``--reserve`` applied where given."""
    changes = {}
    if args.battery_wh is not None:
        changes["battery_wh"] = args.battery_wh
    if args.reserve is not None:
        changes["reserve_percent"] = args.reserve
    return UavParams(**changes)


def add_game_options(
    parser: argparse.ArgumentParser,
    algos: Sequence[str],
    *,
    default_algo: str | None = None,
    algo_help: str | None = None,
    seed_help: str = "seed of the game (networks, exploration)",
    epochs: int | None = None,
    rounds: int | None = None,
) -> None:
    """``--algo``, ``--seed``, ``--epochs``, ``--rounds`` and ``--chp``, as ``solve`` and the dashboard take
    them.

    Args:
        algos: the ``--algo`` choices.
        default_algo: None: ``--algo`` is required.
        algo_help: the ``--algo`` help (default: every choice with its label).
        seed_help: what the seed seeds, for the help.
        epochs, rounds: defaults of ``--epochs`` / ``--rounds`` (None: the algorithm's own, Table 1).
    """
    parser.add_argument(
        "--algo",
        required=default_algo is None,
        default=default_algo,
        choices=tuple(algos),
        help=algo_help or "; ".join(f"{a}: {algorithm(a).label}" for a in algos),
    )
    parser.add_argument("--seed", type=int, default=0, help=f"{seed_help} (default: %(default)s)")
    budgets = (
        ("--epochs", epochs, "the NOP's epoch budget over the whole game", "4000, Table 1"),
        ("--rounds", rounds, "game rounds, each a CHP phase and a NOP phase", "5"),
    )
    for flag, default, what, table_default in budgets:
        shown = table_default if default is None else "%(default)s"
        parser.add_argument(flag, type=positive_int, default=default, help=f"{what} (default: {shown})")
    parser.add_argument(
        "--chp",
        choices=CHP_NETWORKS,
        default="paper",
        help="the CHP's network: paper (section 4.1, the default) or map (gf-attention only: one small "
        "network shared by all clusters that scores each candidate sink from local map features, its size "
        "independent of K; docs/model-notes.md, note 35)",
    )


def add_no_fly_options(parser: argparse.ArgumentParser) -> None:
    """``--no-fly FILE`` and ``--no-fly-clearance M``, as ``solve`` and ``import`` both take them."""
    parser.add_argument(
        "--no-fly",
        default=None,
        metavar="FILE",
        help="GeoJSON FeatureCollection of Polygon / MultiPolygon no-fly zones ([lon, lat] for a "
        "geo-referenced scenario, metres in its frame for a metric one): legs fly around them, and a "
        "sensor inside one is never a sink",
    )
    parser.add_argument(
        "--no-fly-clearance",
        type=nonnegative_float,
        default=2.0,
        metavar="M",
        help="how far every leg keeps from a no-fly zone, in m (default %(default)s)",
    )


class CliError(Exception):
    """A problem with the user's input; the message is printed as one line."""
