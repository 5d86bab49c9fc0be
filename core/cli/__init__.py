"""The headless command line: ``python -m core
{solve,resume,runs,replay,experiment,import,export,pretrain} ...`` (installed as ``uav-wsn``).

Each sub-command lives in its own module that exposes ``register(subparsers)``; the handler it sets
(``set_defaults(handler=fn)``) returns the exit code. Errors a user can cause raise ``CliError``
(or ``ValueError`` / ``OSError``) and end as one line on stderr with exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from core.cli.args import CliError, OneLineParser

SUBCOMMAND_MODULES = (
    "core.cli.solve",
    "core.cli.runs",
    "core.cli.experiment",
    "core.cli.missions",
    "core.cli.pretrain",
)


def build_parser() -> argparse.ArgumentParser:
    """Every sub-command's options; the usage line names the program as it was started."""
    started_as = Path(sys.argv[0]).name
    prog = "python -m core" if started_as in ("__main__.py", "-c", "") else started_as
    parser = OneLineParser(
        prog=prog,
        description="The headless command line: "
        "solve, resume, runs, replay, experiment, import, export, pretrain.",
    )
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
