"""What the commands share: an argument parser with one-line errors, and argument types."""

from __future__ import annotations

import argparse
import math
import time

from app.cli.limits import MAX_ITERATIONS, MAX_PLANES, MAX_WEIGHT
from solver.core.errors import InputError

__all__ = [
    "Parser",
    "add_plane_count_args",
    "add_convergence_args",
    "convergence_options",
    "non_negative_number",
    "positive_number",
    "stage_printer",
    "weights_arg",
    "whole_number_arg",
]


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(f"{self.prog}: {message}")


def weights_arg(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, eq, val = part.partition("=")
        if not eq:
            raise argparse.ArgumentTypeError(
                f"expected name=value pairs separated by commas, got {part!r}"
            )
        try:
            value = float(val)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{key.strip()!r} needs a number, got {val!r}"
            ) from None
        # a weight beyond MAX_WEIGHT makes the normal equations singular in floating point
        if not (math.isfinite(value) and 0.0 <= value <= MAX_WEIGHT):
            raise argparse.ArgumentTypeError(
                f"{key.strip()!r} must be a number from 0 to {MAX_WEIGHT:g}, got {val.strip()!r}"
            )
        out[key.strip()] = value
    return out


def whole_number_arg(low: int, high: int):
    """An argument type: a whole number from ``low`` to ``high`` (the limits of
    :mod:`app.cli.limits`), refused by argparse's one-line error otherwise."""

    def whole_number(text: str) -> int:
        shown = text if len(text) <= 24 else f"{text[:20]}... ({len(text)} characters)"
        try:
            value = int(text)
        except ValueError:  # also a string of more digits than Python converts
            raise argparse.ArgumentTypeError(f"expected a whole number, got {shown!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"expected a whole number from {low} to {high:,}, got {shown}"
            )
        return value

    return whole_number


def positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def non_negative_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value >= 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def add_plane_count_args(p, group) -> None:
    """``--auto K`` (in the planes' mutually exclusive ``group``) and ``--n-planes N``, both
    whole numbers from 2 to :data:`~app.cli.limits.MAX_PLANES`."""
    group.add_argument(
        "--auto",
        type=whole_number_arg(2, MAX_PLANES),
        metavar="K",
        help="choose K vertical planes automatically",
    )
    p.add_argument(
        "--n-planes",
        type=whole_number_arg(2, MAX_PLANES),
        help="interpolate the picks into this many planes",
    )


def add_convergence_args(p, *, iterations: int = 100) -> None:
    """``--iterations`` (a cap), ``--tolerance`` and ``--penalty-only``: how a run stops."""
    p.add_argument(
        "--iterations",
        type=whole_number_arg(0, MAX_ITERATIONS),
        default=iterations,
        help=f"cap on the weighted iterations; a run stops when it converges (default {iterations})",
    )
    p.add_argument(
        "--tolerance",
        type=positive_number,
        default=1e-6,
        help="what the constraints must reach: delta_f, delta_P, equilibrium over the mean "
        "load, diagonal difference over the mean diagonal (default 1e-6)",
    )
    p.add_argument(
        "--penalty-only",
        action="store_true",
        help="no constraint phase: stop at the balance of the weighted energy",
    )


def convergence_options(args) -> dict:
    """The :class:`~solver.core.problem.SolveOptions` fields those arguments set."""
    return {
        "iterations": args.iterations,
        "tolerance": args.tolerance,
        "exact": not args.penalty_only,
    }


def stage_printer(t0: float, quiet: bool = False):
    """The callback that shows a pipeline's stages as they end, ``[  1.2 s] name: message``.

    They go to stdout with the command's summary, so that stderr holds only warnings and
    errors: a run refused after it started still ends with one line on stderr."""
    from solver.core.stages import Stage

    def show(item) -> None:
        if isinstance(item, Stage) and not quiet:
            print(f"[{time.perf_counter() - t0:6.1f} s] {item.name}: {item.message}", flush=True)

    return show
