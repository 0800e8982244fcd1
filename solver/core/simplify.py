"""A reference surface of very many triangles, simplified for the pipelines.

A scanned or finely exported roof may hold a million triangles where the quad mesh made from
it has a thousand vertices.  Curvature, the quality map, the plane tables and the closeness
terms all scale with the triangles, so above :data:`MAX_REFERENCE_TRIANGLES` the surface is
simplified first with libigl's QSlim (Garland and Heckbert's quadric error collapses).  The
simplification is checked and measured, never trusted:

* the simplified mesh must pass :class:`~solver.core.surface.TriangleSurface`'s validation
  (manifold, no degenerate or duplicate triangles, open);
* its deviation is measured as the distance of every vertex of the given surface (its
  boundary vertices included, so a cut corner or a shortened wall shows) to the simplified
  one, and must stay within :data:`MAX_DEVIATION` of the bounding-box diagonal.

When either check fails the given surface is used as it is, and :class:`Simplified` says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.core.errors import InputError
from solver.core.metrics import distance_to_reference
from solver.core.surface import TriangleSurface

__all__ = ["MAX_DEVIATION", "MAX_REFERENCE_TRIANGLES", "Simplified", "simplified_reference"]

MAX_REFERENCE_TRIANGLES = 250_000
"""A reference surface of more triangles is simplified to this many (the pipelines run on a
250,000-triangle surface in under a minute and 1.5 GiB; a 1,000,000-triangle roof took 165 s
and 2.9 GiB unsimplified)."""

MAX_DEVIATION = 1e-4
"""Largest distance of a given vertex to the simplified surface, over the bounding-box
diagonal (5 mm on a 50 m roof; a smooth 1,000,000-triangle roof simplified to 250,000 moves
0.07 mm): below the closeness a rationalisation reaches (mean distance about 1e-4 of the
diagonal, target 5e-3).  A noisy scan simplified loses some of its noise and may pass it: it
is then used as given."""


@dataclass(frozen=True)
class Simplified:
    """The surface a pipeline runs on, and what became of the given one.

    ``surface`` is the simplified surface, or the given one when it had few enough triangles
    or the simplification failed a check (``reason`` says which); ``deviation_max`` is the
    largest distance of a given vertex to ``surface`` (0 when not simplified)."""

    surface: TriangleSurface
    given_triangles: int
    deviation_max: float
    reason: str

    @property
    def simplified(self) -> bool:
        return self.surface.n_faces < self.given_triangles

    def note(self, max_triangles: int = MAX_REFERENCE_TRIANGLES) -> str:
        """What became of the given surface, for a progress line or the status bar: simplified
        (and how far it moved), kept whole although it has more than ``max_triangles``
        triangles (and why), or '' when it had few enough."""
        if self.simplified:
            return (
                f"{self.given_triangles:,} triangles simplified to {self.surface.n_faces:,} "
                f"(the given surface within {self.deviation_max:.2g} m of it)"
            )
        if 0 < max_triangles < self.given_triangles:
            return f"all {self.given_triangles:,} triangles kept: {self.reason}"
        return ""

    def as_dict(self) -> dict:
        diagonal = float(self.surface.bbox_diagonal)
        return {
            "given_triangles": int(self.given_triangles),
            "triangles": int(self.surface.n_faces),
            "simplified": self.simplified,
            "deviation_max": float(self.deviation_max),
            "deviation_max_over_diagonal": float(self.deviation_max / max(diagonal, 1e-300)),
            "reason": self.reason,
        }


def simplified_reference(
    surface: TriangleSurface, *, max_triangles: int = MAX_REFERENCE_TRIANGLES
) -> Simplified:
    """``surface`` simplified to ``max_triangles`` when it has more (see the module
    docstring); ``max_triangles`` 0 keeps every surface as it is."""
    given = int(surface.n_faces)
    if max_triangles <= 0 or given <= max_triangles:
        return Simplified(surface, given, 0.0, "few enough triangles")
    import igl

    v = np.ascontiguousarray(surface.vertices, np.float64)
    f = np.ascontiguousarray(surface.faces, np.int64)
    out_v, out_f, _, _ = igl.qslim(v, f, int(max_triangles))
    out_v = np.asarray(out_v, np.float64)
    out_f = np.asarray(out_f, np.int64)
    if out_f.ndim != 2 or out_f.shape[0] == 0 or out_f.shape[0] >= given:
        return Simplified(surface, given, 0.0, "the simplification removed no triangle")
    try:
        # qslim leaves the collapsed vertices in place, unreferenced: keep the used ones
        used = np.unique(out_f)
        remap = np.full(out_v.shape[0], -1, np.int64)
        remap[used] = np.arange(used.size)
        candidate = TriangleSurface(out_v[used], remap[out_f], name=surface.name)
    except InputError as exc:
        return Simplified(surface, given, 0.0, f"the simplified surface was not valid ({exc})")
    deviation = float(distance_to_reference(v, candidate.vertices, candidate.faces).max())
    limit = MAX_DEVIATION * float(surface.bbox_diagonal)
    if not deviation <= limit:
        return Simplified(
            surface,
            given,
            0.0,
            f"the simplified surface left the given one by {deviation:.3g} m, more than "
            f"{limit:.3g} m",
        )
    return Simplified(candidate, given, deviation, f"more than {max_triangles:,} triangles")
