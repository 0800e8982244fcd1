"""Errors raised by the solver.

:class:`InputError` means the caller gave something the solver cannot use (the CLI turns it
into a one-line message on stderr and exit code 2); :class:`SolverError` means the computation
itself failed (exit code 1).
"""


class InputError(ValueError):
    """Bad input: the message names the problem and, where possible, where it is."""


class SolverError(RuntimeError):
    """The computation failed (for example every step diverged)."""
