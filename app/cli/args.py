"""What the commands share: an argument parser with one-line errors, and argument types."""

from __future__ import annotations

import argparse

from solver.core.errors import InputError

__all__ = [
    "Parser",
    "add_convergence_args",
    "convergence_options",
    "non_negative_number",
    "positive_number",
    "weights_arg",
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
            out[key.strip()] = float(val)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{key.strip()!r} needs a number, got {val!r}"
            ) from None
    return out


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


def add_convergence_args(p, *, iterations: int = 100) -> None:
    """``--iterations`` (a cap), ``--tolerance`` and ``--penalty-only``: how a run stops."""
    p.add_argument(
        "--iterations",
        type=int,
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
