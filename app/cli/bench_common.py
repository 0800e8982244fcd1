"""What the bench cases share: the process's peak memory and a case's record of runs."""

from __future__ import annotations

import resource

__all__ = ["peak_mib", "runs_record"]


def peak_mib() -> float:
    """The process's peak resident memory so far, MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def runs_record(name: str, description: str, runs: list) -> dict:
    """A case made of several runs: its name, description, runs and the peak memory."""
    return {"name": name, "description": description, "runs": runs, "peak_rss_mib": peak_mib()}
