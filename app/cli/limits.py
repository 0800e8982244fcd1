"""How large a result the commands make: limits checked before anything is allocated.

One absurd number (an edge length of 1e-9 m, 10^9 planes, 3000 × 3000 samples) must not make a
command allocate gigabytes or run for days.  Each function here estimates from the arguments
how large the result would be and raises an :class:`~solver.core.errors.InputError` that says
the estimate, the limit and the largest (or smallest) value that would work.

The size limits lie ten times above the largest runs the project makes (``planarlines bench``
goes to 25,000 vertices, the paper's meshes have 6,000), at about what one run can take on a
workstation.  Measured on the project's 2-core machines:

* a P+PQ rationalisation needs about 40 KB a vertex (33,000 vertices: 1.3 GiB, 3 minutes),
  most of it in the optimiser's factorisation: 250,000 vertices are some 10 GiB;
* a Wunderlich mesh with its constraint phase about 23 KB a vertex (600 × 600: 8 GiB, 3.5
  minutes);
* form-finding about 0.25 ms a node (300 × 300 quads: 20 s; 1000 × 1000: 5 minutes, 2.7 GiB);
* the plane parameter and the family checks build tables of every reference triangle against
  every plane (8 bytes an entry, a few tables at once).

The readers of the input files (:mod:`app.io`, which the commands import and which cannot
import them) hold the two limits of a file itself: its size
(:data:`app.io.results.MAX_INPUT_BYTES`) and the size of its numbers
(:data:`app.io.planes_file.MAX_MAGNITUDE`).  Nothing here imports Qt.
"""

from __future__ import annotations

import math
import numbers

from solver.core.errors import InputError

__all__ = [
    "MAX_GRID_NODES",
    "MAX_ITERATIONS",
    "MAX_PICKS",
    "MAX_PLANES",
    "MAX_PLANE_TABLE",
    "MAX_SAMPLES",
    "MAX_VERTICES",
    "MAX_WEIGHT",
    "check_count",
    "check_grid",
    "check_mesh_size",
    "check_plane_spec",
    "check_propagation",
    "check_samples",
    "check_weights",
    "window_grid_problem",
]

MAX_VERTICES = 250_000
"""Vertices of a remeshed or optimised quad mesh (about 10 GiB in the optimiser)."""

MAX_PLANES = 5_000
"""Planes of one family: ``--auto K``, ``--n-planes``, the planes of PLANES.json, U.json and
V.json (a spacing of 6 mm on a 30 m roof)."""

MAX_PICKS = 1_000
"""(d, θ) points picked on the quality map in PLANES.json (a few are usual)."""

MAX_PLANE_TABLE = 50_000_000
"""Reference triangles × planes: the size of the tables of signed distances that the plane
parameter and the family checks build (400 MB each)."""

MAX_ITERATIONS = 100_000
"""``--iterations`` and the other caps on optimiser iterations (runs converge in tens)."""

MAX_SAMPLES = 250_000
"""Samples M · N of a Wunderlich mesh (``wunderlich --samples M N``; 500 × 500)."""

MAX_GRID_NODES = 250_000
"""Nodes (NX + 1) · (NY + 1) of a form-finding grid (``formfind --grid NX NY``; 500 × 500)."""

MAX_WEIGHT = 1e6
"""Largest weight λ of an energy term (``--weights``, EDITS.json's ``weights``): the defaults
are 0.02 to 5, and λ = 1e308 overflows the normal equations into a singular factor."""


# ------------------------------------------------------------------------------ numbers
def _amount(x: float) -> str:
    """``x`` to two significant digits: ``2,400,000`` or, from 10^9 on, ``3.2e+13``."""
    if not math.isfinite(x) or x >= 1e9:
        return f"{x:.2g}"
    return f"{float(f'{x:.2g}'):,.0f}"


def _round_up(x: float) -> str:
    """``x`` rounded up to two significant digits, as a value to suggest."""
    if not (math.isfinite(x) and x > 0):
        return f"{x:g}"
    step = 10.0 ** (math.floor(math.log10(x)) - 1)
    return f"{math.ceil(x / step * (1 - 1e-12)) * step:.2g}"


def check_count(value: int, *, name: str, low: int, high: int) -> int:
    """A count (of planes, picks, ...) from ``low`` to ``high``."""
    if not low <= value <= high:
        raise InputError(f"{name} must be from {low} to {high:,}, got {value:,}")
    return int(value)


def check_weights(weights: dict, *, name: str = "--weights") -> dict[str, float]:
    """Each weight λ a finite number from 0 to :data:`MAX_WEIGHT`."""
    out = {}
    for key, value in weights.items():
        ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
        if not ok or not 0.0 <= float(value) <= MAX_WEIGHT:
            raise InputError(
                f"{name}: the weight {key!r} must be a number from 0 to {MAX_WEIGHT:g}, got {value!r}"
            )
        out[key] = float(value)
    return out


