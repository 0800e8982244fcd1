"""Example surfaces shipped with planarlines (made by ``python -m resources.make_examples``).

:data:`EXAMPLES` maps each example's name to a short description; :data:`EXAMPLE_CURVATURE`
says which sign of Gaussian curvature it has ("positive", "negative" or "mixed");
:func:`example_path` gives the OBJ file; :data:`DEFAULT_EXAMPLE` is the one opened by default and
:data:`EXAMPLE_PLANES` the number of planes ``planarlines example`` chooses for each.
"""

from __future__ import annotations

import pathlib

from solver.core.errors import InputError

__all__ = [
    "DEFAULT_EXAMPLE",
    "EXAMPLES",
    "EXAMPLES_DIR",
    "EXAMPLE_CURVATURE",
    "EXAMPLE_PLANES",
    "example_path",
]

EXAMPLES_DIR = pathlib.Path(__file__).resolve().parent / "examples"

EXAMPLES: dict[str, str] = {
    "dome": "spherical cap, 30 m across, 5 m high: positive Gaussian curvature",
    "saddle": "hyperbolic paraboloid over a 28 m square: negative Gaussian curvature",
    "mixed": "two domes joined by a saddle (a translational surface), 36 x 24 m: positive and negative curvature",
    "wave": "waves on a barrel vault, 32 x 20 m: bands of positive and negative curvature",
    "lilium": "flowing roof with bumps, dips and saddles, about 35 m across "
    "(after the Lilium Tower, Fig. 8): complicated asymptotic curves",
}

# the example the window and `planarlines example` open, and how many planes `example` chooses
DEFAULT_EXAMPLE = "wave"
EXAMPLE_PLANES: dict[str, int] = {"dome": 14, "saddle": 16, "wave": 16, "mixed": 16, "lilium": 16}

EXAMPLE_CURVATURE: dict[str, str] = {
    "dome": "positive",
    "saddle": "negative",
    "mixed": "mixed",
    "wave": "mixed",
    "lilium": "mixed",
}


def example_path(name: str) -> pathlib.Path:
    """The OBJ file of the example ``name``.

    Raises
    ------
    InputError
        When ``name`` is not a known example (the message lists the known ones).
    """
    if name not in EXAMPLES:
        known = ", ".join(sorted(EXAMPLES))
        raise InputError(f"unknown example {name!r}; known examples: {known}")
    return EXAMPLES_DIR / f"{name}.obj"
