"""The ``planarlines`` commands that run without a window: an explicit table.

Each command family has a module with an ``add_*`` function that adds its subparser and a
``cmd_*`` function that runs it: :mod:`app.cli.rationalize` (P+PQ, Section 2, and ``example``),
:mod:`app.cli.funicular` (``funicular`` and ``formfind``, Section 3), :mod:`app.cli.pp90`
(``wunderlich`` and ``propagate``, Section 4), :mod:`app.cli.optimize` (Section 5), :mod:`app.cli.fabricate` (beams, panels, nodes, DXF, 3dm), :mod:`app.cli.shading` (Fig. 22) and
:mod:`app.cli.bench`.  The window's command ``gui`` joins them in :mod:`app.main`, the only place
that knows both; nothing here imports Qt or :mod:`app.gui`.

Exit codes: 0 success; 2 bad input (one line on stderr naming the problem, no traceback);
1 internal failure.  Set ``PLANARLINES_DEBUG=1`` to get tracebacks of internal failures (and
the warnings that the program otherwise keeps off stderr).  What sizes of result the commands
accept is in :mod:`app.cli.limits`.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from app.cli import bench, fabricate, funicular, optimize, pp90, rationalize, shading
from app.cli.args import Parser
from solver import __version__
from solver.core.errors import InputError, SolverError

__all__ = ["COMMANDS", "Command", "build_parser", "main"]


@dataclass(frozen=True)
class Command:
    """A subcommand: ``add(subparsers)`` adds its parser, ``run(args)`` runs it (exit code)."""

    add: Callable[[argparse._SubParsersAction], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {
    "example": Command(rationalize.add_example, rationalize.cmd_example),
    "rationalize": Command(rationalize.add_rationalize, rationalize.cmd_rationalize),
    "formfind": Command(funicular.add_formfind, funicular.cmd_formfind),
    "funicular": Command(funicular.add_funicular, funicular.cmd_funicular),
    "wunderlich": Command(pp90.add_wunderlich, pp90.cmd_wunderlich),
    "propagate": Command(pp90.add_propagate, pp90.cmd_propagate),
    "optimize": Command(optimize.add_optimize, optimize.cmd_optimize),
    "fabricate": Command(fabricate.add_fabricate, fabricate.cmd_fabricate),
    "shading": Command(shading.add_shading, shading.cmd_shading),
    "bench": Command(bench.add_bench, bench.cmd_bench),
}


def build_parser(commands: Mapping[str, Command] = COMMANDS) -> argparse.ArgumentParser:
    parser = Parser(
        prog="planarlines",
        description="Quad meshes with planar parameter lines "
        "(P+PQ, P+F, PP+90) for gridshells, roofs and facades.",
    )
    parser.add_argument("--version", action="version", version=f"planarlines {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for command in commands.values():
        command.add(sub)
    return parser


def main(
    argv=None,
    *,
    commands: Mapping[str, Command] = COMMANDS,
    default: str | None = None,
    quiet_warnings: bool | None = None,
) -> int:
    """Run the command line ``argv``; with no command, ``default`` (or print the help).

    With ``quiet_warnings`` numpy's RuntimeWarnings (an overflow on the way to an error that
    is reported anyway) and the libraries' FutureWarnings are ignored, so that stderr holds
    only the program's own lines.  By default that is so when ``argv`` is None (the program
    run from the command line) unless ``PLANARLINES_DEBUG`` is set; a caller that passes
    ``argv`` (a script, a test) keeps its own warning filters.
    """
    if quiet_warnings is None:
        quiet_warnings = argv is None and not os.environ.get("PLANARLINES_DEBUG")
    argv = sys.argv[1:] if argv is None else list(argv)
    with warnings.catch_warnings():
        if quiet_warnings:
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.simplefilter("ignore", FutureWarning)
        return _run(argv, commands, default)


def _run(argv: list[str], commands: Mapping[str, Command], default: str | None) -> int:
    """:func:`main` under its warning filters: the command's exit code."""
    try:
        parser = build_parser(commands)
        args = parser.parse_args(argv)
        if args.command is None:
            if default is None:
                parser.print_help()
                return 0
            args = parser.parse_args([default])
        return int(commands[args.command].run(args) or 0)
    except InputError as exc:
        message = " ".join(str(exc).splitlines())  # one line, whatever the message holds
        print(f"planarlines: error: {message}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output was piped into a program that stopped reading
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        except OSError:
            pass
        return 0
    except KeyboardInterrupt:
        print("planarlines: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal failure: say so in one line, exit 1
        if os.environ.get("PLANARLINES_DEBUG"):
            raise
        kind = (
            "solver failure"
            if isinstance(exc, SolverError)
            else f"internal error ({type(exc).__name__})"
        )
        print(f"planarlines: {kind}: {exc} (set PLANARLINES_DEBUG=1 for details)", file=sys.stderr)
        return 1
