"""argparse number types and the user-input error shared by every sub-command."""

from __future__ import annotations

import argparse

from core.model.params import UavParams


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


def battery_uav(args: argparse.Namespace) -> UavParams:
    """The default UAV with ``--battery-wh`` and ``--reserve`` applied where given."""
    changes = {}
    if args.battery_wh is not None:
        changes["battery_wh"] = args.battery_wh
    if args.reserve is not None:
        changes["reserve_percent"] = args.reserve
    return UavParams(**changes)


class CliError(Exception):
    """A problem with the user's input; the message is printed as one line."""