# ------------------------------------------------------------------------------ remeshing
def _estimated_vertices(area: float, diagonal: float, h: float, n_planes: int | None) -> float:
    """Vertices of a field-aligned grid with edge length ``h`` (Sec. 2.2.1): ``n_planes``
    sections, each at most the diagonal long and cut every ``h``; when the planes follow the
    edge length (``n_planes`` None), square quads over the area."""
    if n_planes is None:
        return area / (h * h)
    return n_planes * diagonal / h


def _grid_over_limits(
    area: float, diagonal: float, triangles: int, h: float, n_planes: int | None
) -> tuple[str, str, float] | None:
    """The limit a grid of edge length ``h`` (and ``n_planes`` planes, None: as many as ``h``
    spaces out) passes by the most: what it would be, the limit, and the least edge length
    that keeps within it; None when it keeps within every limit."""
    vertices = _estimated_vertices(area, diagonal, h, n_planes)
    over = []
    if vertices > MAX_VERTICES:
        need = (
            math.sqrt(area / MAX_VERTICES)
            if n_planes is None
            else n_planes * diagonal / MAX_VERTICES
        )
        over.append((f"about {_amount(vertices)} vertices", f"{MAX_VERTICES:,} vertices", need))
    if n_planes is None:  # as many planes as the edge length spaces out over the surface
        planes = diagonal / h + 1
        if planes > MAX_PLANES:
            need = diagonal / (MAX_PLANES - 1)
            over.append((f"about {_amount(planes)} planes", f"{MAX_PLANES:,} planes", need))
        if planes * triangles > MAX_PLANE_TABLE:
            need = diagonal / max(MAX_PLANE_TABLE / triangles - 1, 1)
            over.append(
                (
                    f"{_amount(planes * triangles)} pairs of a plane and one of its "
                    f"{triangles:,} triangles",
                    f"{MAX_PLANE_TABLE:,} pairs",
                    need,
                )
            )
    return max(over, key=lambda item: item[2]) if over else None  # the one that binds the most


