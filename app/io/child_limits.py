"""Limits for the child processes that run native readers on untrusted files (rhino3dm for
3dm, VTK for VTK/VTP): stdlib only, so a child imports it before anything large."""

from __future__ import annotations

import os

__all__ = ["limit_memory"]


def limit_memory(extra: int) -> None:
    """Cap this process's address space at its present size plus ``extra`` bytes, where the
    system can (Linux); elsewhere only the time limit applies."""
    try:
        import resource

        with open("/proc/self/statm") as fh:
            present = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        cap = present + extra
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        for limit in (soft, hard):
            if limit != resource.RLIM_INFINITY:
                cap = min(cap, limit)
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    except (ImportError, OSError, ValueError):
        pass
