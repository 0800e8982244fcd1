"""What the commands share: an argument parser with one-line errors, and argument types."""

from __future__ import annotations

import argparse

from solver.core.errors import InputError

__all__ = ["Parser", "weights_arg"]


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