def window_grid_problem(surface, *, n_planes: int, edge_length: float) -> str | None:
    """Why the window's P+PQ remesh of ``surface`` with ``n_planes`` planes at
    ``edge_length`` would be too large (the same limits as :func:`check_plane_spec`), phrased
    for a dialog; None when it is not."""
    if n_planes > MAX_PLANES:
        return f"{n_planes:,} planes are more than the {MAX_PLANES:,} a family may have."
    area, diagonal = float(surface.area), float(surface.bbox_diagonal)
    triangles = int(surface.n_faces)
    if n_planes * triangles > MAX_PLANE_TABLE:
        most = max(MAX_PLANE_TABLE // triangles, 2)
        return (
            f"{n_planes:,} planes against the {triangles:,} triangles of the surface are more "
            f"than {MAX_PLANE_TABLE:,} plane-triangle pairs; use at most {most:,} planes."
        )
    if not (math.isfinite(edge_length) and edge_length > 0):
        return f"the edge length must be a positive number, not {edge_length!r}."
    over = _grid_over_limits(area, diagonal, triangles, edge_length, n_planes)
    if over is None:
        return None
    text, limit, need = over
    return (
        f"An edge length of {edge_length:g} m and {n_planes:,} planes give {text} on a surface "
        f"of {area:.3g} m² (limit {limit}); use an edge length of {_round_up(need)} m or more, "
        f"or at most {max(int(MAX_VERTICES * edge_length / diagonal), 2):,} planes."
    )


def check_plane_spec(
    surface,
    spec: dict,
    *,
    planes_file: str | None,
    n_planes_option: bool,
    edge_length: float | None,
    default_edge_length: float,
    square_auto: bool = False,
    triangles: int | None = None,
) -> None:
    """Refuse a plane family or an edge length that would make a grid too large.

    Parameters
    ----------
    surface : TriangleSurface
        The surface to remesh (its area, bounding-box diagonal and triangles).
    spec : dict
        The :class:`~solver.pq.pipeline.PlaneSpec` keyword arguments: ``auto``, ``picks``,
        ``normals`` and ``n_planes``.
    planes_file : str or None
        The name of the PLANES.json file the planes come from (None: ``--auto``).
    n_planes_option : bool
        True when ``n_planes`` comes from ``--n-planes`` (else from the file).
    edge_length : float or None
        ``--edge-length``; None for the command's default ``default_edge_length``.
    square_auto : bool
        With ``auto`` and no edge length the quads are square at the plane spacing (the
        funicular routes): the edge length is then about √area / K.
    triangles : int, optional
        The triangles the pipeline will run on, when not the surface's own (a surface to be
        simplified: :mod:`solver.core.simplify`).
    """
    names = {
        "auto": "--auto",
        "picks": f"{planes_file}: the number of picks",
        "normals": f"{planes_file}: the number of planes",
        "n_planes": "--n-planes" if n_planes_option else f"{planes_file}: 'n_planes'",
    }
    area, diagonal = float(surface.area), float(surface.bbox_diagonal)
    triangles = int(surface.n_faces if triangles is None else triangles)
    n_planes, key = None, None
    for k in ("auto", "n_planes"):
        if spec.get(k) is not None:
            n_planes, key = int(spec[k]), k
    if spec.get("picks") is not None:
        check_count(len(spec["picks"]), name=names["picks"], low=1, high=MAX_PICKS)
    if spec.get("normals") is not None:
        n_planes, key = len(spec["normals"]), "normals"
    if key is not None and n_planes is not None:
        check_count(n_planes, name=names[key], low=2, high=MAX_PLANES)
        if n_planes * triangles > MAX_PLANE_TABLE:
            raise InputError(
                f"{names[key]}: {n_planes:,} planes against the {triangles:,} triangles of the "
                f"surface (limit {MAX_PLANE_TABLE:,} plane-triangle pairs); use at most "
                f"{max(MAX_PLANE_TABLE // triangles, 2):,} planes"
            )
    square = square_auto and key == "auto" and edge_length is None
    h = math.sqrt(area) / n_planes if square and n_planes else default_edge_length
    h = float(edge_length) if edge_length is not None else h
    if not (math.isfinite(h) and h > 0):
        return  # the options record refuses the edge length itself
    if edge_length is not None and h > diagonal:
        raise InputError(
            f"--edge-length {h:g}: longer than the surface is across ({diagonal:.3g} m), so no "
            f"quad fits (the default is {default_edge_length:.3g} m)"
        )
    where = f"on a surface of {area:.3g} m² ({diagonal:.3g} m across)"
    over = _grid_over_limits(area, diagonal, triangles, h, n_planes)
    if over is None:
        return
    text, limit, need = over
    what = f"{text} {where} (limit {limit})"
    if edge_length is not None or key is None:
        shown = (
            f"--edge-length {h:g}"
            if edge_length is not None
            else f"the default edge length {h:.3g} m"
        )
        raise InputError(f"{shown}: {what}; use --edge-length {_round_up(need)} or more")
    if square:  # V = K² diagonal / √area
        most = int(math.sqrt(MAX_VERTICES * math.sqrt(area) / diagonal))
    else:
        most = int(MAX_VERTICES * h / diagonal)
    raise InputError(f"{names[key]}: {n_planes:,} planes give {what}; use at most {most:,} planes")


def check_mesh_size(n_vertices: int, *, name: str) -> None:
    """A quad mesh read from a file that the optimiser is to run on."""
    if n_vertices > MAX_VERTICES:
        raise InputError(
            f"{name}: {n_vertices:,} vertices (limit {MAX_VERTICES:,} for the optimiser)"
        )


# ------------------------------------------------------------------------------ grids
def check_samples(m: int, n: int) -> None:
    """``wunderlich --samples M N``: at most :data:`MAX_SAMPLES` vertices."""
    if m * n > MAX_SAMPLES:
        most = MAX_SAMPLES // max(n, 1)
        hint = (
            f"use at most {most:,} samples along the steepest-descent lines with N = {n}"
            if most >= 2
            else f"use M x N of at most {MAX_SAMPLES:,}"
        )
        raise InputError(
            f"--samples {m} {n}: {_amount(m * n)} vertices (limit {MAX_SAMPLES:,}); {hint}"
        )


def check_grid(nx: int, ny: int) -> None:
    """``formfind --grid NX NY``: at most :data:`MAX_GRID_NODES` nodes (NX + 1)(NY + 1)."""
    nodes = (nx + 1) * (ny + 1)
    if nodes > MAX_GRID_NODES:
        most = MAX_GRID_NODES // (ny + 1) - 1
        hint = (
            f"use at most NX = {most:,} with NY = {ny}"
            if most >= 1
            else f"use (NX + 1)(NY + 1) of at most {MAX_GRID_NODES:,}"
        )
        raise InputError(
            f"--grid {nx} {ny}: {_amount(nodes)} nodes (limit {MAX_GRID_NODES:,}); {hint}"
        )


def check_propagation(n_u: int, n_v: int, *, u_name: str, v_name: str) -> None:
    """``propagate``: each family at most :data:`MAX_PLANES` planes, the mesh (one vertex per
    U_i ∩ V_j) at most :data:`MAX_VERTICES`."""
    check_count(n_u, name=f"{u_name}: the number of planes", low=1, high=MAX_PLANES)
    check_count(n_v, name=f"{v_name}: the number of planes", low=1, high=MAX_PLANES)
    if n_u * n_v > MAX_VERTICES:
        raise InputError(
            f"{u_name} x {v_name}: {n_u:,} x {n_v:,} planes give {_amount(n_u * n_v)} vertices "
            f"(limit {MAX_VERTICES:,})"
        )
