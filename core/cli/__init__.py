"""The headless command line: ``python -m core {solve,resume,runs,experiment,import,export,pretrain} ...``
(installed as ``uav-wsn``).

Each sub-command lives in its own module that exposes ``register(subparsers)``; the handler it sets
(``set_defaults(handler=fn)``) returns the exit code. Errors a user can cause raise ``CliError``
(or ``ValueError`` / ``OSError``) and end as one line on stderr with exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from core.cli.args import CliError, OneLineParser

SUBCOMMAND_MODULES = (
    "core.cli.solve",
    "core.cli.runs",
    "core.cli.experiment",
    "core.cli.missions",
    "core.cli.pretrain",
)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="python -m core", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (CliError, ValueError, OSError) as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"error: {msg}", file=sys.stderr)
        return 2
